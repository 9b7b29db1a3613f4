"""A renderer that keeps what one frame of a sequence can hand to the next.

`pipeline.render` builds everything for each call; `Renderer.render` makes again only what
the scene it is given changes, and gives the same pixels bit for bit (the same functions on
the same values):

- the objects' meshes are read, transformed and merged once while the objects are the same
  (`WorldGeometry`);
- the BVH is built again only when the eye moves: the geometry is camera-relative float32
  (lighting.md), so a new eye is a new mesh for Embree;
- rays are traced again only when the camera or the image size changes: new lights or
  materials on the same camera are shaded on the kept hit buffer (a light or shininess sweep
  is shading only, as `pipeline.relight`);
- the OpenCL program is built once per light counts and layers (`pipeline.opencl_shader`).
"""

from __future__ import annotations

import time

from .camera import CameraFrame
from .geometry import WorldGeometry, relative_geometry, world_geometry
from .hits import HitBuffer, Tracer, trace_primary
from .model import Camera, Scene, SceneObject
from .options import RenderOptions
from .pipeline import RenderResult, opencl_shader, shade
from .tables import shading_inputs


class Renderer:
    """Renders scenes that share their objects (the frames of one sequence) with the same
    options; not for use by two threads at once."""

    def __init__(self, options: RenderOptions | None = None) -> None:
        self.options = RenderOptions() if options is None else options
        self._objects: tuple[SceneObject, ...] | None = None  # what _world was made from
        self._world_key: tuple[object, ...] = ()
        self._world: WorldGeometry | None = None
        self._eye: tuple[float, float, float] | None = None  # what _tracer was built for
        self._tracer: Tracer | None = None
        self._view: tuple[Camera, int, int] | None = None  # what _hits were traced for
        self._hits: HitBuffer | None = None

    def render(self, scene: Scene) -> RenderResult:
        """The scene shaded, as `pipeline.render(scene, self.options)` would shade it."""
        options = self.options
        seconds = dict.fromkeys(("load", "bvh", "trace", "shade"), 0.0)
        clock = time.perf_counter()

        def lap(stage: str) -> None:
            nonlocal clock
            now = time.perf_counter()
            seconds[stage] += now - clock
            clock = now

        scene = scene.with_size(options.width, options.height)
        options.check_budget(scene)
        if options.backend == "opencl":
            opencl_shader(options.device, options.precision)  # a bad device fails first
        # the objects by identity (frame_scene keeps them), the materials' names by value
        # (their indices are in the world geometry)
        key = (scene.path, tuple(scene.materials))
        if self._world is None or scene.objects is not self._objects or key != self._world_key:
            self._world = world_geometry(scene, options.geometry_budget(scene))
            self._objects, self._world_key = scene.objects, key
            self._eye = self._view = None
        geometry = relative_geometry(self._world, scene)
        inputs = shading_inputs(scene, geometry)
        lap("load")
        if geometry.eye != self._eye or self._tracer is None:
            self._tracer, self._eye, self._view = Tracer(geometry), geometry.eye, None
            lap("bvh")
        view = (scene.camera, scene.width, scene.height)
        traced = view != self._view or self._hits is None
        if traced:
            self._hits = trace_primary(self._tracer, CameraFrame.from_camera(
                scene.camera, scene.width, scene.height))
            self._view = view
            lap("trace")
        layers, device = shade(self._hits, inputs, options)
        lap("shade")
        return RenderResult(scene, geometry, self._hits, layers, device, options, seconds,
                            traced=traced)
