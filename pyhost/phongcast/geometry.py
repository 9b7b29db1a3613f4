"""From a scene's objects to one triangle mesh, in camera-relative float32 coordinates.

All objects are merged into a single mesh so that a hit's triangle index addresses everything
the shader needs: `faces[prim]` the vertices, `face_material[prim]` the material. The eye is
subtracted in float64 before anything becomes float32 (lighting.md): a unit object far from the
world origin keeps its precision.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .scene import Material, Scene, SceneError, SceneObject
from .shapes import TriangleMesh, build_shape


class GeometryWarning(UserWarning):
    """A documented repair of a mesh file: the render goes on, the user is told."""


@dataclass(frozen=True)
class SceneGeometry:
    """The mesh arrays the tracer and both shaders read.

    positions: (V, 3) float32, world position minus the eye, so the eye is the origin.
    normals:   (V, 3) float32, unit vertex normals (a flat object's vertices are unshared and
               carry its facet normal, so interpolation gives the geometric normal).
    faces:     (F, 3) int32 vertex indices, counter-clockwise seen from the front.
    face_material: (F,) int32 index into `materials`.
    """

    positions: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    face_material: np.ndarray
    materials: tuple[Material, ...]
    eye: tuple[float, float, float]  # world position of the origin of `positions`

    @property
    def triangle_count(self) -> int:
        return len(self.faces)


def build_geometry(scene: Scene) -> SceneGeometry:
    materials: list[Material] = [Material()]  # index 0: the defaults
    named = {name: i + 1 for i, name in enumerate(scene.materials)}
    materials += scene.materials.values()
    eye = np.asarray(scene.camera.position, dtype=np.float64)

    positions, normals, faces, face_material = [], [], [], []
    base = 0
    for obj in scene.objects:
        for mesh, file_material in _object_meshes(scene.path, obj):
            if obj.material is not None:
                index = named[obj.material]
            elif file_material is not None:
                index = len(materials)
                materials.append(file_material)
            else:
                index = 0
            mesh = _transformed(mesh, obj)
            if not obj.smooth:
                mesh = _faceted(mesh)
            positions.append(mesh.positions - eye)
            normals.append(mesh.normals)
            faces.append(mesh.faces + base)
            face_material.append(np.full(len(mesh.faces), index, dtype=np.int32))
            base += len(mesh.positions)
    if not faces:
        empty = np.zeros((0, 3))
        positions, normals, faces, face_material = [empty], [empty], [empty], [np.zeros(0)]
    return SceneGeometry(
        positions=np.ascontiguousarray(np.concatenate(positions), dtype=np.float32),
        normals=np.ascontiguousarray(np.concatenate(normals), dtype=np.float32),
        faces=np.ascontiguousarray(np.concatenate(faces), dtype=np.int32),
        face_material=np.ascontiguousarray(np.concatenate(face_material), dtype=np.int32),
        materials=tuple(materials), eye=tuple(float(c) for c in eye))


def _object_meshes(scene_file: Path, obj: SceneObject
                   ) -> list[tuple[TriangleMesh, Material | None]]:
    if obj.shape is not None:
        return [(build_shape(obj.shape, obj.shape_params), None)]
    return load_mesh_file(scene_file, f"{obj.key}.mesh", obj.mesh)


def load_mesh_file(scene_file: Path, key: str, path: Path
                   ) -> list[tuple[TriangleMesh, Material | None]]:
    """A mesh file as triangle meshes with their own materials (OBJ's MTL, glTF's PBR)."""

    def fail(message: str) -> SceneError:
        return SceneError(scene_file, key, f"{path}: {message}")

    def warn(message: str) -> None:
        warnings.warn(f"{scene_file}: {key}: {path}: {message}", GeometryWarning, stacklevel=3)

    if not path.exists():
        raise fail("no such file")
    if path.is_dir():
        raise fail("is a directory, not a mesh file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="scene", process=False)
    except Exception as err:  # trimesh raises many types for bad files
        raise fail(f"cannot be read as a mesh ({type(err).__name__}: {err})") from None
    parts = []
    for node in loaded.graph.nodes_geometry:
        transform, name = loaded.graph[node]
        geom = loaded.geometry[name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        parts.append((_checked(fail, warn, geom, np.asarray(transform, dtype=np.float64)),
                      _file_material(geom)))
    if not parts or sum(len(m.faces) for m, _ in parts) == 0:
        raise fail("has no triangles")
    return parts


def _checked(fail: Callable[[str], SceneError], warn: Callable[[str], None],
             geom: trimesh.Trimesh, transform: np.ndarray) -> TriangleMesh:
    positions = np.asarray(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces, dtype=np.int64)
    if not np.isfinite(positions).all():
        raise fail("has NaN or infinite vertex coordinates")
    if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
        raise fail(f"has face indices outside its {len(positions)} vertices")
    # trimesh keeps the file's normals in its cache; computed ones are not there yet.
    from_file = "vertex_normals" in geom._cache
    normals = np.asarray(geom.vertex_normals, dtype=np.float64) if from_file else None
    positions = positions @ transform[:3, :3].T + transform[:3, 3]
    if normals is not None:
        normals = normals @ np.linalg.inv(transform[:3, :3])

    v = positions[faces]
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    scale2 = np.linalg.norm(v[:, 1] - v[:, 0], axis=1) * np.linalg.norm(v[:, 2] - v[:, 0], axis=1)
    degenerate = ~(area2 > 1e-12 * scale2)
    if degenerate.any():
        warn(f"dropped {degenerate.sum()} degenerate (zero-area) triangles")
        faces, cross = faces[~degenerate], cross[~degenerate]
        if len(faces) == 0:
            raise fail("has no triangles with a non-zero area")

    if normals is not None:
        length = np.linalg.norm(normals, axis=1)
        bad = ~(length > 1e-12)
        if bad.any():
            warn(f"{bad.sum()} NaN or zero-length normals in the file, recomputed from the faces")
            normals = None
        else:
            normals = normals / length[:, None]
    if normals is None:
        normals = _area_weighted_normals(len(positions), faces, cross)
    return TriangleMesh(positions, normals, faces)


def _area_weighted_normals(count: int, faces: np.ndarray, cross: np.ndarray) -> np.ndarray:
    """Vertex normals as the sum of the adjacent faces' area-weighted normals."""
    acc = np.zeros((count, 3))
    for corner in range(3):
        np.add.at(acc, faces[:, corner], cross)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    # A vertex used by no face (or by faces that cancel) gets any unit normal: it is never hit.
    return np.where(length > 0, acc / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])


def _file_material(geom: trimesh.Trimesh) -> Material | None:
    material = getattr(geom.visual, "material", None)
    if material is None:
        return None
    raw = getattr(material, "kwargs", None) or {}
    if any(k in raw for k in ("kd", "ks", "ka", "ke", "ns")):  # Wavefront MTL, read unquantized

        def rgb(name: str, default):
            value = raw.get(name)
            if value is None:
                return default
            values = [float(x) for x in np.atleast_1d(value)][:3]
            return tuple(values * 3)[:3] if len(values) == 1 else tuple(values)

        diffuse = rgb("kd", (0.8, 0.8, 0.8))
        return Material(diffuse=diffuse, specular=rgb("ks", (0.0, 0.0, 0.0)),
                        shininess=float(raw.get("ns", 32.0)), ambient=rgb("ka", None),
                        emissive=rgb("ke", (0.0, 0.0, 0.0)))
    if isinstance(material, trimesh.visual.material.PBRMaterial):
        return pbr_to_phong(material)
    return None


def pbr_to_phong(material) -> Material:
    """glTF metallic-roughness to Phong (docs/gltf.md): base colour is m_d and m_a; roughness r
    gives sh = 2 / r^4 - 2, the Blinn-Phong exponent whose lobe matches GGX with alpha = r^2,
    capped at 10,000; the specular is 0.04 (glTF's dielectric F0), the base colour for metals.
    """
    base = np.asarray(material.baseColorFactor if material.baseColorFactor is not None
                      else [255, 255, 255, 255], dtype=np.float64)
    base = base / 255.0 if base.max() > 1.0 else base
    diffuse = tuple(float(c) for c in base[:3])
    rough = 1.0 if material.roughnessFactor is None else float(material.roughnessFactor)
    metal = 1.0 if material.metallicFactor is None else float(material.metallicFactor)
    shininess = min(2.0 / max(rough, 1e-3) ** 4 - 2.0, 1e4)
    specular = tuple(0.04 * (1 - metal) + c * metal for c in diffuse)
    emissive = material.emissiveFactor if material.emissiveFactor is not None else (0, 0, 0)
    return Material(diffuse=tuple(c * (1 - metal) for c in diffuse), specular=specular,
                    shininess=max(shininess, 0.0), ambient=diffuse,
                    emissive=tuple(float(c) for c in emissive))


def rotation_matrix(degrees: tuple[float, float, float]) -> np.ndarray:
    """Euler angles about x, then y, then z: R = Rz Ry Rx."""
    rx, ry, rz = (math.radians(a) for a in degrees)
    cx, sx, cy, sy, cz, sz = (math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry),
                              math.cos(rz), math.sin(rz))
    x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return z @ y @ x


def _transformed(mesh: TriangleMesh, obj: SceneObject) -> TriangleMesh:
    """Scale, then rotate, then translate; normals by the inverse transpose."""
    rot = rotation_matrix(obj.rotate)
    scale = np.asarray(obj.scale, dtype=np.float64)
    positions = (mesh.positions * scale) @ rot.T + np.asarray(obj.translate)
    normals = (mesh.normals / scale) @ rot.T
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return TriangleMesh(positions, normals, mesh.faces)


def _faceted(mesh: TriangleMesh) -> TriangleMesh:
    """Flat shading: unshared vertices, each carrying its facet's geometric normal."""
    v = mesh.positions[mesh.faces]
    n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return TriangleMesh(v.reshape(-1, 3), np.repeat(n, 3, axis=0),
                        np.arange(3 * len(mesh.faces), dtype=np.int64).reshape(-1, 3))
