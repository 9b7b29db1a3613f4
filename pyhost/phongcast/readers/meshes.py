"""Mesh files (OBJ with its MTL, PLY, STL, OFF, glTF and GLB), read by trimesh, checked and
repaired into triangle meshes with their own materials.

Every problem names the scene file, the object's key path and the mesh file; repairs that
let the render go on (degenerate triangles dropped, bad normals recomputed, a missing
material library) are GeometryWarnings.
"""

from __future__ import annotations

import functools
import io
import json
import math
import os
import re
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..budget import DEFAULT_MEMORY_BUDGET, GeometryBudget
from ..errors import FieldError, SceneError, printable
from ..model import Material
from ..triangles import TriangleMesh, area_weighted_normals, faceted, unit_rows
from ..values import short
from .assets import Assets, gltf_uris, obj_library, resolve
from .files import UnreadableFile, read_input
from .gltf import (
    GLTF_SUFFIXES,
    StatedMaterial,
    flattened,
    glb_bytes,
    mesh_instances,
    mesh_triangles,
    parse_gltf,
    pbr_to_phong,
    read_gltf_json,
    stated_materials,
    world_matrices,
)

if TYPE_CHECKING:
    import trimesh


class GeometryWarning(UserWarning):
    """A documented repair of a mesh file: the render goes on, the user is told."""


MESH_FORMATS = (".obj", ".ply", ".stl", ".off", *GLTF_SUFFIXES)  # scene-format.md's list


def load_mesh_file(scene_file: Path | None, key: str, path: Path,
                   budget: GeometryBudget | None = None
                   ) -> list[tuple[TriangleMesh, Material | None]]:
    """A mesh file as triangle meshes with their own materials (OBJ's MTL, glTF's PBR)."""
    parts, notes = read_mesh_file(scene_file, key, path, budget)
    give_notes(scene_file, key, path, notes)
    return parts


def give_notes(scene_file: Path | None, key: str, path: Path, notes: list[str]) -> None:
    """The repairs a mesh file needed, as GeometryWarnings naming where it is used (a mesh
    file rendered on its own is named once)."""
    where = f"{scene_file}: {key}: " if scene_file is not None else ""
    for note in notes:
        warnings.warn(printable(f"{where}{path}: {note}"), GeometryWarning, stacklevel=4)


def read_mesh_file(scene_file: Path | None, key: str, path: Path,
                   budget: GeometryBudget | None = None
                   ) -> tuple[list[tuple[TriangleMesh, Material | None]], list[str]]:
    """load_mesh_file's work without its warnings: the parts, and the notes to give. Its
    triangles are counted before they are built (from the OBJ's face lines, the glTF's
    accessors times the nodes that place them, or trimesh's parse of the other formats) and
    spent from `budget` (by default, the default memory budget's)."""
    import trimesh  # here, not at the top: a render whose meshes are cached never needs it

    budget = budget if budget is not None else GeometryBudget(DEFAULT_MEMORY_BUDGET)

    def fail(message: str) -> SceneError:
        return SceneError(scene_file, key, f"{path}: {message}")

    notes: list[str] = []  # warnings, given only if the file loads: an error stays one line

    def warn(message: str) -> None:
        notes.append(message)

    def spend(triangles: int, what: str) -> None:
        budget.take(scene_file, key, triangles, f"{path}: {what}")

    try:
        data = read_input(path, "mesh file", budget.read_limit)
    except UnreadableFile as err:
        raise fail(str(err)) from None
    suffix = path.suffix.lower()
    if suffix not in MESH_FORMATS:
        kind = f"an unknown mesh format {path.suffix!r}" if path.suffix else "no suffix"
        raise fail(f"has {kind}; meshes are {', '.join(MESH_FORMATS)} files")
    fmt = suffix.lstrip(".").upper()
    assets = Assets(path.parent, budget.read_limit)
    stated: list[StatedMaterial] = []
    if suffix == ".obj":
        library, triangles = _check_obj_text(fail, data)
        spend(triangles, "its faces")
        if library is not None:
            _read_library(assets, warn, library)
    elif suffix in GLTF_SUFFIXES:
        try:
            doc, binary = parse_gltf(data)
        except ValueError as err:
            raise fail(f"is not a valid {fmt} file ({err})") from None
        instances = _gltf_instances(fail, path, doc)
        spend(sum(mesh_triangles(doc, mesh) for _, mesh, _ in instances),
              f"{len(instances)} mesh instances")
        _read_buffers(fail, assets, doc)
        flat = flattened(doc, instances)
        data = json.dumps(flat).encode() if suffix == ".gltf" else glb_bytes(flat, binary)
        stated = stated_materials(doc)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            # from the bytes read above, through `assets`: trimesh opens no file itself
            loaded = trimesh.load(io.BytesIO(data), file_type=suffix.lstrip("."),
                                  resolver=assets, force="scene", process=False)
    except ImportError:  # trimesh reaches for an optional decoder when bytes are not UTF-8
        raise fail(f"is not a valid {fmt} file (binary data, not UTF-8 text)"
                   ) from None
    except Exception as err:  # trimesh raises many types for bad files
        raise fail(f"is not a valid {fmt} file ({type(err).__name__}: {err})"
                   ) from None
    instances = [loaded.graph[node] for node in loaded.graph.nodes_geometry]
    if suffix not in (".obj", *GLTF_SUFFIXES):  # their triangles were counted from the file
        spend(sum(len(getattr(loaded.geometry[name], "faces", ())) for _, name in instances),
              "its faces")
    parts, dropped, seen = [], 0, 0
    for transform, name in instances:
        geom = loaded.geometry[name]
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        transform = np.asarray(transform, dtype=np.float64)
        if not np.isfinite(transform).all():
            raise fail(f"has a NaN or infinite transform on node {name!r}")
        label = getattr(getattr(geom.visual, "material", None), "name", None) or name
        material = _checked_material(fail, label, _file_material, geom, stated)
        mesh, degenerate = _checked(fail, warn, geom, transform,
                                    flat_without_normals=suffix in GLTF_SUFFIXES)
        seen, dropped = seen + 1, dropped + degenerate
        if mesh is not None:
            parts.append((mesh, material))
    if not seen:
        raise fail("has no triangles")
    if not parts:  # a warning first would make two lines of one problem
        raise fail("has no triangles with a non-zero area")
    if dropped:
        warn(f"dropped {dropped} degenerate (zero-area) triangles")
    return parts, notes


def _read_library(assets: Assets, warn: Callable[[str], None], name: str) -> None:
    """Hand trimesh the OBJ's material library if phongcast reads it, else say why not: the
    materials are then the defaults."""
    asset = resolve(assets.folder, name, percent_encoded=False)
    if asset.path is None:
        warn(f"material library {name!r} {asset.refused}; its materials are the defaults")
        return
    try:
        assets.allowed[name] = read_input(asset.path, "material library", assets.limit)
    except UnreadableFile as err:
        reason = "not found" if str(err) == "no such file" else str(err)
        warn(f"material library {name!r} {reason}; its materials are the defaults")


def _read_buffers(fail: Callable[[str], SceneError], assets: Assets, doc: dict) -> None:
    """Read a glTF's external buffers for trimesh, each named by its key path if it cannot be
    (its images are never read: phongcast's materials have no textures)."""
    for index, uri in gltf_uris(doc, "buffers"):
        asset = resolve(assets.folder, uri, percent_encoded=True)
        where = f"buffers[{index}].uri {short(repr(uri))}"
        if asset.path is None:
            raise fail(f"{where} {asset.refused}")
        try:
            assets.allowed[uri] = read_input(asset.path, "glTF buffer", assets.limit)
        except UnreadableFile as err:
            raise fail(f"{where}: {asset.path} {err}") from None


def _gltf_instances(fail: Callable[[str], SceneError], path: Path, doc: dict
                    ) -> list[tuple[int, int, np.ndarray]]:
    """The mesh instances of a glTF document with their world matrices, composed here."""
    try:
        instances = mesh_instances(doc, world_matrices(doc, path))
    except SceneError as err:
        raise fail(f"{err.key}: {err.message}" if err.key else err.message) from None
    except (KeyError, IndexError, TypeError, ValueError, AttributeError) as err:
        raise fail(f"is not a valid glTF scene ({type(err).__name__}: {err})") from None
    for index, _, matrix in instances:
        if not np.isfinite(matrix).all():
            raise fail(f"has a NaN or infinite transform on node {index}")
    return instances


# MTL's texture maps: a keyword (any case, as trimesh reads them) and file names to the end of
# the line
_MTL_MAP = re.compile(rb"^[ \t]*(?:map_\w+|bump|disp|decal|refl)[ \t]+([^\r\n]+)",
                      re.M | re.I)


def _obj_library_of(mesh: Path) -> str | None:
    """The OBJ's mtllib line, read once per version of the file: a render checks its outputs
    against its inputs before it traces and again as it writes, and reading a 70k-triangle
    OBJ to find that line took 11 ms each time (cProfile of RenderResult.write)."""
    try:
        info = os.stat(mesh)
    except OSError:  # as an unreadable file: it names nothing
        return None
    return _obj_library_cached(os.path.realpath(mesh), info.st_ino, info.st_size,
                               info.st_mtime_ns)


@functools.lru_cache(maxsize=64)
def _obj_library_cached(path: str, inode: int, size: int, mtime_ns: int) -> str | None:
    # the file's identity and version are the key; its bytes are read only on a miss
    return obj_library(read_input(Path(path), "mesh file").decode("utf-8"))


def companion_files(mesh: Path) -> list[Path]:
    """The files a mesh file names, which a render must not overwrite: the OBJ's material
    library (each word of its line too) and the texture maps it names, a glTF's external
    buffers and images, each where readers/assets.py resolves it. Best effort: a file that
    cannot be read or parsed names none (loading it reports what is wrong)."""
    suffix = mesh.suffix.lower()
    try:
        if suffix == ".obj":
            name = _obj_library_of(mesh)
            if name is None:
                return []
            libraries = [resolve(mesh.parent, n, percent_encoded=False)
                         for n in dict.fromkeys((name, *name.split()))]
            found = [a.path for a in libraries if a.path is not None]
            maps = [resolve(mesh.parent, n, percent_encoded=False)
                    for library in found for n in _names(_MTL_MAP, _text_of(library))]
            return found + [a.path for a in maps if a.path is not None]
        if suffix in GLTF_SUFFIXES:
            document = read_gltf_json(mesh)
            assets = [resolve(mesh.parent, uri, percent_encoded=True)
                      for key in ("buffers", "images") for _, uri in gltf_uris(document, key)]
            return [a.path for a in assets if a.path is not None]
    except (UnreadableFile, UnicodeDecodeError, SceneError):
        return []
    return []


def _text_of(library: Path) -> bytes:
    try:
        return read_input(library, "material library")
    except UnreadableFile:
        return b""


def _names(pattern: re.Pattern, text: bytes) -> list[str]:
    """The file names `pattern` finds in a text. A line may mean one name with spaces, or
    options then a name (`map_Kd -s 1 1 1 wood.png`): each reading is protected."""
    lines = [m.group(1).decode("utf-8", "replace").strip() for m in pattern.finditer(text)]
    return list(dict.fromkeys(name for line in lines for name in (line, *line.split())))


def _check_obj_text(fail: Callable[[str], SceneError], data: bytes) -> tuple[str | None, int]:
    """The vertex and face lines of an OBJ file, checked with their line numbers: trimesh
    would drop a short vertex, and fail on a bad index with an IndexError that says neither
    which face nor which file. Returns the material library trimesh reads (assets.obj_library)
    and the triangles of the faces (a face of k vertices is k - 2)."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise fail(f"is not OBJ text: byte 0x{data[err.start]:02x} at line {line} is not "
                   "UTF-8") from None
    lines = text.splitlines()
    total = sum(1 for line in lines if line.split(maxsplit=1)[:1] == ["v"])
    seen = triangles = 0
    for number, line in enumerate(lines, 1):
        words = line.split()
        if not words:
            continue
        if words[0] == "v":
            _check_obj_vertex(fail, number, words[1:])
            seen += 1
        elif words[0] == "f":
            _check_obj_face(fail, number, words[1:], seen, total)
            triangles += len(words) - 3
    return obj_library(text), triangles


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


def _checked_material(fail: Callable[[str], SceneError], name: str,
                      make: Callable[..., Material | None], *args: object) -> Material | None:
    """A material from the mesh file, made by `make(*args)` (and so held to the model's
    rules), its errors under its name."""
    try:
        return make(*args)
    except FieldError as err:
        raise fail(f"material {name!r}: {err.key}: {err.message}") from None
    except (TypeError, ValueError) as err:
        raise fail(f"material {name!r} cannot be read ({err})") from None


def _checked(fail: Callable[[str], SceneError], warn: Callable[[str], None],
             geom: trimesh.Trimesh, transform: np.ndarray, flat_without_normals: bool = False
             ) -> tuple[TriangleMesh | None, int]:
    """One part of a mesh file, checked and repaired; None if it has only degenerate
    triangles, with the number of degenerate triangles dropped. Normals the file does not
    give are computed: welded smooth ones, or, for a glTF primitive without NORMAL
    (`flat_without_normals`), flat facets as the glTF spec says (3.7.2.1)."""
    positions = np.asarray(geom.vertices, dtype=np.float64)
    faces = np.asarray(geom.faces, dtype=np.int64)
    if not np.isfinite(positions).all():
        raise fail("has NaN or infinite vertex coordinates")
    if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
        raise fail(f"has face indices outside its {len(positions)} vertices")
    # trimesh keeps the file's normals in its cache; computed ones are not there yet (its glTF
    # reader passes a primitive's NORMAL as vertex_normals exactly when the primitive has one).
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
        unit, ok = unit_rows(normals)
        if not ok.all():
            warn(f"{(~ok).sum()} NaN, infinite or zero-length normals in the file, recomputed "
                 "from the faces")
            normals = None
        else:
            normals = unit
    if normals is None and flat_without_normals and not from_file:
        return faceted(positions, faces), int(degenerate.sum())
    if normals is None:
        normals = area_weighted_normals(positions, faces, cross)
    return TriangleMesh(positions, normals, faces), int(degenerate.sum())


def _file_material(geom: trimesh.Trimesh, stated: list[StatedMaterial]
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
    from trimesh.visual.material import PBRMaterial

    if isinstance(material, PBRMaterial):
        return pbr_to_phong(material, stated)
    return None
