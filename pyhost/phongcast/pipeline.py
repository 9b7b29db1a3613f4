"""The whole pipeline as plain function calls: what `phongcast render` does, step by step.

    render(scene, width=..., precision=...)  scene file or Scene -> RenderResult (the layers)
    result.relight(lights)                    new lights on the same hits, no tracing
    result.write(exr, png)                    the EXR and PNG, never over an input
    check_outputs(scene, *paths)              that check alone, before any work
"""

from __future__ import annotations

import functools
import hashlib
import os
import time
import warnings
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from .budget import BYTES_PER_TRIANGLE
from .camera import CameraFrame
from .choices import (
    BACKENDS,
    DEFAULT_COMPRESSION,
    square_root,
)
from .cores import cores
from .errors import FieldError, SceneError
from .geometry import SceneGeometry, build_geometry
from .hits import HitBuffer, Tracer, trace_primary
from .layers import Layers
from .model import Light, Scene, check_brightness, dark_reason
from .opencl import OpenCLShader
from .options import RenderOptions
from .outputs import check_outputs, write_outputs
from .readers import load_scene
from .readers.files import UnreadableFile, read_input
from .reference import shade_reference
from .samples import SamplePattern
from .shadows import trace_shadows
from .stats import CompileWindow, TimedFrame, pocl_cache_dir
from .supersample import (
    Sampling,
    TileLayers,
    develop,
    plan,
)
from .tables import ShadingInputs, shading_inputs
from .version import VERSION
from .visibility import Visibility, shadow_slots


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
        check_outputs(self.scene, exr, png, inputs=inputs)
        return write_outputs(self.layers, exr, png, exposure, metadata(self),
                             camera_matrices(self), compression, half)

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

