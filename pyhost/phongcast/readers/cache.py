"""A cache of parsed, checked mesh files, so that a mesh file is parsed once, not per render.

Parsing and checking an OBJ of 70k triangles takes about 0.25 s (trimesh, and the line checks
of meshes.py); a cache entry loads in a few milliseconds, and a render whose meshes all come
from the cache does not import trimesh at all.

Where: $PHONGCAST_CACHE_DIR, else $XDG_CACHE_HOME/phongcast, else ~/.cache/phongcast; the
entries are meshes/v<LOADER_VERSION>/<sha[:2]>/<sha256><suffix>.mesh. The key is the sha256
of the file's bytes with its suffix (the same bytes are another format under another
suffix) and LOADER_VERSION; the entry also records, and checks at every use, trimesh's
version and the sha256 of each file the mesh names (an OBJ's MTL libraries and their maps, a
glTF's buffers and images; or that it is missing, since a missing MTL changes the materials
and gives a warning, which a cached load gives again). An entry is used only if every check
passes and its arrays hash to the digest it records: anything else (another version, a
changed MTL, a truncated, corrupt or foreign file) is a miss: the file is parsed again and
the entry rewritten. Writers write a temporary file in the entry's folder and rename it over
the entry, so that a reader sees a whole entry or none, whoever else writes at the time.

PHONGCAST_NO_CACHE=1 (the command line's --no-cache) reads every mesh file afresh and writes
no entry. A cache that cannot be written (read-only, full) is skipped without a word: it
only saves time.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import struct
import tempfile
from pathlib import Path

import numpy as np

from ..budget import DEFAULT_MEMORY_BUDGET, GeometryBudget
from ..errors import SceneError
from ..model import Material
from ..triangles import TriangleMesh
from .files import UnreadableFile, read_input
from .meshes import companion_files, give_notes, read_mesh_file

# Raise when what read_mesh_file makes of the same bytes changes (its checks and repairs):
# entries of other versions are then never read.
LOADER_VERSION = 1
MAGIC = b"PCMESH\x00\x01"
ALIGN = 64  # bytes: each array starts on a cache line, as buffers.py's arrays do
ARRAYS = ("positions", "normals", "faces")  # TriangleMesh's, in this order per part

Parts = list[tuple[TriangleMesh, Material | None]]
NO_CACHE = "PHONGCAST_NO_CACHE"  # set (and not 0): no entry is read or written


def cache_root() -> Path | None:
    """phongcast's cache folder, or None when caching is switched off."""
    if os.environ.get(NO_CACHE, "").strip() not in ("", "0"):
        return None
    if os.environ.get("PHONGCAST_CACHE_DIR"):
        return Path(os.environ["PHONGCAST_CACHE_DIR"])
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "phongcast"


def load_mesh_cached(scene_file: Path | None, key: str, path: Path,
                     budget: GeometryBudget | None = None) -> Parts:
    """load_mesh_file, through the cache: the same meshes, materials and warnings, and the
    same spending of the geometry budget (a cached mesh's triangles are counted too)."""
    budget = budget if budget is not None else GeometryBudget(DEFAULT_MEMORY_BUDGET)
    root = cache_root()
    if root is None:
        return _parsed(scene_file, key, path, None, budget)
    try:
        data = read_input(path, "mesh file", budget.read_limit)
    except UnreadableFile:  # the parser says why, in its words
        return _parsed(scene_file, key, path, None, budget)
    entry = root / "meshes" / f"v{LOADER_VERSION}" / _name(data, path)
    found = read_entry(entry, path)
    if found is None:
        return _parsed(scene_file, key, path, entry, budget)
    parts, notes = found
    budget.take(scene_file, key, sum(len(mesh.faces) for mesh, _ in parts),
                f"{path}: its faces")
    give_notes(scene_file, key, path, notes)
    return parts


def _name(data: bytes, path: Path) -> str:
    digest = hashlib.sha256(data).hexdigest()
    return f"{digest[:2]}/{digest}{path.suffix.lower()}.mesh"


def _parsed(scene_file: Path | None, key: str, path: Path, entry: Path | None,
            budget: GeometryBudget) -> Parts:
    parts, notes = read_mesh_file(scene_file, key, path, budget)
    if entry is not None:
        with contextlib.suppress(OSError):  # a cache only saves time
            write_entry(entry, path, parts, notes)
    give_notes(scene_file, key, path, notes)
    return parts


@functools.cache
def _trimesh_version() -> str:
    from importlib.metadata import version  # trimesh's own import takes 0.1 s

    return version("trimesh")


def _companions(path: Path, names: list[str] | None = None) -> list[list[str | None]]:
    """Each file the mesh file names (`names`, relative to its folder; by default found in
    it, companion_files), with its sha256 (None: no such file). An entry's names need not be
    found again: they follow from the mesh file's bytes, which the entry's name fixes, and
    from its libraries' bytes, which their digests fix."""
    if names is None:
        names = [os.path.relpath(c, path.parent) for c in companion_files(path)]
    out: list[list[str | None]] = []
    for name in names:
        try:
            digest = hashlib.sha256(read_input(path.parent / name, "file")).hexdigest()
        except UnreadableFile:
            digest = None
        out.append([name, digest])
    return out


def _pad(n: int) -> int:
    return -n % ALIGN


def write_entry(entry: Path, path: Path, parts: Parts, notes: list[str]) -> None:
    arrays = [np.ascontiguousarray(getattr(mesh, name)) for mesh, _ in parts for name in ARRAYS]
    table, offset = [], 0
    for a in arrays:
        table.append([a.dtype.str, list(a.shape), offset])
        offset += a.nbytes + _pad(a.nbytes)
    payload = bytearray(offset)
    for a, (_, _, start) in zip(arrays, table, strict=True):
        payload[start:start + a.nbytes] = a.tobytes()
    header = json.dumps({
        "loader": LOADER_VERSION, "trimesh": _trimesh_version(),
        "companions": _companions(path), "notes": notes,
        "materials": [None if m is None else _material_fields(m) for _, m in parts],
        "arrays": table, "payload_sha256": hashlib.sha256(payload).hexdigest(),
    }).encode()
    head = MAGIC + struct.pack("<Q", len(header)) + header
    head += bytes(_pad(len(head)))
    entry.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=entry.parent, prefix=f".{entry.name}.", suffix=".part")
    try:
        with os.fdopen(fd, "wb") as file:
            file.write(head)
            file.write(payload)
            file.flush()
            os.fsync(file.fileno())
        os.replace(tmp, entry)  # atomic: readers see the old entry or this one, whole
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _material_fields(m: Material) -> dict:
    return {"diffuse": m.diffuse, "specular": m.specular, "shininess": m.shininess,
            "ambient": m.ambient, "emissive": m.emissive}


def _material(fields: dict | None) -> Material | None:
    if fields is None:
        return None
    # JSON keeps every float exactly (shortest repr); tuples as the model holds them
    return Material(**{k: tuple(v) if isinstance(v, list) else v for k, v in fields.items()})


def read_entry(entry: Path, path: Path) -> tuple[Parts, list[str]] | None:
    """The parts and notes of a cache entry of `path`, or None for a miss: no entry, or one
    that fails any check (see the module's doc)."""
    try:
        with entry.open("rb") as file:  # into a bytearray: the arrays are writable views
            blob = bytearray(os.fstat(file.fileno()).st_size)
            if file.readinto(blob) != len(blob):
                return None
    except OSError:
        return None
    try:
        if blob[:len(MAGIC)] != MAGIC:
            return None
        (size,) = struct.unpack_from("<Q", blob, len(MAGIC))
        start = len(MAGIC) + 8
        header = json.loads(blob[start:start + size])
        if header["loader"] != LOADER_VERSION or header["trimesh"] != _trimesh_version():
            return None
        companions = header["companions"]
        if companions != _companions(path, [str(name) for name, _ in companions]):
            return None
        begin = start + size + _pad(start + size)
        payload = memoryview(blob)[begin:]
        if hashlib.sha256(payload).hexdigest() != header["payload_sha256"]:
            return None
        arrays = []
        for dtype, shape, offset in header["arrays"]:
            count = int(np.prod(shape))
            arrays.append(np.frombuffer(payload, np.dtype(dtype), count, offset)
                          .reshape(shape))
        materials = [_material(m) for m in header["materials"]]
        if len(arrays) != len(ARRAYS) * len(materials):
            return None
        parts = [(TriangleMesh(*arrays[i * 3:i * 3 + 3]), material)
                 for i, material in enumerate(materials)]
        return parts, [str(note) for note in header["notes"]]
    except (ValueError, KeyError, TypeError, IndexError, struct.error, SceneError):
        return None
