"""Images out: a multi-layer OpenEXR file (linear float32) and an sRGB PNG preview.

Both are written atomically: into a temporary file in the destination's folder, then renamed
over it, so a failed or interrupted render leaves no partial file and keeps an earlier one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from .shading import Layers


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside `path`, renamed onto it when the block succeeds."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def exr_channels(layers: Layers) -> dict[str, np.ndarray]:
    """The EXR channels: beauty as R, G, B, A; each term as a layer `name.R/G/B`; depth `Z`;
    the shading normal as `N.X/Y/Z`."""
    planes = layers.planes
    channels = {c: planes["beauty"][i] for i, c in enumerate("RGBA")}
    for term in Layers.TERMS:
        channels |= {f"{term}.{c}": planes[term][i] for i, c in enumerate("RGB")}
    channels["Z"] = planes["depth"][0]
    channels |= {f"N.{c}": planes["normal"][i] for i, c in enumerate("XYZ")}
    # planes are contiguous float32 already: this copies nothing for the OpenCL layers
    return {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}


def write_exr(path: Path, layers: Layers, metadata: dict[str, str] | None = None) -> None:
    import OpenEXR

    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    header |= {f"phongcast/{k}": str(v) for k, v in (metadata or {}).items()}
    with atomic_path(path) as tmp, OpenEXR.File(header, exr_channels(layers)) as exr:
        exr.write(str(tmp))


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) on [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def preview_rgb8(beauty: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """The beauty image scaled by 2^exposure, clamped, sRGB-encoded, 8 bits."""
    rgb = beauty[..., :3].astype(np.float32) * np.float32(2.0**exposure)
    return np.round(srgb_encode(rgb) * 255).astype(np.uint8)


def write_png(path: Path, beauty: np.ndarray, exposure: float = 0.0) -> None:
    from PIL import Image

    with atomic_path(path) as tmp:
        Image.fromarray(preview_rgb8(beauty, exposure), "RGB").save(tmp, format="PNG")
