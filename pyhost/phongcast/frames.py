"""The frames of a sequence on one machine: where each goes, how it is written and checked,
and the serial render that overlaps writing frame k with rendering frame k+1.

    FramePattern('frames/frame-####.exr').path(7)   frames/frame-0007.exr
    render_frame(renderer, scene, sequence, k, ...) one frame, rendered and written
    render_serial(scene, sequence, frames, ...)     all of them, in one process
    frame_complete(exr, png, digest, k, ...)        what --resume may skip

Every frame goes through render_frame, whichever path renders it (serial, a Dask worker,
`phongcast render --frame K`): the same frame is the same image bit for bit. Each EXR records
its frame number (`phongcast/frame`) and its scene file's hash (`phongcast/scene_sha256`).
"""

from __future__ import annotations

import hashlib
import re
from collections.abc import Callable, Iterable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from .errors import SceneError
from .film import (
    all_or_nothing,
    read_exr_info,
    remove_stale_temporaries,
    write_exr,
    write_png,
)
from .model import Scene
from .options import RenderOptions
from .pipeline import RenderResult, camera_matrices, metadata
from .renderer import Renderer
from .sequence import Sequence, frame_scene

_RUN = re.compile(r"#+")


@dataclass(frozen=True)
class FramePattern:
    """An output name with one run of `#` that the frame number replaces, zero-padded to the
    run's length (`frame-####.exr`: frame-0007.exr; longer numbers keep every digit)."""

    pattern: str

    def __post_init__(self) -> None:
        runs = _RUN.findall(Path(self.pattern).name)
        if len(runs) != 1 or _RUN.search(str(Path(self.pattern).parent)):
            raise SceneError(self.pattern, "", "needs one run of # in its file name for the "
                                               "frame number, such as frames/frame-####.exr")

    def path(self, k: int) -> Path:
        name = Path(self.pattern).name
        run = _RUN.search(name)
        assert run is not None  # checked in __post_init__
        numbered = name[:run.start()] + str(k).zfill(len(run.group())) + name[run.end():]
        return Path(self.pattern).with_name(numbered)


def scene_digest(scene: Scene) -> str:
    """The sha256 of the scene's file, as pipeline.metadata records it ("" without a file)."""
    if scene.path is None or not scene.path.is_file():
        return ""
    return hashlib.sha256(scene.path.read_bytes()).hexdigest()


def write_frame(result: RenderResult, k: int, exr: Path, png: Path | None,
                exposure: float = 0.0) -> None:
    """The frame's EXR (with its number in the metadata) and PNG, both or neither."""
    with all_or_nothing():
        write_exr(exr, result.layers, metadata(result) | {"frame": str(k)},
                  camera_matrices(result))
        if png is not None:
            write_png(png, result.layers.beauty, exposure)


def render_frame(renderer: Renderer, scene: Scene, sequence: Sequence, k: int, exr: Path,
                 png: Path | None, exposure: float = 0.0) -> RenderResult:
    """Frame k rendered and written: what every path of a sequence does for one frame."""
    result = renderer.render(frame_scene(scene, sequence, k))
    write_frame(result, k, exr, png, exposure)
    return result


def frame_complete(exr: Path, png: Path | None, digest: str, k: int,
                   options: RenderOptions, scene: Scene) -> bool:
    """Whether frame k exists complete: an EXR that reads whole, of this scene file (by hash),
    this frame, size, precision and layers, and its PNG if one is asked for. --resume skips
    these."""
    if png is not None and not png.is_file():
        return False
    try:
        size, meta, layers = read_exr_info(exr)
    except SceneError:
        return False
    scene = scene.with_size(options.width, options.height)
    if (meta.get("frame"), meta.get("scene_sha256"), meta.get("precision"), size) != \
            (str(k), digest, options.recorded_precision, (scene.width, scene.height)) or \
            not digest:
        return False
    if set(layers) != {_EXR_LAYER.get(name, name) for name in options.layers}:
        return False
    return _reads_whole(exr)


_EXR_LAYER = {"depth": "Z", "normal": "N"}  # what read_exr_info calls these layers


def _reads_whole(exr: Path) -> bool:
    import OpenEXR

    try:
        with OpenEXR.File(str(exr)) as f:
            return all(c.pixels is not None for c in f.channels().values())
    except Exception:  # OpenEXR's own error types: a truncated or damaged file
        return False


def remove_leftovers(paths: Iterable[Path | None]) -> None:
    """Remove the temporary files that killed writers left beside these outputs: film's
    stale temporaries (`.NAME.phongcast-PID-RANDOM.part` of a process that is gone), in each
    output folder, so that a frame is at its name whole or not at all."""
    for folder in {path.parent for path in paths if path is not None}:
        remove_stale_temporaries(folder)


def render_serial(scene: Scene, sequence: Sequence, frames: Iterable[int],
                  exr: FramePattern, png: FramePattern | None, options: RenderOptions,
                  exposure: float = 0.0, on_frame: Callable[[int], None] | None = None
                  ) -> None:
    """Render `frames` in one process with one Renderer (meshes, BVH and kernel kept), writing
    frame k on a thread while frame k+1 is rendered; `on_frame(k)` once frame k is written."""
    renderer = Renderer(options)
    pending: tuple[int, Future[None]] | None = None

    def written() -> None:
        if pending is not None:
            pending[1].result()  # re-raises the writer's error
            if on_frame is not None:
                on_frame(pending[0])

    with ThreadPoolExecutor(1, thread_name_prefix="phongcast-writer") as writer:
        for k in frames:
            result = renderer.render(frame_scene(scene, sequence, k))
            written()  # at most one frame waits to be written: memory for two frames
            pending = (k, writer.submit(write_frame, result, k, exr.path(k),
                                        png.path(k) if png else None, exposure))
        written()
