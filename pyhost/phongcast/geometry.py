"""From a scene's objects to one triangle mesh, in camera-relative float32 coordinates.

All objects are merged into a single mesh so that a hit's triangle index addresses everything
the shader needs: `faces[prim]` the vertices, `face_material[prim]` the material. The eye is
subtracted in float64 before anything becomes float32 (lighting.md): a unit object far from the
world origin keeps its precision.
"""

from __future__ import annotations

import math
import mmap
import re
import urllib.parse
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from .gltf import read_gltf_json
from .scene import (
    FLOAT32_LIMIT,
    REACH_LIMIT,
    Material,
    Scene,
    SceneError,
    SceneObject,
    UnreadableFile,
    check_brightness,
    key_name,
    printable,
    read_input,
)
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
    # the materials with their key paths, for messages
    keyed = [("", materials[0])] + [(f"materials.{key_name(name)}", m)
                                    for name, m in scene.materials.items()]
    base = 0
    for obj in scene.objects:
        for mesh, file_material in _object_meshes(scene.path, obj):
            if obj.material is not None:
                index = named[obj.material]
            elif file_material is not None:
                index = len(materials)
                materials.append(file_material)
                keyed.append((f"{obj.key}.mesh", file_material))
            else:
                index = 0
            mesh = _transformed(mesh, obj)
            with np.errstate(over="ignore", invalid="ignore"):
                _check_reach(scene.path, obj.key, mesh.positions - eye)
            if not obj.smooth:
                mesh = _faceted(mesh)
            positions.append(mesh.positions - eye)
            normals.append(mesh.normals)
            faces.append(mesh.faces + base)
            face_material.append(np.full(len(mesh.faces), index, dtype=np.int32))
            base += len(mesh.positions)
    check_brightness(scene.path, scene.lights, scene.ambient, keyed)  # with the files' own
    if not faces:
        empty = np.zeros((0, 3))
        positions, normals, faces, face_material = [empty], [empty], [empty], [np.zeros(0)]
    return SceneGeometry(
        positions=np.ascontiguousarray(np.concatenate(positions), dtype=np.float32),
        normals=np.ascontiguousarray(np.concatenate(normals), dtype=np.float32),
        faces=np.ascontiguousarray(np.concatenate(faces), dtype=np.int32),
        face_material=np.ascontiguousarray(np.concatenate(face_material), dtype=np.int32),
        materials=tuple(materials), eye=tuple(float(c) for c in eye))


def _check_reach(scene_file: Path, key: str, relative: np.ndarray) -> None:
    """Geometry must fit the float32 tracer and shader, whose distances are squared."""
    reach = float(np.max(np.abs(relative))) if relative.size else 0.0
    if not reach <= REACH_LIMIT:  # NaN from inf - inf fails too
        raise SceneError(scene_file, key, f"reaches {reach:.3g} from the camera; objects must "
                                          f"lie within {REACH_LIMIT:g} of it (the tracer and "
                                          "the shader are float32)")


def _object_meshes(scene_file: Path, obj: SceneObject
                   ) -> list[tuple[TriangleMesh, Material | None]]:
    if obj.shape is not None:
        return [(build_shape(obj.shape, obj.shape_params), None)]
    return load_mesh_file(scene_file, f"{obj.key}.mesh", obj.mesh)


MESH_FORMATS = ("obj", "ply", "stl", "off", "gltf", "glb")  # scene-format.md's list


def load_mesh_file(scene_file: Path, key: str, path: Path
                   ) -> list[tuple[TriangleMesh, Material | None]]:
    """A mesh file as triangle meshes with their own materials (OBJ's MTL, glTF's PBR)."""

    def fail(message: str) -> SceneError:
        return SceneError(scene_file, key, f"{path}: {message}")

    notes: list[str] = []  # warnings, given only if the file loads: an error stays one line

    def warn(message: str) -> None:
        notes.append(message)

    try:
        data = read_input(path, "mesh file")
    except UnreadableFile as err:
        raise fail(str(err)) from None
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in MESH_FORMATS:
        kind = f"an unknown mesh format {path.suffix!r}" if path.suffix else "no suffix"
        raise fail(f"has {kind}; meshes are {', '.join('.' + f for f in MESH_FORMATS)} files")
    if suffix == "obj":
        for library in _check_obj_text(fail, data):
            if not (path.parent / library).is_file():
                warn(f"material library {library!r} not found; its materials are the defaults")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), force="scene", process=False)
    except ImportError:  # trimesh reaches for an optional decoder when bytes are not UTF-8
        raise fail(f"is not a valid {suffix.upper()} file (binary data, not UTF-8 text)"
                   ) from None
    except Exception as err:  # trimesh raises many types for bad files
        raise fail(f"is not a valid {suffix.upper()} file ({type(err).__name__}: {err})"
                   ) from None
    base_colors = _gltf_base_colors(path) if suffix in ("gltf", "glb") else []
    parts, dropped, seen = [], 0, 0
    for node in loaded.graph.nodes_geometry:
        transform, name = loaded.graph[node]
        geom = loaded.geometry[name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        transform = np.asarray(transform, dtype=np.float64)
        if not np.isfinite(transform).all():
            raise fail(f"has a NaN or infinite transform on node {name!r}")
        try:
            material = _file_material(geom, base_colors)
        except (TypeError, ValueError) as err:
            raise fail(f"material of {name!r} cannot be read ({err})") from None
        label = getattr(getattr(geom.visual, "material", None), "name", None) or name
        mesh, degenerate = _checked(fail, warn, geom, transform)
        seen, dropped = seen + 1, dropped + degenerate
        if mesh is not None:
            parts.append((mesh, _checked_material(fail, label, material)))
    if not seen:
        raise fail("has no triangles")
    if not parts:  # a warning first would make two lines of one problem
        raise fail("has no triangles with a non-zero area")
    if dropped:
        warn(f"dropped {dropped} degenerate (zero-area) triangles")
    for note in notes:
        warnings.warn(printable(f"{scene_file}: {key}: {path}: {note}"), GeometryWarning,
                      stacklevel=3)
    return parts


# OBJ's material libraries, MTL's texture maps: a keyword (any case, as trimesh reads them)
# and file names to the end of the line
_MTLLIB = re.compile(rb"^[ \t]*mtllib[ \t]+([^\r\n]+)", re.M | re.I)
_MTL_MAP = re.compile(rb"^[ \t]*(?:map_\w+|bump|disp|decal|refl)[ \t]+([^\r\n]+)",
                      re.M | re.I)


def companion_files(mesh: Path) -> list[Path]:
    """The files a mesh file names, which a render must not overwrite: an OBJ's material
    libraries and their texture maps, a glTF's external buffers and images. Best effort: a
    file that cannot be read or parsed names none (loading it reports what is wrong)."""
    suffix = mesh.suffix.lower()
    try:
        if suffix == ".obj":
            libraries = [mesh.parent / name for name in _names(_MTLLIB, mesh)]
            return libraries + [mesh.parent / name for lib in libraries if lib.is_file()
                                for name in _names(_MTL_MAP, lib)]
        if suffix in (".gltf", ".glb"):
            document = read_gltf_json(mesh)
            uris = [item.get("uri") for key in ("buffers", "images")
                    if isinstance(document.get(key), list)
                    for item in document[key] if isinstance(item, dict)]
            return [mesh.parent / urllib.parse.unquote(uri) for uri in uris
                    if isinstance(uri, str) and not uri.startswith("data:")]
    except (OSError, SceneError):
        return []
    return []


def _names(pattern: re.Pattern, path: Path) -> list[str]:
    """The file names `pattern` finds in a text file, read through a memory map (a large OBJ
    is scanned at the regex engine's speed, without a copy). A line may mean one name with
    spaces (as trimesh reads `mtllib my mats.mtl`), several names (`mtllib a.mtl b.mtl`) or
    options then a name (`map_Kd -s 1 1 1 wood.png`): each reading is protected."""
    with path.open("rb") as file:
        if path.stat().st_size == 0:
            return []
        with mmap.mmap(file.fileno(), 0, access=mmap.ACCESS_READ) as text:
            lines = [m.group(1).decode("utf-8", "replace").strip()
                     for m in pattern.finditer(text)]
    return list(dict.fromkeys(name for line in lines for name in (line, *line.split())))


def _check_obj_text(fail: Callable[[str], SceneError], data: bytes) -> list[str]:
    """The vertex and face lines of an OBJ file, checked with their line numbers: trimesh
    would drop a short vertex, and fail on a bad index with an IndexError that says neither
    which face nor which file. Returns the material libraries (`mtllib`) it names."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise fail(f"is not OBJ text: byte 0x{data[err.start]:02x} at line {line} is not "
                   "UTF-8") from None
    lines = text.splitlines()
    total = sum(1 for line in lines if line.split(maxsplit=1)[:1] == ["v"])
    seen = 0
    libraries = []
    for number, line in enumerate(lines, 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "mtllib":
            libraries += words[1:]
        elif words[0] == "v":
            _check_obj_vertex(fail, number, words[1:])
            seen += 1
        elif words[0] == "f":
            _check_obj_face(fail, number, words[1:], seen, total)
    return libraries


def _check_obj_vertex(fail: Callable[[str], SceneError], number: int, words: list[str]
                      ) -> None:
    if len(words) < 3:
        raise fail(f"line {number}: a vertex needs three coordinates, got {len(words)}")
    for word in words[:3]:
        try:
            x = float(word)
        except ValueError:
            raise fail(f"line {number}: vertex coordinate {word[:40]!r} is not a number"
                       ) from None
        if not math.isfinite(x):
            raise fail(f"line {number}: has a NaN or infinite vertex coordinate ({word[:40]})")


def _check_obj_face(fail: Callable[[str], SceneError], number: int, words: list[str],
                    seen: int, total: int) -> None:
    if len(words) < 3:
        raise fail(f"line {number}: a face needs at least three vertices, got {len(words)}")
    for word in words:
        head = word.split("/", 1)[0]
        try:
            index = int(head)
        except ValueError:
            raise fail(f"line {number}: face index {head[:40]!r} is not an integer") from None
        # OBJ counts from 1; a negative index counts back from the last vertex read so far
        absolute = index if index > 0 else seen + index + 1 if index < 0 else 0
        if not 1 <= absolute <= total:
            raise fail(f"line {number}: face index {index} is out of range: the file has "
                       f"{total} vertices")


def _checked_material(fail: Callable[[str], SceneError], name: str, material: Material | None
                      ) -> Material | None:
    """A material from the mesh file, held to the rules of the scene's own materials."""
    if material is None:
        return None
    colours = {"diffuse": material.diffuse, "specular": material.specular,
               "ambient": material.m_a, "emissive": material.emissive}
    for field_name, rgb in colours.items():
        if not all(math.isfinite(c) and c >= 0 for c in rgb):
            raise fail(f"material {name!r}: {field_name} must be finite and non-negative, "
                       f"got {[float(c) for c in rgb]}")
    if not 0 <= material.shininess <= FLOAT32_LIMIT:
        raise fail(f"material {name!r}: shininess must be from 0 to {FLOAT32_LIMIT:g}, "
                   f"got {material.shininess}")
    return material


def _checked(fail: Callable[[str], SceneError], warn: Callable[[str], None],
             geom: trimesh.Trimesh, transform: np.ndarray) -> tuple[TriangleMesh | None, int]:
    """One part of a mesh file, checked and repaired; None if it has only degenerate
    triangles, with the number of degenerate triangles dropped."""
    positions = np.asarray(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces, dtype=np.int64)
    if not np.isfinite(positions).all():
        raise fail("has NaN or infinite vertex coordinates")
    if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
        raise fail(f"has face indices outside its {len(positions)} vertices")
    # trimesh keeps the file's normals in its cache; computed ones are not there yet.
    from_file = "vertex_normals" in geom._cache
    normals = np.asarray(geom.vertex_normals, dtype=np.float64) if from_file else None
    linear = transform[:3, :3]
    det = float(np.linalg.det(linear))
    if not (np.isfinite(det) and abs(det) > 1e-300):
        raise fail("has a node transform that flattens it (a scale of 0)")
    if det < 0:  # a mirroring transform turns the triangles inside out: wind them back
        faces = faces[:, ::-1]
    positions = positions @ linear.T + transform[:3, 3]
    if normals is not None:
        with np.errstate(invalid="ignore", over="ignore"):  # bad normals: replaced below
            normals = normals @ np.linalg.inv(linear)

    v = positions[faces]
    cross = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
    area2 = np.linalg.norm(cross, axis=1)
    scale2 = np.linalg.norm(v[:, 1] - v[:, 0], axis=1) * np.linalg.norm(v[:, 2] - v[:, 0], axis=1)
    degenerate = ~(area2 > 1e-12 * scale2)
    faces, cross = faces[~degenerate], cross[~degenerate]
    if len(faces) == 0:
        return None, int(degenerate.sum())

    if normals is not None:
        unit, ok = _unit_rows(normals)
        if not ok.all():
            warn(f"{(~ok).sum()} NaN, infinite or zero-length normals in the file, recomputed "
                 "from the faces")
            normals = None
        else:
            normals = unit
    if normals is None:
        normals = _area_weighted_normals(len(positions), faces, cross)
    return TriangleMesh(positions, normals, faces), int(degenerate.sum())


def _unit_rows(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each row scaled to unit length, and which rows could be (finite and non-zero). Rows
    are first divided by their largest component, so that no square under- or overflows."""
    big = np.max(np.abs(x), axis=1, keepdims=True)
    ok = (np.isfinite(big) & (big > 0))[:, 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = np.where(ok[:, None], x / np.where(ok[:, None], big, 1.0), 0.0)
    length = np.linalg.norm(scaled, axis=1, keepdims=True)
    return np.where(ok[:, None], scaled / np.where(ok[:, None], length, 1.0), 0.0), ok


def _area_weighted_normals(count: int, faces: np.ndarray, cross: np.ndarray) -> np.ndarray:
    """Vertex normals as the sum of the adjacent faces' area-weighted normals."""
    acc = np.zeros((count, 3))
    for corner in range(3):
        np.add.at(acc, faces[:, corner], cross)
    length = np.linalg.norm(acc, axis=1, keepdims=True)
    # A vertex used by no face (or by faces that cancel) gets any unit normal: it is never hit.
    return np.where(length > 0, acc / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])


def _file_material(geom: trimesh.Trimesh, base_colors: list[tuple[float, ...]]
                   ) -> Material | None:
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
        return pbr_to_phong(material, base_colors)
    return None


def _gltf_base_colors(path: Path) -> list[tuple[float, ...]]:
    """Every material's baseColorFactor as the glTF file states it (RGBA floats; the default
    for a material without one); none if the JSON cannot be read (trimesh then reports)."""
    try:
        materials = read_gltf_json(path).get("materials")
    except SceneError:
        return []
    colors = []
    for material in materials if isinstance(materials, list) else []:
        pbr = material.get("pbrMetallicRoughness") if isinstance(material, dict) else None
        factor = pbr.get("baseColorFactor") if isinstance(pbr, dict) else None
        if factor is None:
            factor = [1.0, 1.0, 1.0, 1.0]
        if (isinstance(factor, list) and len(factor) == 4
                and all(isinstance(c, int | float) for c in factor)):
            colors.append(tuple(float(c) for c in factor))
    return colors


def _unquantized(rgba8: np.ndarray, base_colors: list[tuple[float, ...]]) -> np.ndarray:
    """trimesh hands a glTF base colour over in 8 bits; the file's own floats where they are
    the only ones that round to it (materials are not named reliably, so they are matched by
    value), else the 8-bit value / 255."""
    exact = {c for c in base_colors
             if np.all(np.abs(np.asarray(c) * 255 - rgba8) <= 0.5 + 1e-6)}
    return np.asarray(exact.pop()) if len(exact) == 1 else rgba8 / 255.0


def pbr_to_phong(material, base_colors: Sequence[tuple[float, ...]] = ()) -> Material:
    """glTF metallic-roughness to Phong (docs/gltf.md). The base colour is m_d and m_a (as
    the spec says); the highlight follows the roughness r: sh = 2 / r^4 - 2, the Blinn-Phong
    exponent whose lobe matches a microfacet lobe of alpha = r^2 (capped at 10,000, r floored
    at 0.03), and m_s = F0 (1 - r), with F0 = 0.04 for a dielectric and the base colour for
    a metal (mixed by metallic), so that a fully rough surface shows no highlight.
    """
    def factor(value, default):
        return default if value is None else value

    base = np.asarray(factor(material.baseColorFactor, [1.0, 1.0, 1.0, 1.0]), dtype=np.float64)
    if np.issubdtype(np.asarray(material.baseColorFactor).dtype, np.integer):
        base = _unquantized(base, list(base_colors))
    diffuse = tuple(float(c) for c in base[:3])
    rough = min(max(float(factor(material.roughnessFactor, 1.0)), 0.0), 1.0)
    metal = min(max(float(factor(material.metallicFactor, 1.0)), 0.0), 1.0)
    shininess = min(2.0 / max(rough, 0.03) ** 4 - 2.0, 1e4)
    specular = tuple((0.04 * (1 - metal) + c * metal) * (1 - rough) for c in diffuse)
    emissive = tuple(float(c) for c in factor(material.emissiveFactor, (0.0, 0.0, 0.0)))
    return Material(diffuse=diffuse, specular=specular, shininess=max(shininess, 0.0),
                    ambient=diffuse, emissive=emissive)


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
    with np.errstate(over="ignore", invalid="ignore"):  # inf or NaN: _check_reach refuses it
        positions = (mesh.positions * scale) @ rot.T + np.asarray(obj.translate)
    # min(scale) / scale is the inverse scale times a positive factor: in (0, 1], so a tiny
    # scale cannot overflow it to inf (normals / 1e-310 would); the direction is the same.
    normals = (mesh.normals * (scale.min() / scale)) @ rot.T
    return TriangleMesh(positions, _unit_rows(normals)[0], mesh.faces)


def _faceted(mesh: TriangleMesh) -> TriangleMesh:
    """Flat shading: unshared vertices, each carrying its facet's geometric normal."""
    v = mesh.positions[mesh.faces]
    n, _ = _unit_rows(np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0]))
    return TriangleMesh(v.reshape(-1, 3), np.repeat(n, 3, axis=0),
                        np.arange(3 * len(mesh.faces), dtype=np.int64).reshape(-1, 3))
