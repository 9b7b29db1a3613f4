"""Which triangles fast mode's blind-spot test can fire on, for which lights, decided when the
inputs are bound.

The kernel (kernels/lights_at.h) takes a lane's light geometry in float64 where float32 cannot
resolve a point or spot light, by the bound D = u (4 |p| + |L|) of the offset L - p's error
(|.| the sum of the components' magnitudes): where B u d < D, B = BLIND_SPOT_SLOPE / u = 16,
or where G u |h| < D (h > -2D), G = GRAZING_SLOPE / u = 64, h = n.(L - p) the light's height
above the tangent plane. The kernel runs that test only for the lights some lane's triangle
is marked for here (a bit a light-table row, row r at bit r % 31), and a block whose
triangles are all clear of a light shades it as if there were no test at all; a light no
triangle is marked for has no test compiled in.

On a triangle with corners p_j and vertex normals n_j, at barycentric weights w, the
kernel's normal is N / |N|, N = sum_i w_i n_i, and p = sum_j w_j p_j, so
    g(w) = N.(L - p) = sum_ij w_i w_j G_ij,  G_ij = n_i.(L - p_j),
a quadratic whose Bernstein coefficients are G_ii and (G_ij + G_ji) / 2: g lies within
their range over the whole triangle. |N| <= max_i |n_i| =: m, so |h| >= |g| / m. D is
convex in p, so at most the blend sum_j w_j D(p_j), whose Bernstein coefficients are the
corners' D and the edges' means. So:
  - Height: where every coefficient of g / m - D / (G u) (or of -g / m - D / (G u)) is
    positive, |h| > D / (G u) on the whole triangle (for a flat triangle, one normal, the
    corners and edge midpoints: h is affine).
  - Distance: d >= |h|, so the same with B in place of G; or d at least 0.55 |L| whatever p
    (|p| <= sqrt(3) d + |L|, so B d < D needs d < 5 |L| / (B - 4 sqrt(3)) = 0.55 |L|), from
    |h| >= the coefficients' smallest |.| / m or from the distance to the triangle's centroid
    less its radius.
Each with 1% to spare for float32's rounding of h, d and p. Walls, floors and boxes away
from the lights are clear of them; on a smooth mesh, the triangles near each light's
terminator (or near the light) are marked.

A directional light's test (kernels/lights_at.h, accuracy.py) fires where float32's
|n.l| < S kappa + F, kappa = 1 / |N| (S = DIRECTIONAL_GRAZING_SLOPE, F = ..._FLOOR). Float32's
n.l is within E = u (3 kappa + 5) of n.l = N.l / |N|, and 8u relatively, so firing needs
|N.l| < (S + F |N|) (1 + 8u) + u (3 + 5 |N|) = (S + F |N|) (1 + 80u), about, and |N| <= m.
N.l = sum_i w_i n_i.l is linear in the weights: the corners' n_i.l bound it, and a triangle all
of whose n_i.l lie beyond SPARE (S + F m), on one side, is clear (SPARE covers the 80u and
float32's rounding of kappa: on a triangle so cleared |N| >= |N.l| > S, so kappa < 24 and its
float32 value, N's blend error grown by the rsqrt, is within u (3 kappa + 3), under 100u).
A wall or floor the light is well above or below is clear; on a
smooth mesh, the triangles along the light's terminator are marked. In auto (band) a point or
spot light is tested in the same band too: n.l = g / (|N| d), so the band is |g| < d (S + F
|N|) <= d_max (S + F m), d_max the farthest corner's distance, and a triangle is clear of it
where lowest m > d_max (S + F m), lowest m the bound of |g| above.

Large triangles (auto; kernels/surface.h, accuracy.py): D takes the float32 blend's
rounding of p as 4u |p|, but it is up to u (3 P + |p|), P = max_j |p_j|: where P exceeds
LARGE_TRIANGLE (4/3) times |p| at some point of the triangle, the triangle gets LARGE_BIT
(a bit of its own beside the light rows'), and a block on it rebuilds p from its float64
blend. |p| is bounded below on the triangle by the least s.p_j over the corners (s the signs
of the centroid's components; |p| >= s.p, and s.p is linear), by the distance to its plane
and by the distance to its centroid less its radius; SPARE to spare. The benchmark's wall
(two triangles 40 wide, 4.7 from the eye) is large; its sphere's triangles are not.

The rule runs in C, blind_spot.c in the packet tracer's native library (float64, in the order
of operations above; ranges of triangles on every core): 13-29 ns a triangle and point light
on one core. Where that library is unavailable (embreex's loop traces: PacketWarning, or
PHONGCAST_PACKETS=0), nothing is looked at: every triangle is marked for every light, and
every block runs the test (correct, only slower in the kernel). So is a scene of more than
LARGEST triangles x point and spot lights, or of more than LARGEST_FACES triangles (the rule
would cost more than ~10 ms: a point or spot light costs it 13-29 ns a triangle, a directional
light's rule and the large triangles' a few ns).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np

from .accuracy import (
    BLIND_SPOT_SLOPE,
    DIRECTIONAL_GRAZING_FLOOR,
    DIRECTIONAL_GRAZING_SLOPE,
    FLOAT32_EPS,
    GRAZING_SLOPE,
    LARGE_TRIANGLE,
)
from .cores import cores
from .embree import packet_tracer, run_threads
from .tables import L_DIRECTION, L_POSITION, ShadingInputs

SPARE = 1.01  # the margin for float32's rounding of h, d and p
# Above this many triangles x lights every triangle is marked without looking: the rule costs
# 13-29 ns a triangle and point light on one core at every bind, so about 10 ms on two cores
# here (bench/marks.py; docs/lighting.md has the figures)
LARGEST = 1 << 20
LARGEST_FACES = 1 << 22
BITS = 31  # light-table row r is bit r % BITS of a triangle's word (kernels/lights_at.h)
LARGE_BIT = 1 << BITS  # a large triangle (kernels/surface.h)
# below this many triangles a bind marks on one thread: a thread's start costs more
THREADED = 1 << 14


class BlindLight(ctypes.Structure):
    """struct pc_blind_light of blind_spot.c: a point or spot light's position (float32's
    value), its size SPARE |L| (the light's part of D / u), the distance `near` below which it
    can be in the near case; or (directional 1) the unit vector towards a directional light in
    `position`; and its bits."""

    _fields_ = [("position", ctypes.c_double * 3), ("size", ctypes.c_double),
                ("near", ctypes.c_double), ("bits", ctypes.c_uint),
                ("directional", ctypes.c_int)]


class BlindRule(ctypes.Structure):
    """struct pc_blind_rule of blind_spot.c: 1 / B, 1 / G, the corners' 4 SPARE, a
    directional light's S and F spared, SPARE / LARGE_TRIANGLE and the bit of a large
    triangle (0: not looked for), and whether point and spot lights have n.l's band."""

    _fields_ = [*((name, ctypes.c_double) for name in
                  ("inv_slope_d", "inv_slope_h", "corner_scale", "sun_slope", "sun_floor",
                   "large_ratio")), ("large_bit", ctypes.c_uint), ("point_band", ctypes.c_int)]


SLOPE_D, SLOPE_H = BLIND_SPOT_SLOPE / FLOAT32_EPS, GRAZING_SLOPE / FLOAT32_EPS  # 16 and 64


def rule(large: bool, band: bool = False) -> BlindRule:
    """The rule's constants; large: whether large triangles are marked (LARGE_BIT); band:
    whether point and spot lights have n.l's band besides D's test (auto)."""
    # powers of two: x * (1 / B) is x / B exactly
    return BlindRule(1 / SLOPE_D, 1 / SLOPE_H, 4 * SPARE, SPARE * DIRECTIONAL_GRAZING_SLOPE,
                     SPARE * DIRECTIONAL_GRAZING_FLOOR, SPARE / LARGE_TRIANGLE,
                     LARGE_BIT if large else 0, int(band))


def blind_light(position: np.ndarray, bits: int) -> BlindLight:
    """The light at `position` (the kernel has it in float32) as blind_spot.c sees it: D / u =
    4 |p| + |L| spared, and the near case only at d < 5 |L| / (B - 4 sqrt(3)) (the module's
    docstring)."""
    light = np.asarray(position, np.float64).astype(np.float32).astype(np.float64)
    size = SPARE * float(np.abs(light).sum())
    return BlindLight((ctypes.c_double * 3)(*light), size,
                      5 * size / (SLOPE_D - 4 * math.sqrt(3)), bits, 0)


def sun_light(direction: np.ndarray, bits: int) -> BlindLight:
    """A directional light travelling along the unit `direction` (the light table's float64
    row) as blind_spot.c sees it: l = -direction."""
    towards = -np.asarray(direction, np.float64)
    return BlindLight((ctypes.c_double * 3)(*towards), 0.0, 0.0, bits, 1)


def rule_light(inputs: ShadingInputs, row: int, bits: int) -> BlindLight:
    """Light-table row `row` as blind_spot.c sees it, with these bits."""
    values = inputs.lights.rows[row]
    if inputs.lights.kinds[row] == "directional":
        return sun_light(values[L_DIRECTION:L_DIRECTION + 3], bits)
    return blind_light(values[L_POSITION:L_POSITION + 3], bits)


@dataclass(frozen=True)
class BlindSpot:
    """rows: the light-table rows whose test can fire somewhere (the rest have none compiled
    in); faces: (F + 1,) uint32, entry f + 1 the bits of the rows triangle f needs the test
    for and LARGE_BIT where it is large, entry 0 (a miss, prim = -1) none; large: whether
    any triangle is."""

    rows: tuple[int, ...]
    faces: np.ndarray
    large: bool = False


def blind_spot_faces(inputs: ShadingInputs, large: bool = False, band: bool = False
                     ) -> BlindSpot:
    """The marks of these inputs' triangles; large: large triangles marked too (auto);
    band: point and spot lights marked where n.l's band can fire too (auto)."""
    rows = tuple(range(len(inputs.lights.rows)))
    g = inputs.geometry
    faces = np.zeros(len(g.faces) + 1, np.uint32)
    if not rows or not len(g.faces):  # without lights p's rounding is in no term
        return BlindSpot((), faces)
    every = int(np.bitwise_or.reduce([1 << (i % BITS) for i in rows]))
    tracer = packet_tracer()
    positional = sum(kind != "directional" for kind in inputs.lights.kinds)
    if len(g.faces) * positional > LARGEST or len(g.faces) > LARGEST_FACES or tracer is None:
        faces[1:] = every | (LARGE_BIT if large else 0)
        return BlindSpot(rows, faces, large)
    lights_at = [rule_light(inputs, i, 1 << (i % BITS)) for i in rows]
    faces[1:] = mark(tracer.shim, g.positions, g.normals, g.faces, lights_at, large=large,
                     band=band)
    # (rows r and r + BITS share a bit: either marked, both get the test)
    found = int(np.bitwise_or.reduce(faces))
    return BlindSpot(tuple(i for i in rows if found & (1 << (i % BITS))), faces,
                     bool(found & LARGE_BIT))


def mark(shim: ctypes.CDLL, positions: np.ndarray, normals: np.ndarray, faces: np.ndarray,
         lights: list[BlindLight], threads: int | None = None, large: bool = False,
         band: bool = False) -> np.ndarray:
    """(F,) uint32: for each triangle (faces (F, 3) into positions and vertex normals (V, 3)
    float32), the OR of the bits of the lights whose test can fire on it, and LARGE_BIT
    where it is large if `large` (with n.l's band for point and spot lights if `band`), by
    blind_spot.c on `threads` threads (every core by default) taking a range of triangles
    each."""
    positions = np.ascontiguousarray(positions, dtype=np.float32)
    normals = np.ascontiguousarray(normals, dtype=np.float32)
    faces = np.ascontiguousarray(faces, dtype=np.int32)
    table = (BlindLight * len(lights))(*lights)
    count = len(faces)
    out = np.empty(count, np.uint32)
    threads = max(1, min(threads or cores(), -(-count // THREADED)))
    bounds = [count * i // threads for i in range(threads + 1)]
    constants = rule(large, band)

    def work(i: int) -> None:
        shim.pc_blind_spot_marks(positions.ctypes.data, normals.ctypes.data, faces.ctypes.data,
                                 bounds[i], bounds[i + 1], table, len(lights),
                                 ctypes.byref(constants), out.ctypes.data)

    run_threads(work, threads)
    return out


def blind_spot_rows(inputs: ShadingInputs) -> tuple[int, ...]:
    """The rows of the light table whose blind-spot test can fire."""
    return blind_spot_faces(inputs).rows
