"""phongcast: an OpenCL ray caster shading primary hits with the local Phong lighting model.

The pipeline, one module a stage: scene (file) -> geometry (mesh arrays) -> camera (rays) ->
hits (Embree) -> opencl / reference (shading) -> film (EXR, PNG). `render` runs all of it.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("phongcast")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0+unknown"

from .render import RenderOptions, RenderResult, render
from .scene import Scene, SceneError, load_scene

__all__ = ["RenderOptions", "RenderResult", "Scene", "SceneError", "__version__", "load_scene",
           "render"]
