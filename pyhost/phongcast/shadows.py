"""Shadows: one Embree occlusion ray per pixel and light that could light the point.

A light is traced at a pixel only where it adds something: att > 0 (inside its range and
cone) and n.l > 0, with the shading normal turned to the viewer as both shaders compute it
(reference.hit_surface and incident_light, the same functions, in float32: docs/lighting.md's
notes). Elsewhere its term is 0 whatever blocks it, and no ray is spent.

The ray leaves the hit point offset along the geometric normal, turned to the side the light
is on, by the method of Wachter and Binder ("A Fast and Robust Method for Avoiding
Self-Intersection", Ray Tracing Gems, 2019): a fixed number of float32 ulps of each coordinate
of the hit position, and a fixed absolute step near 0, where ulps vanish. The offset scales
with the position's magnitude, not with the scene: no epsilon to tune, and the same margin
against the position's rounding one unit or 1e5 units from the eye. It moves on by a few ulps
of the triangle's size, for Embree's own rounding (offset_ray_origin). (The hit is rebuilt from
its barycentrics in float32, as the method assumes: a point on the triangle's plane to a few
roundings, whatever the error of the primary ray's t.)

Rays end just short of a point or spot light (a light sitting on a surface is not blocked
by it) and go to infinity for a directional light.

With the native packet tracer (embree.packet_tracer) the whole of it runs in the shim,
pc_trace_shadows: the surfaces rebuilt, the rays aimed and traced, the bits written, on every
thread, by this module's rule and constants (`shadow_rule`), in float32 in the order of the
NumPy code below, which is what traces where the shim is unavailable (embreex's loop).
"""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from .cores import cores
from .embree import ShimLight, ShimShadowRule, ShimShadowScene
from .hits import BAND_ROWS, HitBuffer, Tracer
from .model import DISTANCE_FLOOR, LIGHT_KINDS
from .reference import dot, hit_surface, incident_light, normalize
from .tables import (
    L_COS_OUTER,
    L_DIRECTION,
    L_INTENSITY,
    L_INV_CONE_WIDTH,
    L_INV_RANGE,
    L_POSITION,
    LightTable,
    ShadingInputs,
)
from .visibility import Visibility

# Wachter and Binder's constants, for float32 positions
ORIGIN = 1.0 / 32.0  # below this magnitude a coordinate is offset by an absolute step ...
FLOAT_SCALE = 1.0 / 65536.0  # ... of this times the normal's component
INT_SCALE = 256.0  # elsewhere by this many ulps times the normal's component
# 16 float32 ulps of a triangle's span (8 of its bounding box's side at least): Embree's
# intersection rounds within 4 of the side (measured: floors 1e3 to 1e6 wide, seen from 1
# above and lit 0.05 degrees above grazing)
TRIANGLE_SCALE = 16 * 2.0**-23
# A ray to a point or spot light stops this fraction of the distance short of it: far above
# the float32 rounding of its length (6e-8), far below any gap worth a shadow.
SHORT_OF_LIGHT = 2.0**-16


def offset_ray_origin(p: np.ndarray, n: np.ndarray, span: np.ndarray | None = None
                      ) -> np.ndarray:
    """Wachter and Binder's offset of float32 points p (k, 3) along unit normals n (k, 3): each
    coordinate moves INT_SCALE * n_i ulps (integer arithmetic on the float's bits) in the
    direction of n_i, or FLOAT_SCALE * n_i where |p_i| < ORIGIN.

    span (k,): the size of each point's triangle (its bounding box's largest side, or half
    that at least). Embree
    intersects a ray with a triangle in float32 from the corners less the ray's origin, so its
    own rounding is of the order of the triangle's size, not of the point's magnitude: a
    triangle much larger than its distance from the eye (a floor of 1e4 seen from 1 unit
    above) needs more than the method's offset. The origin moves on by TRIANGLE_SCALE * span
    along n as well, which is nothing beside the method's offset for the triangles of a mesh."""
    p = np.ascontiguousarray(p, dtype=np.float32)
    steps = (INT_SCALE * n).astype(np.int32)  # truncated towards 0, as the paper's cast
    bits = p.view(np.int32)
    # a negative float's magnitude grows with its bits: moving towards +n_i means fewer bits
    moved = (bits + np.where(p < 0, -steps, steps)).view(np.float32)
    near_zero = p + (FLOAT_SCALE * n).astype(np.float32)
    origins = np.where(np.abs(p) < np.float32(ORIGIN), near_zero, moved)
    if span is not None:
        origins += n * (np.float32(TRIANGLE_SCALE) * span)[:, None]
    return origins


def _rays_to(row: np.ndarray, kind: str, origins: np.ndarray, l: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Directions and lengths (tfar) of rays from `origins` to a light; `l`, the unit vectors
    to the light from the points the origins are offset from, are their directions (the
    offset turns them by less than it is long over the ray's length: nothing to see)."""
    directions = np.ascontiguousarray(l, dtype=np.float32)
    if kind == "directional":
        return directions, np.full(len(origins), np.inf, np.float32)
    position = row[L_POSITION:L_POSITION + 3].astype(np.float32)
    to_light = position - origins
    tfar = np.sqrt(dot(to_light, to_light)) * np.float32(1 - SHORT_OF_LIGHT) - _slack(position)
    return directions, np.maximum(tfar, np.float32(0))


def _slack(position: np.ndarray) -> np.float32:
    """In float32 |position - origin| is off by up to an ulp of the light's largest
    coordinate (its rounding, and the subtraction's): the ray stops that much shorter again,
    so that it never passes the light, however far from the eye the light is."""
    return np.float32(4) * np.spacing(np.abs(position).max())


def shadow_rule() -> ShimShadowRule:
    """This module's constants as the shim reads them (read at each call, so that a test
    changing one changes both paths)."""
    return ShimShadowRule(origin=ORIGIN, float_scale=FLOAT_SCALE, int_scale=INT_SCALE,
                          triangle_scale=TRIANGLE_SCALE, keep=1 - SHORT_OF_LIGHT,
                          distance_floor=DISTANCE_FLOOR)


def shim_lights(table: LightTable, shadowed: list[tuple[int, int]]) -> ctypes.Array:
    """The shadow-casting rows of the light table (`shadowed`: row, slot) as the shim's
    lights, rounded to float32 as the NumPy path rounds them."""
    lights = (ShimLight * len(shadowed))()
    for light, (i, slot) in zip(lights, shadowed, strict=True):
        row = table.rows[i].astype(np.float32)
        word, bit = Visibility.word_bit(slot)
        position = row[L_POSITION:L_POSITION + 3]
        light.kind, light.word, light.bit = LIGHT_KINDS.index(table.kinds[i]), word, bit
        light.position[:], light.direction[:] = position, row[L_DIRECTION:L_DIRECTION + 3]
        light.intensity, light.inv_range = row[L_INTENSITY], row[L_INV_RANGE]
        light.cos_outer, light.inv_cone_width = row[L_COS_OUTER], row[L_INV_CONE_WIDTH]
        light.slack = _slack(position)
    return lights


def _dots(vectors: tuple[np.ndarray, ...], l: np.ndarray, kind: str
          ) -> tuple[np.ndarray, ...]:
    """a.l for each of `vectors`; a directional light's l is one vector, and a
    matrix-vector product is 5x faster than the row-wise dot (measured)."""
    if kind == "directional":
        return tuple(a @ l[0] for a in vectors)
    return tuple(dot(a, l) for a in vectors)


def trace_shadows(tracer: Tracer, hits: HitBuffer, inputs: ShadingInputs,
                  slots: tuple[int, ...], threads: int | None = None,
                  band_rows: int = BAND_ROWS) -> Visibility:
    """The visibility of each shadow-casting light (`slots`, visibility.shadow_slots of the
    light table's rows) at each pixel of `hits`.

    As trace_primary does, the image is cut into bands of rows that threads take in turn;
    each band's pixels are written by its thread alone. With the native tracer the shim's
    calls take them, embree.BAND_ROWS at a time (embree.PacketTracer.trace_shadows);
    without, this module's NumPy code does, `band_rows` at a time (embreex releases the GIL
    while it traces, NumPy in its larger loops)."""
    visibility = Visibility.unblocked(slots, hits.pixels)
    shadowed = [(i, slot) for i, slot in enumerate(slots) if slot >= 0]
    if tracer.empty or not shadowed:
        return visibility
    threads = threads or cores()
    if tracer.native is not None:
        _trace_native(tracer, hits, inputs, shadowed, visibility, threads)
    else:
        _trace_numpy(tracer, hits, inputs, shadowed, visibility, threads, band_rows)
    return visibility


def _trace_native(tracer: Tracer, hits: HitBuffer, inputs: ShadingInputs,
                  shadowed: list[tuple[int, int]], visibility: Visibility, threads: int) -> None:
    """trace_shadows in the shim, into `visibility`."""
    prim = np.ascontiguousarray(hits.prim, np.int32)  # kept alive while the shim reads them
    u, v = (np.ascontiguousarray(a, np.float32) for a in (hits.u, hits.v))
    normals = np.ascontiguousarray(inputs.geometry.normals, np.float32)
    native = tracer.native  # the scene's positions and faces, as Embree holds them
    scene = ShimShadowScene(positions=native.vertices.ctypes.data,
                            normals=normals.ctypes.data, faces=native.indices.ctypes.data,
                            prim=prim.ctypes.data, u=u.ctypes.data, v=v.ctypes.data,
                            width=hits.width, height=hits.height)
    tracer.packets.trace_shadows(native, scene, shim_lights(inputs.lights, shadowed),
                                 shadow_rule(), visibility.bits, visibility.traced, threads)


def _trace_numpy(tracer: Tracer, hits: HitBuffer, inputs: ShadingInputs,
                 shadowed: list[tuple[int, int]], visibility: Visibility, threads: int,
                 band_rows: int) -> None:
    """trace_shadows through embreex, into `visibility`."""
    table = inputs.lights
    width = hits.width

    def trace_band(row0: int) -> None:
        start, stop = row0 * width, min(row0 + band_rows, hits.height) * width
        idx = start + np.flatnonzero(hits.prim[start:stop] >= 0)
        if not len(idx):
            return
        s = hit_surface(hits, inputs.geometry, idx, np.float32)
        p, n, ng = s.p, s.n, normalize(s.ng)
        # the triangle's size: its longer edge from the first corner, in the largest
        # coordinate (at least half its bounding box's largest side)
        span = np.maximum(np.abs(s.e1), np.abs(s.e2)).max(axis=1)
        # the origins on either side of the surface, for all lights: the front's, then the
        # back's
        sides = np.concatenate([offset_ray_origin(p, ng, span), offset_ray_origin(p, -ng, span)])
        for i, slot in shadowed:
            row, kind = table.rows[i], table.kinds[i]
            l, att = incident_light(row.astype(np.float32), kind, p)
            n_dot_l, ng_dot_l = _dots((n, ng), l, kind)
            need = np.flatnonzero((att > 0) & (n_dot_l > 0))
            if not len(need):
                continue
            # the ray starts on the side of the geometric normal's plane the light is on
            origins = np.take(sides, need + len(p) * (ng_dot_l[need] < 0), axis=0)
            directions, tfar = _rays_to(row, kind, origins, np.take(l, need, axis=0))
            blocked = tracer.occluded(origins, directions, tfar)
            word, bit = Visibility.word_bit(slot)
            pixels = idx[need]
            visibility.traced[word, pixels] |= bit
            visibility.bits[word, pixels[blocked]] &= ~bit

    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(trace_band, range(0, hits.height, band_rows)))
