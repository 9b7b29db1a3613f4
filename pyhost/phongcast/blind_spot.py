"""Which lights fast mode's blind-spot test can fire for, decided when the program is built.

The kernel (kernels/lights_at.h) takes a lane's light geometry in float64 where float32 cannot
resolve a point or spot light, by the bound D = u (4 |p| + |L|) of the offset L - p's error
(|.| the sum of the components' magnitudes): where B u d < D, B = BLIND_SPOT_SLOPE / u = 16,
or where G u |h| < D (h > -2D), G = GRAZING_SLOPE / u = 64, h = n.(L - p) the light's height
above the tangent plane. A light for which no hit point needs either does not get the test
compiled in (no cost at all): that is decided here, on the mesh, where it can be decided
exactly; every other light keeps it.

  - Distance: |p| <= |L - p| + |L| <= sqrt(3) d + |L|, so B d < D needs
    d < 5 |L| / (B - 4 sqrt(3)) = 0.55 |L|, whatever p: a light farther than that from every
    surface is never in the first case.
  - Height: on a flat triangle (its three vertex normals one and the same vector n: the
    shading normal is n), h is affine in p, so where its corners' h have one sign, |h| - D /
    (G u) is concave over the triangle (D is convex in p) and smallest at a corner: the
    corners decide. A curved triangle (interpolated normals) is not decided: its terminator
    can pass through the light.
So a light needs no test when every triangle is flat and clear of it at its corners, by both
bounds (with 1% to spare for float32's rounding of h and d): walls, floors, boxes and
flat-shaded meshes away from the light. Any smooth mesh in the scene keeps the test for every
point and spot light, and so does a mesh of more than LARGEST triangles (not looked at).
"""

from __future__ import annotations

import numpy as np

from .accuracy import BLIND_SPOT_SLOPE, FLOAT32_EPS, GRAZING_SLOPE
from .tables import L_POSITION, ShadingInputs

CHUNK = 1 << 16  # triangles at a time: the corners in float64 are 72 bytes a triangle
SPARE = 1.01  # the margin for float32's rounding of h and d
# Above this many triangles the test is kept without looking: the rule costs about 0.2 us a
# triangle and light on the host at every bind, and a flat mesh that large is rare.
LARGEST = 1 << 18


def flat_normals(inputs: ShadingInputs) -> np.ndarray | None:
    """(F, 3) float64: each triangle's normal if every triangle is flat, else None (found in
    the first chunk that has a curved triangle: a smooth mesh costs one chunk)."""
    g = inputs.geometry
    normals = []
    for start in range(0, len(g.faces), CHUNK):
        corners = g.normals[g.faces[start:start + CHUNK]]  # (f, 3, 3)
        n = corners[:, 0]
        same = (corners[:, 1] == n).all(axis=1) & (corners[:, 2] == n).all(axis=1)
        if not (same & (n != 0).any(axis=1)).all():  # a zero normal: the geometric one
            return None
        normals.append(n.astype(np.float64))
    n = np.concatenate(normals)
    return n / np.linalg.norm(n, axis=1)[:, None]


def blind_spot_rows(inputs: ShadingInputs) -> tuple[int, ...]:
    """The rows of the light table (point and spot lights) whose blind-spot test can fire."""
    lights = inputs.lights
    positional = tuple(i for i, kind in enumerate(lights.kinds) if kind != "directional")
    g = inputs.geometry
    if not positional or not len(g.faces):
        return ()
    if len(g.faces) > LARGEST:
        return positional
    normals = flat_normals(inputs)
    if normals is None:
        return positional
    slope_d, slope_h = BLIND_SPOT_SLOPE / FLOAT32_EPS, GRAZING_SLOPE / FLOAT32_EPS
    return tuple(i for i in positional
                 if not clear_of(lights.rows[i, L_POSITION:L_POSITION + 3], inputs, normals,
                                 slope_d, slope_h))


def clear_of(position: np.ndarray, inputs: ShadingInputs, normals: np.ndarray,
             slope_d: float, slope_h: float) -> bool:
    """Whether no point of the flat mesh is in the blind spot of a light at `position`."""
    g = inputs.geometry
    light = position.astype(np.float32).astype(np.float64)  # as the kernel has it
    light_norm = float(np.abs(light).sum())
    near = SPARE * 5 * light_norm / (slope_d - 4 * np.sqrt(3))  # d below it: the first case
    for start in range(0, len(g.faces), CHUNK):
        corners = g.positions[g.faces[start:start + CHUNK]].astype(np.float64)  # (f, 3, 3)
        h = np.einsum("fk,fck->fc", normals[start:start + CHUNK], light - corners)
        grazing = SPARE * (4 * np.abs(corners).sum(axis=2) + light_norm) / slope_h
        one_side = (h > 0).all(axis=1) | (h < 0).all(axis=1)
        if not (one_side & (np.abs(h) >= np.maximum(grazing, near)).all(axis=1)).all():
            return False
    return True
