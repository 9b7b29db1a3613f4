"""The accuracy contract of docs/lighting.md, shared by the tests and the benchmarks.

An image c matches its float64 reference c_ref to a tolerance tol when, for every pixel and
channel, |c - c_ref| <= tol * max(|c_ref|, 0.1 M), M the largest value of c_ref (at least 1e-6
times the largest possible contribution of one light).
"""

from __future__ import annotations

import numpy as np

from .tables import M_SHININESS, ShadingInputs

ACCURATE_TOLERANCE = 1e-5
FLOAT32_EPS = 2.0**-24  # unit roundoff
# Differences below float32's smallest normal are not errors: the float32 layers (and the
# EXR) cannot hold them. Without this, a reference value of 1e-233 (a valid, if odd, ambient)
# against its float32 rounding 0 would be an error of 100%.
FLOAT32_TINY = 2.0**-126
M_FLOOR = 1e-6  # M is at least this times the largest possible contribution of one light


def fast_tolerance(sh: float) -> float:
    """The bound of the float32 `fast` mode, as a function of the largest shininess.

    The highlight is x^sh with x = r.v. Rounding n, l, v and their dot products to float32
    leaves x with an absolute error of k u, k about 16 roundings (u = 2^-24); the power
    multiplies the relative error by sh: d(x^sh)/x^sh = sh dx/x, and near the highlight's
    peak, where the contract judges relatively, x is close to 1. The power itself
    (kernels/power.h) adds a few u times |ln(x^sh)| <= ln 10 there. Diffuse and attenuation,
    free of sh, carry a few tens of u. Hence
        tol_fast(sh) = u (64 + 16 sh):  4.8e-6 at sh = 1, 3.4e-5 at 32, 9.5e-3 at 10,000,
    measured (bench/stability_figures.py): 3.5e-6, 1.9e-5 at 32 and 5.1e-3 at 10,000, in
    line with the float32 emulation quoted by the spec (2.4e-5 at 32, 7e-3 at 10,000).
    """
    return FLOAT32_EPS * (64 + 16 * sh)


# precision "auto" (docs/lighting.md): float32 wherever its bound holds the contract,
# tol_fast(sh) <= 1e-5, i.e. sh <= (1e-5 / u - 64) / 16 = 6.486...; a material of higher
# shininess takes the float64 specular path (kernels/phong.h).
WIDE_SHININESS = (ACCURATE_TOLERANCE / FLOAT32_EPS - 64) / 16
# The blind spot (kernels/lights_at.h): float32's offset L - p to a point or spot light is off
# by up to D = u (4 |p| + |L|); it moves d by D/d and the light's height h = n.(L - p) above
# the surface by D. A lane takes d, l and n.l in float64 where D/d > BLIND_SPOT_SLOPE, and
# n.l = h/d with h in float64 where D/|h| > GRAZING_SLOPE (blind_spot.py marks the triangles
# where either can happen); elsewhere att is within 2 x 16u and n.l = h/d within 64u + 16u,
# relatively: one light's term within about 112u = 6.7e-6, inside auto's 1e-5, and of the
# order of tol_fast's part free of sh, 64u.
BLIND_SPOT_SLOPE = 16 * FLOAT32_EPS
GRAZING_SLOPE = 64 * FLOAT32_EPS
# A directional light (kernels/lights_at.h): att is exact and l the float32 rounding of a unit
# vector, so n.l carries the light's whole error, and near the terminator it is absolute.
# The kernel's n = N / |N|, N = w_0 n_0 + w_1 n_1 + w_2 n_2 its float32 blend of the unit vertex
# normals (w_0 = (1 - u) - v, each rounding of a value in [0, 1] at most u / 2: |dw_0| <= u),
# products and two sums rounded: |dN_c| <= u (|n_0c| + 2 sum_i w_i |n_ic| + |N_c|), so, by
# Cauchy-Schwarz component by component, |dN.l| <= u (|n_0| + 2 + |N|): in n, u (3 kappa + 1)
# with kappa = 1 / |N| (1 for one normal at every corner; it grows where the normals spread).
# Scaling N by 1/|N| rounds each component by u relatively, u sum_c |n_c l_c| <= u in n.l
# whatever n.l, l's rounding adds u, the dot product's products and first sum 2u: float32's n.l
# is within
#     E = u (3 kappa + 5)   absolutely, and 8u relatively
# (the length of n: N.N's 3u halved, rsqrt's 2 ulp; the dot's last sum). Where
# |n.l| >= E / (80u - 8u) + E, n.l is within 80u relatively, the share a point light's n.l has
# (GRAZING_SLOPE + BLIND_SPOT_SLOPE); below that float32 |n.l|, a lane takes n.l in float64:
#     |n.l| < DIRECTIONAL_GRAZING_SLOPE kappa + DIRECTIONAL_GRAZING_FLOOR,
# 0.111 where kappa = 1 (6.4 degrees either side of the terminator). tests/test_kernel_units.py
# holds float32's n.l to E and 8u; phongcast.blind_spot marks the triangles where it can fire.
# A point or spot light's n.l has the same E besides the offset's D / d, so in auto its lanes
# in this band take n.l from float64 h too (kernels/lights_at.h, PC_POSITIONAL_BAND).
N_DOT_L_SHARE = GRAZING_SLOPE + BLIND_SPOT_SLOPE  # 80u
N_DOT_L_ERROR_SLOPE, N_DOT_L_ERROR_FLOOR = 3 * FLOAT32_EPS, 5 * FLOAT32_EPS  # E's kappa and 1
# D's 4u |p| is the float32 blend's rounding of p where a triangle's corners are about as far
# from the eye as its points: the blend rounds by up to u (|p_0| + 2 sum_j w_j |p_j| + |p|)
# <= u (3 P + |p|), P = max_j |p_j| (|.| the sum of the magnitudes). That stays within 5/4 of
# 4u |p|, leaving one light's term within about 5/4 x 112u = 140u (below 168u = 1e-5), where
# P <= LARGE_TRIANGLE |p| on the whole triangle; elsewhere (a floor or wall of a few large
# triangles, seen from near it) auto takes p from its float64 blend, rounded once: u |p|
# (kernels/surface.h, phongcast.blind_spot marks the triangles); fast keeps the float32
# blend, and its bound there grows by (3 P / q + 1) / 4, q the nearest point's |p|. The 5/4
# is argued for D's terms only: the float32 specular's v takes p's rounding into tol_fast's
# 16 sh u, a bound fitted with margin to measurement (docs/lighting.md), so on an unmarked
# triangle its 5/4 is inside that margin, not proved.
LARGE_TRIANGLE = 4 / 3
_SUN_SCALE = 1 / (N_DOT_L_SHARE - 8 * FLOAT32_EPS) + 1
DIRECTIONAL_GRAZING_SLOPE = N_DOT_L_ERROR_SLOPE * _SUN_SCALE
DIRECTIONAL_GRAZING_FLOOR = N_DOT_L_ERROR_FLOOR * _SUN_SCALE
# A spot light's cone, clamp((cd - cos(outer)) / width, 0, 1)^2, multiplies float32's
# rounding of cd and cos(outer) (a few u) by 1 / width: its relative error was about
# 3u / width at its worst pixel (measured: 4.9e-5 at width 0.0038, tests/test_auto_precision.py).
# A cone narrower than 1 / NARROW_CONE (about 48u of error) is computed in float64 in the
# blocks of its penumbra (kernels/lights_at.h).
NARROW_CONE = 16.0


def one_light_scale(inputs: ShadingInputs) -> float:
    """The largest possible contribution of one light: intensity x colour x reflectance."""
    lights, materials = inputs.lights.lights, inputs.geometry.materials
    if not lights or not materials:
        return 0.0
    return max(light.peak for light in lights) * max(m.direct_reflectance for m in materials)


def max_shininess(inputs: ShadingInputs) -> float:
    used = np.unique(inputs.geometry.face_material)
    return float(inputs.materials[used, M_SHININESS].max()) if len(used) else 0.0


def contract_floor(inputs: ShadingInputs) -> float:
    """The floor of M: 1e-6 times the largest possible contribution of one light."""
    return M_FLOOR * one_light_scale(inputs)


def highlight_cutoff(shininess: np.ndarray, inputs: ShadingInputs,
                     dtype: type = np.float64) -> np.ndarray:
    """The r.v at or below which the OpenCL shader may drop a highlight (kernels/phong.h), as
    `dtype` values: rounded down, never up (a cutoff rounded up would drop more than the bound
    below allows), and below 1 (at sh of 1e9 and more, c^(1/sh) rounds to 1 in float32, and a
    cutoff of 1 would drop the peak itself, where x^sh = 1).

    Dropping x^sh <= c costs each light at most c att s_s m_s <= c G S at a pixel, where S is
    one_light_scale (intensity x colour x reflectance) and G bounds the falloff, att /
    intensity: 1 for directional lights, 1 / DISTANCE_FLOOR^2 for point and spot lights.
    The contract's smallest absolute allowance is tol (0.1 M) >= tol_fast(0) 0.1 M_FLOOR S.
    With L lights, c = half of that over L G keeps the dropped light to half the allowance,
    whatever the image: x <= c^(1/sh). (sh = 0: x^0 = 1 is never dropped, the cutoff is -1.)
    At sh = 32 with 4 lights, some point, the cutoff is r.v = 0.22; at sh = 10,000, 0.995.
    """
    lights = inputs.lights.lights
    gain = max((light.nearest_falloff for light in lights), default=1.0)
    c = 0.5 * fast_tolerance(0) * 0.1 * M_FLOOR / (max(len(lights), 1) * gain)
    sh = np.asarray(shininess, dtype=np.float64)
    with np.errstate(divide="ignore", over="ignore"):  # sh below 1e-308: c^inf = 0
        exact = np.where(sh > 0, c ** (1 / np.where(sh > 0, sh, 1)), -1.0)
    cutoff = exact.astype(dtype)
    cutoff = np.where(cutoff.astype(np.float64) > exact, np.nextafter(cutoff, dtype(-2)), cutoff)
    return np.minimum(cutoff, np.nextafter(dtype(1), dtype(0)))


def tolerance(precision: str, inputs: ShadingInputs) -> float:
    """The contract's tol for a precision mode on these inputs: 1e-5 for accurate and auto,
    the fast bound at the largest shininess the scene uses for fast."""
    if precision in ("accurate", "auto"):
        return ACCURATE_TOLERANCE
    return fast_tolerance(max_shininess(inputs))


def contract_error(c: np.ndarray, c_ref: np.ndarray, m_floor: float = 0.0) -> float:
    """The smallest tol for which c matches c_ref: max |c - c_ref| / max(|c_ref|, 0.1 M).

    Equal values count as a match even when infinite (the depth of a miss); any other
    non-finite value is an infinite error; differences below FLOAT32_TINY count as none."""
    c = np.asarray(c, dtype=np.float64)
    ref = np.asarray(c_ref, dtype=np.float64)
    same = c == ref
    m = max(float(np.abs(ref[np.isfinite(ref)]).max(initial=0.0)), m_floor)
    if m == 0.0:
        return 0.0 if same.all() else float("inf")
    with np.errstate(invalid="ignore"):
        err = np.maximum(np.abs(c - ref) - FLOAT32_TINY, 0) / np.maximum(np.abs(ref), 0.1 * m)
    err = np.where(same, 0.0, np.where(np.isfinite(err), err, np.inf))
    return float(err.max(initial=0.0))
