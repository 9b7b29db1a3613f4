"""glTF 2.0 scenes (.gltf, .glb) as phongcast scenes: the meshes with their node transforms
(read by trimesh, as any mesh file), the first camera or one that frames the scene, and the
KHR_lights_punctual lights. docs/gltf.md states the mapping.

glTF is right-handed with +Y up, like phongcast; a node's camera and its lights look down the
node's local -Z axis.
"""

from __future__ import annotations

import functools
import json
import math
import struct
from pathlib import Path
from typing import Any

import numpy as np

from .scene import (
    BYTES_PER_PIXEL,
    DEFAULT_MEMORY_BUDGET,
    Camera,
    Light,
    Material,
    Scene,
    SceneError,
    SceneObject,
    Table,
    check_brightness,
    parse_camera,
    parse_light,
)

GLB_MAGIC = 0x46546C67  # "glTF"
GLB_JSON = 0x4E4F534A  # "JSON"


def read_gltf_json(path: Path) -> dict[str, Any]:
    """The glTF JSON document of a .gltf file, or the JSON chunk of a .glb file (read alone:
    the binary chunk after it is trimesh's to read). A render reads it three times (the
    scene's lights and camera, the materials' base colours, the files the outputs must not
    overwrite): it is parsed once per version of the file. Do not modify the result."""
    try:
        stat = path.stat()
    except OSError as err:
        raise SceneError(path, "", f"cannot be read: {err.strerror or err}") from None
    return _parsed_gltf_json(path, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=8)
def _parsed_gltf_json(path: Path, mtime_ns: int, size: int) -> dict[str, Any]:
    try:
        with path.open("rb") as file:
            data = file.read(20)  # a GLB's header and its first chunk's
            if data[:4] != b"glTF":
                data += file.read()
            elif len(data) == 20:
                data += file.read(struct.unpack_from("<I", data, 12)[0])
    except OSError as err:
        raise SceneError(path, "", f"cannot be read: {err.strerror or err}") from None
    try:
        if data[:4] == b"glTF":
            magic, _, length = struct.unpack_from("<III", data, 0)
            chunk_length, chunk_type = struct.unpack_from("<II", data, 12)
            if (magic != GLB_MAGIC or chunk_type != GLB_JSON or 20 + chunk_length > length
                    or len(data) < 20 + chunk_length):
                raise ValueError("not a well-formed GLB header")
            data = data[20:20 + chunk_length]
        doc = json.loads(data.decode("utf-8"))
    except (ValueError, struct.error, UnicodeDecodeError) as err:
        raise SceneError(path, "", f"is not a glTF file ({err})") from None
    if not isinstance(doc, dict):
        raise SceneError(path, "", "is not a glTF file (its JSON is not an object)")
    return doc


def _node_matrix(node: dict[str, Any]) -> np.ndarray:
    """A node's local transform: its matrix (column-major), or T * R * S."""
    if "matrix" in node:
        return np.asarray(node["matrix"], dtype=np.float64).reshape(4, 4).T
    t = np.asarray(node.get("translation", [0, 0, 0]), dtype=np.float64)
    x, y, z, w = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64)
    s = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64)
    r = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    m = np.eye(4)
    m[:3, :3] = r * s
    m[:3, 3] = t
    return m


def world_matrices(doc: dict[str, Any]) -> dict[int, np.ndarray]:
    """The world transform of every node of the default scene (or of every root)."""
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots = scenes[doc.get("scene", 0)].get("nodes", [])
    else:
        children = {c for n in nodes for c in n.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    world: dict[int, np.ndarray] = {}
    stack = [(i, np.eye(4)) for i in roots]
    while stack:
        index, parent = stack.pop()
        if index in world:  # a node reached twice: glTF forbids it, keep the first
            continue
        world[index] = parent @ _node_matrix(nodes[index])
        stack += [(c, world[index]) for c in nodes[index].get("children", [])]
    return world


def _position_and_axis(matrix: np.ndarray) -> tuple[tuple[float, ...], tuple[float, ...],
                                                     tuple[float, ...]]:
    """Where a node is, the way its -Z axis points, and its +Y axis."""
    position = tuple(float(c) for c in matrix[:3, 3])
    forward = -matrix[:3, 2]
    up = matrix[:3, 1]
    return (position, tuple(float(c) for c in forward / np.linalg.norm(forward)),
            tuple(float(c) for c in up / np.linalg.norm(up)))


def _degrees(value: Any) -> Any:
    """Radians to degrees, leaving a non-number for the scene rules to name."""
    number = isinstance(value, int | float) and not isinstance(value, bool)
    return math.degrees(value) if number else value


def gltf_lights(path: Path, doc: dict[str, Any], world: dict[int, np.ndarray],
                camera: Camera) -> tuple[Light, ...]:
    """KHR_lights_punctual: cone angles from radians to degrees, range kept, intensity as a
    unitless factor, colour as s_d (and s_s); each light then passes the scene format's rules,
    as a [[lights]] table would, under its glTF key path."""
    defined = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    lights = []
    for index, matrix in sorted(world.items()):
        ref = doc["nodes"][index].get("extensions", {}).get("KHR_lights_punctual")
        if ref is None:
            continue
        light_index = ref.get("light")
        if not isinstance(light_index, int) or not 0 <= light_index < len(defined):
            raise SceneError(path, f"nodes[{index}].extensions.KHR_lights_punctual.light",
                             f"names no light of the {len(defined)} defined")
        spec = defined[light_index]
        position, forward, _ = _position_and_axis(matrix)
        table: dict[str, Any] = {"type": spec.get("type"),
                                 "color": spec.get("color", [1.0, 1.0, 1.0]),
                                 "intensity": spec.get("intensity", 1.0)}
        if table["type"] in ("directional", "spot"):
            table["direction"] = list(forward)
        if table["type"] in ("point", "spot"):
            table["position"] = list(position)
            if "range" in spec:
                table["range"] = spec["range"]
        if table["type"] == "spot":
            cone = spec.get("spot", {})
            table["inner_angle"] = _degrees(cone.get("innerConeAngle", 0.0))
            table["outer_angle"] = _degrees(cone.get("outerConeAngle", math.pi / 4))
        lights.append(parse_light(path, f"extensions.KHR_lights_punctual.lights[{light_index}]",
                                   table, camera))
    return tuple(lights)


def gltf_camera(path: Path, doc: dict[str, Any], world: dict[int, np.ndarray]
                ) -> Camera | None:
    """The first perspective camera placed by a node (its aspectRatio is ignored: the image
    size is the command line's), or None."""
    for index, matrix in sorted(world.items()):
        camera_index = doc["nodes"][index].get("camera")
        if camera_index is None:
            continue
        cameras = doc.get("cameras", [])
        if not isinstance(camera_index, int) or not 0 <= camera_index < len(cameras):
            raise SceneError(path, f"nodes[{index}].camera",
                             f"names no camera of the {len(cameras)} defined")
        camera = cameras[camera_index]
        if camera.get("type") != "perspective":
            continue
        position, forward, up = _position_and_axis(matrix)
        key = f"cameras[{camera_index}].perspective"
        table = {"position": list(position), "up": list(up),
                 "look_at": [p + f for p, f in zip(position, forward, strict=True)],
                 "fov": _degrees(camera.get("perspective", {}).get("yfov"))}
        if table["fov"] is None:
            raise SceneError(path, f"{key}.yfov", "is required")
        return parse_camera(Table(path, key, table, set(table)))
    return None


FRAMING_VIEW = np.array([0.4, 0.6, 1.0]) / np.linalg.norm([0.4, 0.6, 1.0])


def framing_camera(corners: np.ndarray, fov: float = 40.0) -> Camera:
    """A camera in front of the bounding box (+Z), above and to the right of it, so that a
    flat floor is seen at an angle, at the distance where the bounding sphere just fits the
    vertical field of view."""
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    centre = (lo + hi) / 2
    radius = max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    distance = radius / math.sin(math.radians(fov) / 2)
    return Camera(position=tuple(float(c) for c in centre + distance * FRAMING_VIEW),
                  look_at=tuple(float(c) for c in centre), fov=fov)


def load_gltf_scene(path: Path, budget: int = DEFAULT_MEMORY_BUDGET,
                    per_pixel: int = BYTES_PER_PIXEL) -> Scene:
    """A glTF file as a Scene at the default image size (the command line may change it)."""
    from .geometry import load_mesh_file

    doc = read_gltf_json(path)
    try:
        world = world_matrices(doc)
        camera = gltf_camera(path, doc, world)
        if camera is None:  # the meshes are read twice only here, to frame them
            parts = load_mesh_file(path, "meshes", path)
            camera = framing_camera(np.concatenate([m.positions for m, _ in parts]))
        lights = gltf_lights(path, doc, world, camera)
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
        if isinstance(err, SceneError):
            raise
        raise SceneError(path, "", f"is not a valid glTF scene ({type(err).__name__}: "
                                   f"{err})") from None
    check_brightness(path, lights, (0.0, 0.0, 0.0), [("", Material())])
    scene = Scene(path=path, camera=camera, objects=(SceneObject(mesh=path, key="meshes"),),
                  lights=lights)
    return scene.with_size(None, None, budget, per_pixel)
