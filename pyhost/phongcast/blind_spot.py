"""Which triangles fast mode's blind-spot test can fire on, for which lights, decided when the
inputs are bound.

The kernel (kernels/lights_at.h) takes a lane's light geometry in float64 where float32 cannot
resolve a point or spot light, by the bound D = u (4 |p| + |L|) of the offset L - p's error
(|.| the sum of the components' magnitudes): where B u d < D, B = BLIND_SPOT_SLOPE / u = 16,
or where G u |h| < D (h > -2D), G = GRAZING_SLOPE / u = 64, h = n.(L - p) the light's height
above the tangent plane. The kernel runs that test only for the lights some lane's triangle
is marked for here (a bit a light-table row, row r at bit r % 32), and a block whose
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
terminator (or near the light) are marked. A mesh of more than LARGEST triangles is not
looked at: every triangle is marked for every point and spot light.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .accuracy import BLIND_SPOT_SLOPE, FLOAT32_EPS, GRAZING_SLOPE
from .tables import L_POSITION, ShadingInputs

CHUNK = 1 << 16  # triangles at a time: the corners in float64 are 72 bytes a triangle
SPARE = 1.01  # the margin for float32's rounding of h, d and p
# Above this many triangles every triangle is marked without looking: the rule costs about
# 0.1 us a triangle and light on the host at every bind.
LARGEST = 1 << 18
BITS = 32  # light-table row r is bit r % BITS of a triangle's word (kernels/lights_at.h)
# Bernstein coefficients of a quadratic in barycentric weights: pairs (i, j), i <= j
PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


@dataclass(frozen=True)
class BlindSpot:
    """rows: the light-table rows whose test can fire somewhere (the rest have none compiled
    in); faces: (F + 1,) uint32, entry f + 1 the bits of the rows triangle f needs the test
    for, entry 0 (a miss, prim = -1) none."""

    rows: tuple[int, ...]
    faces: np.ndarray


def blind_spot_faces(inputs: ShadingInputs) -> BlindSpot:
    lights = inputs.lights
    positional = tuple(i for i, kind in enumerate(lights.kinds) if kind != "directional")
    g = inputs.geometry
    faces = np.zeros(len(g.faces) + 1, np.uint32)
    if not positional or not len(g.faces):
        return BlindSpot((), faces)
    if len(g.faces) > LARGEST:
        faces[1:] = np.bitwise_or.reduce([np.uint32(1 << (i % BITS)) for i in positional])
        return BlindSpot(positional, faces)
    rows = []
    for start in range(0, len(g.faces), CHUNK):
        chunk = Corners(inputs, start)
        for i in positional:
            marked = chunk.marked(lights.rows[i, L_POSITION:L_POSITION + 3])
            faces[1 + start:1 + start + len(marked)] |= np.where(
                marked, np.uint32(1 << (i % BITS)), np.uint32(0))
            if marked.any() and i not in rows:
                rows.append(i)
    return BlindSpot(tuple(sorted(rows)), faces)


def blind_spot_rows(inputs: ShadingInputs) -> tuple[int, ...]:
    """The rows of the light table (point and spot lights) whose blind-spot test can fire."""
    return blind_spot_faces(inputs).rows


class Corners:
    """A chunk of triangles in float64, with what the rule needs of them whatever the light;
    arrays of the chunk's length, corner by corner (a reduction over a short last axis is
    slow in NumPy)."""

    def __init__(self, inputs: ShadingInputs, start: int) -> None:
        g = inputs.geometry
        faces = g.faces[start:start + CHUNK]
        # (3 xyz, 3 corners, f), contiguous: NumPy is slow on strided arrays
        p = np.ascontiguousarray(g.positions[faces].astype(np.float64).transpose(2, 1, 0))
        self.n = np.ascontiguousarray(g.normals[faces].astype(np.float64).transpose(2, 1, 0))
        # 1 / max_i |n_i|: |h| >= |g| / max |n_i| (0 where every normal is 0: marked)
        longest = np.sqrt((self.n ** 2).sum(axis=0)).max(axis=0)
        self.inv_m = np.divide(1.0, longest, out=np.zeros_like(longest), where=longest > 0)
        self.n_dot_p = np.array([[self.n[0, i] * p[0, j] + self.n[1, i] * p[1, j]
                                  + self.n[2, i] * p[2, j] for j in range(3)]
                                 for i in range(3)])  # n_i.p_j, (3, 3, f)
        self.corner = 4 * SPARE * np.abs(p).sum(axis=0)  # the corners' part of D / u, spared
        self.largest = self.corner.max(axis=0)
        self.centroid = p.mean(axis=1)  # (3, f)
        self.radius = np.sqrt(((p - self.centroid[:, None]) ** 2).sum(axis=0)).max(axis=0)

    def marked(self, position: np.ndarray) -> np.ndarray:
        """(f,) bool: the triangles on which the test can fire for a light at `position`.
        Decided first with the corners' largest D (one bound a triangle), then, for the
        triangles that leaves undecided, with D's blend over the triangle."""
        light = position.astype(np.float32).astype(np.float64)  # as the kernel has it
        light_size = SPARE * float(np.abs(light).sum())
        n_dot_l = self.n[0] * light[0] + self.n[1] * light[1] + self.n[2] * light[2]
        big = n_dot_l[:, None] - self.n_dot_p  # G_ij = n_i.(L - p_j)
        g = np.stack([0.5 * (big[i, j] + big[j, i]) for i, j in PAIRS]) * self.inv_m
        low, high = g.min(axis=0), g.max(axis=0)
        lowest = np.where(low > 0, low, np.where(high < 0, -high, 0.0))  # |h| at least
        slope_d, slope_h = BLIND_SPOT_SLOPE / FLOAT32_EPS, GRAZING_SLOPE / FLOAT32_EPS
        near = 5 * light_size / (slope_d - 4 * np.sqrt(3))  # d below it: the first case
        largest = self.largest + light_size
        clear = (lowest > largest / slope_h) & ((lowest > largest / slope_d) | (lowest >= near))
        rest = np.flatnonzero(~clear)
        if len(rest):
            g = g[:, rest]
            corner = self.corner[:, rest] + light_size
            slack = np.stack([0.5 * (corner[i] + corner[j]) for i, j in PAIRS])

            def above(slope: float) -> np.ndarray:  # |h| > D / (slope u) on the triangle
                return ((g - slack / slope).min(axis=0) > 0) | ((-g - slack / slope).min(axis=0)
                                                                 > 0)

            to_centroid = np.sqrt(((light[:, None] - self.centroid[:, rest]) ** 2).sum(axis=0))
            nearest = np.maximum(lowest[rest], to_centroid - self.radius[rest])  # d at least
            clear_d = (above(slope_d) | (nearest >= near)
                       | (nearest >= slack.max(axis=0) / slope_d))
            clear[rest] = above(slope_h) & clear_d
        return ~clear
