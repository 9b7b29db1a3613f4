"""phongcast: an OpenCL ray caster shading primary hits with the local Phong lighting model.

The pipeline, one module a stage, every import pointing down it:

    cores       the threads every parallel stage takes (PHONGCAST_THREADS)
    model       the scene's types and their rules          (Scene, Camera, Light, Material, ...)
    readers/    scene files onto the model                 (TOML, glTF, mesh files)
    geometry    objects to one camera-relative float32 mesh
    camera      one ray per pixel centre
    hits        Embree's BVH and the hit buffer (embree: the native packet tracer); visibility,
                the shadow bits both shaders read
    samples     antialiasing: sub-pixel samples; refine, the pixels adaptive sampling refines;
                supersample and reconstruct, tiles of samples and the filters
    tables      lights and materials packed for the shaders
    opencl      the OpenCL kernels of kernels/ (blind_spot: which triangles need its float64
                test, for which lights); reference, the NumPy float64 oracle
    shadows     optional: occlusion rays (Embree) towards the lights, with reference's surface
    layers      the shaded image; film and png, the EXR and PNG out
    options     RenderOptions: how a scene is rendered; outputs, what is written where
    pipeline    render(), relight(), RenderResult.write(): all of it as plain calls
    sequence    [sequence]: frame_scene(scene, sequence, k); renderer, frames, cluster: the
                frames of a sequence, in one process or as Dask tasks

    >>> import phongcast
    >>> scene = phongcast.load_scene("scenes/lights.toml")
    >>> result = phongcast.render(scene, width=320, height=240)
    >>> result.layers.beauty.shape
    (240, 320, 4)

The names below are imported when first used (PEP 562), so that the command line's --help
does not wait for NumPy, trimesh, Embree and OpenCL.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

from .version import VERSION as __version__

_EXPORTS = {
    "FieldError": "errors", "SceneError": "errors", "OpenCLError": "errors",
    "Camera": "model", "Light": "model", "Material": "model", "Mesh": "model",
    "Scene": "model", "SceneObject": "model",
    "load_scene": "readers", "load_dict": "readers", "load_lights": "readers",
    "Layers": "layers",
    "RenderOptions": "options", "RenderResult": "pipeline", "render": "pipeline",
    "relight": "pipeline", "check_outputs": "outputs",
    "load_sequence": "readers", "Keyframe": "sequence", "Orbit": "sequence",
    "Sequence": "sequence", "frame_scene": "sequence", "Renderer": "renderer",
    "FramePattern": "frames", "render_sequence": "sequencer",
}
__all__ = ["Camera", "FieldError", "FramePattern", "Keyframe", "Layers", "Light", "Material",
           "Mesh", "OpenCLError", "Orbit", "RenderOptions", "RenderResult", "Renderer", "Scene",
           "SceneError", "SceneObject", "Sequence", "__version__", "check_outputs", "frame_scene",
           "load_dict", "load_lights", "load_scene", "load_sequence", "relight", "render",
           "render_sequence"]

if TYPE_CHECKING:  # what a type checker and an editor see
    from .errors import FieldError, OpenCLError, SceneError
    from .frames import FramePattern
    from .layers import Layers
    from .model import Camera, Light, Material, Mesh, Scene, SceneObject
    from .options import RenderOptions
    from .outputs import check_outputs
    from .pipeline import RenderResult, relight, render
    from .readers import load_dict, load_lights, load_scene, load_sequence
    from .renderer import Renderer
    from .sequence import Keyframe, Orbit, Sequence, frame_scene
    from .sequencer import render_sequence


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'phongcast' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value  # once imported, an ordinary attribute
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
