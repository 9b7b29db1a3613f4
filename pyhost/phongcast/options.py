"""RenderOptions: how a scene is rendered (size, backend and precision, layers, shadows,
samples), each field checked where it is made, and the memory budget it implies."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .budget import GeometryBudget
from .choices import (
    BACKENDS,
    DEFAULT_MEMORY_BUDGET,
    FILTERS,
    MAX_SAMPLES,
    PRECISIONS,
    SAMPLINGS,
    square_root,
)
from .errors import FieldError, SceneError
from .hits import HitBuffer
from .layers import Layers
from .model import Scene
from .supersample import sample_bytes


@dataclass(frozen=True)
class RenderOptions:
    """How a scene is rendered; every field has the command line's default."""

    width: int | None = None  # None: the scene's
    height: int | None = None
    backend: str = "opencl"  # opencl | numpy (the float64 reference)
    precision: str = "fast"  # opencl only: fast | accurate | auto (lighting.md)
    device: int | None = None  # OpenCL device index; None: the first CPU device
    memory_budget: int = DEFAULT_MEMORY_BUDGET  # bytes
    layers: tuple[str, ...] = Layers.DEFAULT  # what is kept and written: the beauty, and these
    transparent: bool = False  # misses RGBA 0 even where the scene has a background colour
    depth_miss: float = math.inf  # the depth layer's value where a ray hit nothing
    shadows: bool | None = None  # the scene's default for its lights (None: the scene's own)
    samples: int = 1  # a pixel's samples, k*k (docs/antialiasing.md); 1: its centre alone
    sampling: str = "adaptive"  # adaptive | uniform: where the k*k samples go
    filter: str = "box"  # box | gaussian | blackman-harris: how samples become pixels

    def __post_init__(self) -> None:
        for name, choices in (("backend", BACKENDS), ("precision", PRECISIONS),
                              ("sampling", SAMPLINGS), ("filter", FILTERS)):
            value = getattr(self, name)
            if value not in choices:
                raise FieldError("RenderOptions", name,
                                 f"must be one of {', '.join(choices)}, got {value!r}")
        if not (isinstance(self.memory_budget, int) and self.memory_budget > 0):
            raise FieldError("RenderOptions", "memory_budget",
                             f"must be a whole number of bytes above 0, got "
                             f"{self.memory_budget!r}")
        if math.isnan(self.depth_miss):
            raise FieldError("RenderOptions", "depth_miss", "must be a number, got nan")
        if self.shadows is not None and not isinstance(self.shadows, bool):
            raise FieldError("RenderOptions", "shadows",
                             f"must be true, false or None, got {self.shadows!r}")
        if not (isinstance(self.samples, int) and 1 <= self.samples <= MAX_SAMPLES
                and square_root(self.samples)):
            raise FieldError("RenderOptions", "samples",
                             f"must be a perfect square k*k from 1 to {MAX_SAMPLES} (1, 4, 9, "
                             f"16, ...), got {self.samples!r}")
        # the beauty added, Layers.ALL's order, names checked
        object.__setattr__(self, "layers", Layers.select(self.layers))

    @property
    def recorded_precision(self) -> str:
        """What an EXR rendered so records: the OpenCL precision, or the reference's."""
        return self.precision if self.backend == "opencl" else "float64"

    @property
    def supersampled(self) -> bool:
        """More than the pixel centre, or a filter wider than the pixel: the sampled path.
        Otherwise the one-sample render, exactly as before sampling existed."""
        return self.samples > 1 or self.filter != "box"

    @property
    def adaptive(self) -> bool:
        """A one-sample first pass, then k*k samples where it shows a discontinuity."""
        return self.supersampled and self.sampling == "adaptive" and self.samples > 1

    @property
    def real(self) -> int:
        """Bytes of a shaded float: float32 for OpenCL, float64 for the reference."""
        return 8 if self.backend == "numpy" else 4

    @property
    def bytes_per_pixel(self) -> int:
        """What a pixel of this render costs at its peak, for the memory budget: the hit
        buffer, the layers kept (float32 for OpenCL, float64 for the reference) and 16 B of
        slack (measured at 3840x2160: 102 B with every layer, 37 B for the beauty alone)."""
        per_pixel = HitBuffer.BYTES_PER_PIXEL + Layers.floats(self.layers) * self.real + 16
        if self.filter != "box":  # the film's sums and weights; the first pass apart
            per_pixel += (Layers.floats(self.layers) + 1) * self.real
            per_pixel += Layers.floats(self.layers) * self.real if self.adaptive else 0
        return per_pixel

    @property
    def sample_bytes(self) -> int:
        """What a sample of a supersampled render's tile costs at its peak."""
        return sample_bytes(self.layers, self.real, self.filter)

    def applied(self, scene: Scene) -> Scene:
        """The scene as this render sees it: its size and its shadows' default."""
        scene = scene.with_size(self.width, self.height)
        return scene if self.shadows is None else replace(scene, shadows=self.shadows)

    def check_budget(self, scene: Scene) -> None:
        """Refuse an image whose pixels would exceed the memory budget, before any
        allocation. Shadows add their visibility bits and the record of the rays traced."""
        words = -(-sum(light.casts_shadows(scene.shadows) for light in scene.lights) // 32)
        need = scene.width * scene.height * (self.bytes_per_pixel + 8 * words)
        if self.supersampled:  # and at least one pixel's samples at a time (tiles)
            need += 16 * self.samples * self.sample_bytes  # 16: a tile's smallest
        if need > self.memory_budget:
            raise SceneError(scene.path, "image",
                             f"{scene.width}x{scene.height} needs about {_gib(need)}, over the "
                             f"memory budget of {_gib(self.memory_budget)} (raise it with "
                             "--memory-budget)")

    def geometry_budget(self, scene: Scene) -> GeometryBudget:
        """What the memory budget leaves for the scene's geometry once its pixels are
        counted."""
        pixels = scene.width * scene.height * self.bytes_per_pixel
        return GeometryBudget(self.memory_budget - pixels, self.memory_budget)


def _gib(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.1f} MiB"
