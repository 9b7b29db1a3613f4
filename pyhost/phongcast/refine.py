"""Where adaptive sampling refines: the pixels whose 3x3 neighbourhood in the one-sample first
pass shows a discontinuity (docs/antialiasing.md has the thresholds and why).

Two neighbouring pixels a, b (of the 8 around each pixel) are discontinuous when
- they see different objects or materials, or one hits and the other misses;
- their depths jump: |t_a - t_b| > DEPTH_JUMP min(t_a, t_b);
- the normals of the triangles they hit turn by more than NORMAL_ANGLE degrees;
- their beauty contrasts: with c' = max(c, CONTRAST_FLOOR) in a channel,
  min(c'_a, c'_b) < (1 - CONTRAST) max(c'_a, c'_b), about |c_a - c_b| > CONTRAST max(c_a, c_b).
Both pixels of such a pair are refined: the discontinuity lies between their centres, in
either of them.

Two implementations give the same pixels bit for bit (the same float32 arithmetic in the same
order): refine.c, in the packet tracer's native library (one pass, on every core), where the
render has it; NumPy in bands of rows otherwise.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from .cores import cores
from .embree import PacketTracer, run_threads
from .geometry import SceneGeometry
from .hits import HitBuffer

DEPTH_JUMP = 0.05  # relative: 5 cm at 1 m; a grazing plane's rows differ by less, mostly
NORMAL_ANGLE = 30.0  # degrees; a smooth mesh's facets turn by far less between pixels
# relative, per channel of the linear beauty. A smooth gradient needs no samples (the centre
# is the pixel's mean to second order); at 0.1 the 69,696-triangle mesh of bench/antialias.py
# refined 5.2% of its 1920x1080 pixels, at 0.2 2.5%, with the same edge error and an error
# 0.1% larger at the pixels antialiasing changes (measured at 960x540 against 64 samples)
CONTRAST = 0.2
CONTRAST_FLOOR = 0.002  # linear, 6.6/255 in sRGB: darker values count as this

# The four pairings of a pixel with a neighbour, as (rows, columns) offsets: with the pixel
# itself at both ends of each, every pair of the 3x3 neighbourhoods is seen once.
_PAIRS = ((0, 1), (1, 0), (1, 1), (1, -1))


def face_normals(geometry: SceneGeometry, packets: PacketTracer | None = None) -> np.ndarray:
    """The unit geometric normal of every triangle, planar, and (0, 0, 1) for a miss after
    the last: (3, F + 1) float32. (A miss's normal matters only beside another miss, whose
    ids are equal: a unit one keeps that pair continuous.) In float32, refine.c's arithmetic
    where `packets` has it: n = e1 x e2 (np.cross's products and difference), divided by
    sqrt((n0 n0 + n1 n1) + n2 n2)."""
    count = geometry.triangle_count
    out = np.empty((3, count + 1), np.float32)
    out[:, count] = (0, 0, 1)
    if packets is not None:
        positions = np.ascontiguousarray(geometry.positions, dtype=np.float32)
        faces = np.ascontiguousarray(geometry.faces, dtype=np.int32)
        packets.shim.pc_face_normals(positions.ctypes.data, faces.ctypes.data, count,
                                     count + 1, out.ctypes.data)
        return out
    p = geometry.positions[geometry.faces].astype(np.float32, copy=False)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = n[:, 0] * n[:, 0]
    length += n[:, 1] * n[:, 1]
    length += n[:, 2] * n[:, 2]
    np.sqrt(length, out=length)
    np.divide(n.T, length, out=out[:, :count], where=length > 0)
    out[:, :count][:, length == 0] = 0
    return out


def surface_ids(geometry: SceneGeometry) -> np.ndarray:
    """A number a triangle for its (object, material): equal where both are, and -1 for a
    miss after the last: (F + 1,) int64."""
    ids = geometry.face_object.astype(np.int64) * len(geometry.materials) \
        + geometry.face_material
    return np.append(ids, -1)


def _shifted(a: np.ndarray, dy: int, dx: int) -> tuple[np.ndarray, np.ndarray]:
    """The (..., H, W) array against itself moved by (dy, dx): the overlapping views."""
    h, w = a.shape[-2:]
    x0, x1 = max(0, -dx), w - max(0, dx)
    return a[..., :h - dy, x0:x1], a[..., dy:, x0 + dx:x1 + dx]


BAND_ROWS = 64  # rows tested at a time: their planes stay in the cache
FAR = np.float32(1e30)  # the depth of a miss, for the depth test
F32 = np.float32
# the thresholds in the float32 both implementations compare in
LIMITS = (F32(DEPTH_JUMP), F32(math.cos(math.radians(NORMAL_ANGLE))), F32(1 - CONTRAST),
          F32(CONTRAST_FLOOR), FAR)


def discontinuities(hits: HitBuffer, beauty: np.ndarray, geometry: SceneGeometry,
                    packets: PacketTracer | None = None, threads: int | None = None
                    ) -> np.ndarray:
    """The flat indices (ascending) of the pixels to refine, from the first pass's hits and
    its beauty planes, (4, H, W). packets: the render's native packet tracer, whose library
    tests the image on `threads` threads (all cores by default); None: NumPy."""
    ids, normals = surface_ids(geometry), face_normals(geometry, packets)
    if packets is not None:
        refine = _native(packets, hits, beauty, ids, normals, threads or cores())
    else:
        refine = _numpy(hits, beauty, ids, normals)
    return np.flatnonzero(refine)


class RefineImage(ctypes.Structure):
    """struct pc_refine_image of refine.c."""

    _fields_ = [("width", ctypes.c_int), ("height", ctypes.c_int), ("prim", ctypes.c_void_p),
                ("t", ctypes.c_void_p), ("rgb", ctypes.c_void_p), ("plane", ctypes.c_long),
                ("surface", ctypes.c_void_p), ("normals", ctypes.c_void_p),
                ("faces", ctypes.c_long)]


class RefineLimits(ctypes.Structure):
    """struct pc_refine_limits of refine.c."""

    _fields_ = [(name, ctypes.c_float)
                for name in ("depth_jump", "cos_limit", "keep", "floor", "far")]


def _native(packets: PacketTracer, hits: HitBuffer, beauty: np.ndarray, ids: np.ndarray,
            normals: np.ndarray, threads: int) -> np.ndarray:
    """refine.c over bands of rows, one a thread; each band's marks below its last row come
    back in a row of their own, ORed into the next band's first row here."""
    height, width = hits.height, hits.width
    rgb = np.ascontiguousarray(beauty[:3], dtype=np.float32)
    image = RefineImage(width, height, hits.prim.ctypes.data, hits.t.ctypes.data,
                        rgb.ctypes.data, width * height, ids.ctypes.data, normals.ctypes.data,
                        len(ids) - 1)
    limits = RefineLimits(*LIMITS)
    refine = np.zeros((height, width), np.uint8)
    threads = max(1, min(threads, height))
    bounds = [height * i // threads for i in range(threads + 1)]
    spills = np.zeros((threads, width), np.uint8)
    done = [0] * threads

    def band(i: int) -> None:
        scratch = np.empty(-(-packets.shim.pc_refine_scratch(width) // 8), np.int64)
        done[i] = packets.shim.pc_discontinuities(
            ctypes.byref(image), ctypes.byref(limits), bounds[i], bounds[i + 1],
            refine.ctypes.data, spills[i].ctypes.data, scratch.ctypes.data)

    run_threads(band, threads)
    if min(done) < 0:
        raise RuntimeError(f"the discontinuity test refused its arguments ({done})")
    for i in range(threads - 1):
        refine[bounds[i + 1]] |= spills[i]
    return refine.view(bool)


def _numpy(hits: HitBuffer, beauty: np.ndarray, ids: np.ndarray, normals: np.ndarray
           ) -> np.ndarray:
    """The test in NumPy, in bands of rows, each with the row below it (the pairs across the
    band's edge): on the whole image at once, every operation made an image-sized temporary,
    a fresh mapping whose page faults cost more than the arithmetic (2.5x as long at
    1920x1080, measured). A miss's triangle is the one after the last (its entries)."""
    height, width = hits.height, hits.width
    miss = np.int32(len(ids) - 1)
    refine = np.zeros((height, width), bool)
    for row in range(0, height, BAND_ROWS):
        rows = slice(row, min(row + BAND_ROWS + 1, height))
        pixels = slice(rows.start * width, rows.stop * width)
        prim = hits.prim[pixels]
        prim = np.where(prim >= 0, prim, miss)
        shape = (rows.stop - rows.start, width)
        # a miss's t is +inf: made finite, for inf - inf is a NaN, which this machine
        # computed 12x slower than a number (measured); a miss's ids differ anyway
        refine[rows] |= _band(ids[prim].reshape(shape),
                              np.minimum(hits.t[pixels], FAR).reshape(shape),
                              normals[:, prim].reshape(3, *shape), beauty[:3, rows])
    return refine


def _band(ids: np.ndarray, t: np.ndarray, n: np.ndarray, rgb: np.ndarray) -> np.ndarray:
    """The pixels of a band of rows to refine: ids (R, W), t (R, W), normals (3, R, W) and
    beauty (3, R, W) of its pixels. float32 throughout, in refine.c's order of operations."""
    depth_jump, cos_limit, keep, floor, _ = LIMITS
    shape = ids.shape
    # the contrast test on c' = max(c, CONTRAST_FLOOR): min(a', b') < (1 - CONTRAST) max(a', b')
    # (below the floor both sides are the floor). Pairs left unrefined differ by at most
    # CONTRAST max(a, b) + CONTRAST_FLOOR.
    floored = np.empty((3, *shape), np.float32)
    np.maximum(rgb, floor, out=floored, casting="same_kind")
    refine = np.zeros(shape, bool)
    scratch = np.empty((2, *shape), np.float32), np.empty((2, *shape), bool)
    for dy, dx in _PAIRS:
        (f, g), (pair, test) = (_shifted(a, dy, dx)[0] for a in scratch)
        np.not_equal(*_shifted(ids, dy, dx), out=pair)
        ta, tb = _shifted(t, dy, dx)
        np.abs(np.subtract(ta, tb, out=f), out=f)
        np.minimum(ta, tb, out=g)
        g *= depth_jump
        pair |= np.greater(f, g, out=test)
        na, nb = _shifted(n, dy, dx)
        np.multiply(na[0], nb[0], out=f)
        for k in (1, 2):
            f += np.multiply(na[k], nb[k], out=g)
        pair |= np.less(f, cos_limit, out=test)
        for a, b in zip(*_shifted(floored, dy, dx), strict=True):
            np.minimum(a, b, out=f)
            np.maximum(a, b, out=g)
            g *= keep
            pair |= np.less(f, g, out=test)
        first, second = _shifted(refine, dy, dx)  # both pixels of each such pair
        first |= pair
        second |= pair
    return refine
