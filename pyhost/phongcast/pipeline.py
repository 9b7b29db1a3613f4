"""The whole pipeline as plain function calls: what `phongcast render` does, step by step.

    render(scene, width=..., precision=...)  scene file or Scene -> RenderResult (the layers)
    result.relight(lights)                    new lights on the same hits, no tracing
    result.write(exr, png)                    the EXR and PNG, never over an input
    check_outputs(scene, *paths)              that check alone, before any work
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import hashlib
import math
import os
import threading
import time
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .budget import BYTES_PER_TRIANGLE, GeometryBudget
from .camera import CameraFrame
from .choices import (
    BACKENDS,
    DEFAULT_COMPRESSION,
    DEFAULT_MEMORY_BUDGET,
    EXR_COMPRESSIONS,
    FILTERS,
    MAX_SAMPLES,
    PRECISIONS,
    SAMPLINGS,
    square_root,
)
from .cores import cores
from .errors import FieldError, SceneError
from .film import all_or_nothing, atomic_path, encode_png, output_refusal, write_exr
from .geometry import SceneGeometry, build_geometry
from .hits import HitBuffer, Tracer, trace_primary
from .layers import Layers
from .model import Light, Mesh, Scene, check_brightness, dark_reason
from .opencl import OpenCLShader
from .readers import load_scene
from .readers.files import UnreadableFile, read_input
from .readers.meshes import companion_files
from .reference import shade_reference
from .samples import SamplePattern
from .shadows import trace_shadows
from .stats import CompileWindow, TimedFrame, pocl_cache_dir
from .supersample import (
    Sampling,
    TileLayers,
    develop,
    plan,
    sample_bytes,
)
from .tables import ShadingInputs, shading_inputs
from .version import VERSION
from .visibility import Visibility, shadow_slots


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
        if self.backend not in BACKENDS:
            raise FieldError("RenderOptions", "backend",
                             f"must be one of {', '.join(BACKENDS)}, got {self.backend!r}")
        if self.precision not in PRECISIONS:
            raise FieldError("RenderOptions", "precision",
                             f"must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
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
        if self.sampling not in SAMPLINGS:
            raise FieldError("RenderOptions", "sampling",
                             f"must be one of {', '.join(SAMPLINGS)}, got {self.sampling!r}")
        if self.filter not in FILTERS:
            raise FieldError("RenderOptions", "filter",
                             f"must be one of {', '.join(FILTERS)}, got {self.filter!r}")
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


class DarkSceneWarning(UserWarning):
    """Nothing in the scene can emit or reflect light: the render is black."""


@dataclass
class RenderResult:
    """A shaded image and what made it: `layers` (NumPy arrays: `layers.beauty` is (H, W, 4),
    `layers.depth` (H, W), ...), the scene, its geometry and hit buffer, and the seconds of
    each stage. A supersampled render (`--samples`) also has `sampling`, its samples; its
    `hits` is then the one-sample first pass (adaptive) or None (uniform)."""

    scene: Scene
    geometry: SceneGeometry
    hits: HitBuffer | None
    layers: Layers
    device: str
    options: RenderOptions = RenderOptions()  # what it was rendered with
    seconds: dict[str, float] = field(default_factory=dict)  # per stage
    traced: bool = True  # False: relit on an earlier render's hit buffer
    visibility: Visibility | None = None  # None: no light casts shadows
    tracer: Tracer | None = None  # the BVH, kept for relighting with shadows
    sampling: Sampling | None = None  # supersampled: its samples
    compile_window: CompileWindow | None = None  # when the kernel was made ready

    @property
    def kernel_compiled(self) -> bool | None:
        """Whether PoCL compiled the kernel rather than taking it from its cache (None:
        unknown: its cache is off, or the NumPy backend, or a relit result)."""
        return None if self.compile_window is None else self.compile_window.compiled()

    @property
    def precision(self) -> str:
        """What the EXR records: the OpenCL precision, or the reference's."""
        return self.options.recorded_precision

    def stats(self) -> dict[str, object]:
        shadows = {}
        if self.visibility is not None:  # the local model's stats are as they were
            shadows = {"shadow_lights": self.visibility.count,
                       "shadow_rays": self.visibility.rays(),
                       "shadow_pixels": self.visibility.pixels_traced()}
        sampled = self.sampling.stats() if self.sampling is not None else {}
        return {**{k: round(v, 6) for k, v in self.seconds.items()}, "traced": self.traced,
                "device": self.device, "width": self.scene.width, "height": self.scene.height,
                "triangles": self.geometry.triangle_count, "lights": len(self.scene.lights),
                "layers": list(self.layers.names), **shadows, **sampled,
                "kernel_compiled": self.kernel_compiled}

    def relight(self, lights: Iterable[Light], options: RenderOptions | None = None
                ) -> RenderResult:
        """The same hits shaded with other lights (see `relight`)."""
        return relight(self, tuple(lights), options)

    def write(self, exr: Path | str | None, png: Path | str | None = None,
              exposure: float = 0.0, inputs: tuple[Path, ...] = (),
              compression: str = DEFAULT_COMPRESSION, half: bool = False) -> dict[str, float]:
        """Write the EXR (every layer kept; None: no EXR; `compression`, colours as half
        floats if `half`: film.write_exr) and, if asked, the sRGB PNG preview of the beauty
        scaled by 2^exposure, side by side on two threads; returns the seconds of each (`exr`,
        `png`) and of both (`write`). Both files are checked first (`check_outputs`: never
        over an input of the render, nor over each other) and written atomically: a failure
        leaves no new file and keeps the old ones."""
        exr, png = None if exr is None else Path(exr), None if png is None else Path(png)
        if compression not in EXR_COMPRESSIONS:
            raise ValueError(f"compression must be one of {EXR_COMPRESSIONS}, got "
                             f"{compression!r}")
        check_outputs(self.scene, exr, png, inputs=inputs)
        start = time.perf_counter()
        seconds: dict[str, float] = {}
        # A failed PNG leaves the earlier EXR too. The PNG's temporary file is made here, on
        # the caller's thread, and removed here if anything fails or is interrupted: the
        # thread that encodes into it is a daemon, which a signal does not wait for.
        with all_or_nothing(), contextlib.ExitStack() as stack:
            side = None
            if png is not None:  # PIL and zlib release the GIL, as OpenEXR does
                tmp = stack.enter_context(atomic_path(png))
                side = _Timed(seconds, "png", encode_png, tmp, self.layers.beauty, exposure)
                side.start()
            try:
                if exr is not None:
                    _Timed(seconds, "exr", functools.partial(
                        write_exr, compression=compression, half=half), exr, self.layers,
                           metadata(self), camera_matrices(self)).run()
            finally:
                if side is not None:
                    side.join()
        return seconds | {"write": time.perf_counter() - start}


class _Timed:
    """A call timed into seconds[name]: run() on this thread, or start()ed on a thread of its
    own (in this context, so that all_or_nothing holds back its rename too) and join()ed,
    which re-raises its error."""

    def __init__(self, seconds: dict[str, float], name: str, fn: Callable[..., object],
                 *args: object) -> None:
        self.seconds, self.name, self.fn, self.args = seconds, name, fn, args
        self.error: BaseException | None = None
        self.thread: threading.Thread | None = None

    def start(self) -> None:
        context = contextvars.copy_context()
        self.thread = threading.Thread(target=context.run, args=(self._caught,), daemon=True)
        self.thread.start()

    def run(self) -> None:
        start = time.perf_counter()
        try:
            self.fn(*self.args)
        finally:
            self.seconds[self.name] = time.perf_counter() - start

    def _caught(self) -> None:
        try:
            self.run()
        except BaseException as err:  # re-raised by join(), on the caller's thread
            self.error = err

    def join(self) -> None:
        if self.thread is not None:
            self.thread.join()
        if self.error is not None:
            raise self.error


@functools.cache
def opencl_shader(device: int | None, precision: str) -> OpenCLShader:
    """One shader per device and precision per process: programs and buffers are kept."""
    return OpenCLShader(device, precision)


def shade(hits: HitBuffer, inputs: ShadingInputs, options: RenderOptions = RenderOptions(),
          out: Layers | None = None, visibility: Visibility | None = None
          ) -> tuple[Layers, str]:
    """Shade a hit buffer with the chosen backend; returns the layers and the device name.
    out: float32 layers for the OpenCL shader to write into (the reference makes its own).
    visibility: the shadows (trace_shadows), None for none."""
    if options.backend == "numpy":
        return (shade_reference(hits, inputs, layers=options.layers, visibility=visibility),
                "numpy float64 reference")
    if options.backend != "opencl":
        raise ValueError(f"backend must be one of {BACKENDS}, got {options.backend!r}")
    shader = opencl_shader(options.device, options.precision)
    return (shader.shade(hits, inputs, out, layers=options.layers, visibility=visibility),
            shader.device_name)


def shadow_slots_of(scene: Scene, inputs: ShadingInputs) -> tuple[int, ...]:
    """The shadow slot of each row of the light table (visibility.shadow_slots)."""
    return shadow_slots(light.casts_shadows(scene.shadows) for light in inputs.lights.lights)


def _shadows(tracer: Tracer, hits: HitBuffer, inputs: ShadingInputs,
             slots: tuple[int, ...]) -> Visibility | None:
    """The visibility of the shadow-casting lights; None (and no ray) when there is none."""
    if not any(slot >= 0 for slot in slots):
        return None
    return trace_shadows(tracer, hits, inputs, slots)


def _prepared(inputs: ShadingInputs, options: RenderOptions, width: int, height: int,
              lap: Callable[[str], None], slots: tuple[int, ...] = ()
              ) -> tuple[Layers | None, CompileWindow | None]:
    """The OpenCL side made ready after tracing, with nothing beside the trace (a warm-up
    thread overlapping the trace was measured slower on 2 cores: bench/warmup.py, README):
    the program built and first-launched (`compile`: PoCL compiles a kernel's work-group
    function at its first launch) on this thread while another writes the output layers'
    pages once (Layers.touched; `touch` is what was left of it after the compile): two
    single-threaded jobs on two cores. `slots`: the shadow slots the render's visibility
    has. Returns the layers, and when the kernel was made ready (stats.CompileWindow:
    whether PoCL compiled then is found when asked)."""
    if options.backend != "opencl":
        return None, None
    with ThreadPoolExecutor(1) as pool:  # leaving the block waits for the touch
        touching = pool.submit(Layers.touched, width, height, options.layers)
        start = time.time()
        opencl_shader(options.device, options.precision).prepare(inputs, width * height,
                                                                 options.layers, slots)
        window = CompileWindow(pocl_cache_dir(), start, time.time())
        lap("compile")
        layers = touching.result()  # its error, if any, raised here
    lap("touch")
    return layers, window


def render(scene: Scene | str | Path, options: RenderOptions | None = None, *,
           on_stage: Callable[[str], None] | None = None, **settings: Any) -> RenderResult:
    """Scene file (or Scene) to shaded layers. The options are a RenderOptions or its fields
    by name (`render(scene, width=1280, height=720, precision="accurate")`); `on_stage` is
    called with each stage's name as it ends (a progress bar). Everything that can be
    refused (the scene, the memory budget, the device) is refused before any ray is traced."""
    if options is None:
        options = RenderOptions(**settings)
    elif settings:
        options = replace(options, **settings)
    seconds: dict[str, float] = {}
    clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[stage] = now - clock
        clock = now
        if on_stage is not None:
            on_stage(stage)

    if not isinstance(scene, Scene):
        scene = load_scene(scene, options.memory_budget)
        lap("scene")
    scene = options.applied(scene)
    options.check_budget(scene)
    if options.backend == "opencl":
        opencl_shader(options.device, options.precision)  # a bad device fails before tracing
    lap("opencl")  # pyopencl's import and the OpenCL context
    geometry = build_geometry(scene, options.geometry_budget(scene))
    if scene.camera is None:  # the framing camera geometry.py chose (its rules checked there)
        scene = scene.with_camera(geometry.camera)
    reason = dark_reason(scene.lights, scene.ambient, geometry.materials)
    if reason is not None:
        warnings.warn(f"{scene.path or 'scene'}: {reason}", DarkSceneWarning, stacklevel=2)
    inputs = shading_inputs(scene, geometry, options.transparent, options.depth_miss)
    slots = shadow_slots_of(scene, inputs)
    if options.supersampled and any(slot >= 0 for slot in slots):
        raise SceneError(scene.path, "shadows", "are not traced for supersampled renders yet "
                                                "(samples > 1 or a wide filter): render one "
                                                "sample a pixel, or without shadows")
    lap("load")
    tracer = Tracer(geometry)
    lap("bvh")
    frame = CameraFrame.from_camera(scene.camera, scene.width, scene.height)
    hits = None
    if not options.supersampled or options.adaptive:  # uniform sampling has no first pass
        timed = TimedFrame(frame)
        hits = trace_primary(tracer, timed)
        lap("trace")
        # the rays' share of the trace stage: their thread-seconds over the threads that traced
        seconds["rays"] = min(timed.seconds / cores(), seconds["trace"])
        seconds["trace"] -= seconds["rays"]
        visibility = _shadows(tracer, hits, inputs, slots)
        if visibility is not None:  # a stage of its own, only when there are shadows
            lap("shadows")
    else:
        visibility = None
    out, window = _prepared(inputs, options, scene.width, scene.height, lap, slots)
    if hits is not None:
        layers, device = shade(hits, inputs, options, out, visibility)
        out = None  # written: the first pass's layers
    else:
        layers, device = None, _device_name(options)
    lap("shade")
    sampling = None
    if options.supersampled:
        # what the pixels and the geometry leave of the budget, for the samples' tiles
        left = (options.memory_budget - scene.width * scene.height * options.bytes_per_pixel
                - geometry.triangle_count * BYTES_PER_TRIANGLE)
        beauty = None if layers is None else layers.planes["beauty"]
        sampling = plan(tracer, frame, geometry, SamplePattern(square_root(options.samples)),
                        options.filter, hits, beauty, left, options.sample_bytes)
        lap("refine")
        tiles = TileLayers(options.layers, sampling.tile_samples) \
            if options.backend == "opencl" else None
        layers = develop(sampling, _sample_shader(inputs, options), options.layers,
                         np.float64 if options.backend == "numpy" else np.float32, layers, out,
                         seconds, tiles)
        if on_stage is not None:  # develop timed its own stages
            on_stage("samples")
    return RenderResult(scene, geometry, hits, layers, device, options, seconds,
                        visibility=visibility, tracer=tracer if visibility is not None else None,
                        sampling=sampling, compile_window=window)


def _device_name(options: RenderOptions) -> str:
    if options.backend == "numpy":
        return "numpy float64 reference"
    return opencl_shader(options.device, options.precision).device_name


def _sample_shader(inputs: ShadingInputs, options: RenderOptions
                   ) -> Callable[[HitBuffer, tuple[str, ...], Layers | None], Layers]:
    """Samples' hit buffers shaded with the render's backend, into the layers asked for."""
    def shade_samples(hits: HitBuffer, names: tuple[str, ...], out: Layers | None) -> Layers:
        return shade(hits, inputs, replace(options, layers=names), out)[0]
    return shade_samples


def relight(result: RenderResult, lights: tuple[Light, ...],
            options: RenderOptions | None = None) -> RenderResult:
    """Shade new lights on the hit buffer of an earlier render, with its options unless others
    are given. The hit buffer does not depend on the lights: no primary ray is traced (bvh and
    trace are 0 in its stats). Lights that cast shadows are traced again (the shadows stage),
    through the earlier render's BVH, or one built for them (bvh)."""
    options = result.options if options is None else options
    start = time.perf_counter()
    scene = result.scene.with_lights(lights)
    if options.shadows is not None:
        scene = replace(scene, shadows=options.shadows)
    try:  # the brightness rule again, with every material the geometry holds (its files' too)
        check_brightness(lights, scene.ambient,
                         [(f"materials[{i}]", m) for i, m in enumerate(result.geometry.materials)])
    except FieldError as err:
        raise err.at(scene.path, "") from None
    inputs = shading_inputs(scene, result.geometry, options.transparent, options.depth_miss)
    slots = shadow_slots_of(scene, inputs)
    prepared = time.perf_counter()
    seconds = {"load": prepared - start, "bvh": 0.0, "trace": 0.0}
    tracer, visibility = result.tracer, None
    if any(slot >= 0 for slot in slots):
        if result.sampling is not None:
            raise SceneError(scene.path, "shadows", "are not traced for supersampled renders "
                                                    "yet: relight without shadows")
        if tracer is None:
            tracer = Tracer(result.geometry)
            seconds["bvh"] = time.perf_counter() - prepared
        shadows_start = time.perf_counter()
        visibility = _shadows(tracer, result.hits, inputs, slots)
        seconds["shadows"] = time.perf_counter() - shadows_start
    shading = time.perf_counter()
    if result.hits is not None:
        layers, device = shade(result.hits, inputs, options, visibility=visibility)
    else:
        layers, device = None, _device_name(options)
    seconds["shade"] = time.perf_counter() - shading
    sampling = result.sampling
    if sampling is not None:  # the same samples (kept, or traced again), new lights
        tiles = TileLayers(options.layers, sampling.tile_samples) \
            if options.backend == "opencl" else None
        layers = develop(sampling, _sample_shader(inputs, options), options.layers,
                         np.float64 if options.backend == "numpy" else np.float32, layers, None,
                         seconds, tiles)
    return RenderResult(scene, result.geometry, result.hits, layers, device, options, seconds,
                        traced=False, visibility=visibility, tracer=tracer, sampling=sampling)


def check_outputs(scene: Scene, *outputs: Path | None, inputs: tuple[Path, ...] = ()) -> None:
    """Refuse, before rendering, outputs that would overwrite an input (the scene, its meshes
    and the files they name, the other `inputs`, such as lights files) or cannot be written."""
    meshes = list(dict.fromkeys(o.mesh for o in scene.objects
                                if o.mesh is not None and not isinstance(o.mesh, Mesh)))
    own = [scene.path] if scene.path is not None else []
    inputs = [*own, *meshes, *(f for m in meshes for f in companion_files(m)), *inputs]
    given = [out for out in outputs if out is not None]
    for i, out in enumerate(given):
        if any(_same_file(out, path) for path in inputs):
            raise SceneError(out, "", "is an input of this render; refusing to overwrite it")
        if any(_same_file(out, other) for other in given[:i]):
            raise SceneError(out, "", "is given as two outputs; each needs its own file")
        refused = output_refusal(out)
        if refused:
            raise SceneError(out, "", refused)
        folder = out.parent
        if folder.exists() and not folder.is_dir():
            raise SceneError(out, "", f"cannot be written: {folder} is a file, not a folder")
        if not folder.is_dir():
            raise SceneError(out, "", f"cannot be written: no folder {folder}")
        if not os.access(folder, os.W_OK):
            raise SceneError(out, "", f"cannot be written: folder {folder} is not writable")
        if out.is_dir():
            raise SceneError(out, "", "is a directory")


def _same_file(a: Path, b: Path) -> bool:
    """The same file by name or through a link (symbolic or hard)."""
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except (OSError, RuntimeError, ValueError):  # a symlink loop, a NUL in a name
        return False


def metadata(result: RenderResult) -> dict[str, str]:
    scene = result.scene
    cam = scene.camera
    try:  # the file as it is now, read as every input is
        digest = hashlib.sha256(read_input(scene.path, "scene file")).hexdigest() \
            if scene.path is not None else ""
    except UnreadableFile:
        digest = ""
    # EXR attributes are UTF-8: a name that is not keeps its other bytes as escapes
    name = os.fsencode(scene.path).decode("utf-8", "backslashreplace") if scene.path else ""
    sampled = {} if result.sampling is None else {
        "samples": str(result.options.samples), "sampling": result.options.sampling,
        "filter": result.options.filter}
    return {"version": VERSION, "scene": name, "scene_sha256": digest, **sampled,
            "device": result.device, "precision": result.precision,
            "camera": f"position={list(cam.position)} look_at={list(cam.look_at)} "
                      f"up={list(cam.up)} fov={cam.fov}"}


def camera_matrices(result: RenderResult) -> dict[str, np.ndarray]:
    """OpenEXR's standard worldToCamera and worldToNDC of the render's camera."""
    frame = CameraFrame.from_camera(result.scene.camera, result.scene.width, result.scene.height)
    eye = np.asarray(result.scene.camera.position, dtype=np.float64)
    return {"worldToCamera": frame.world_to_camera(eye), "worldToNDC": frame.world_to_ndc(eye)}

