"""Each kernel function in isolation against a float64 NumPy evaluation of the same formula
(phongcast.reference), over a dense grid of inputs plus hand-picked hard ones.

Tolerances are derived from the unit roundoff u of the kernel's precision (2^-24 for fast,
2^-53 for accurate) and the number of roundings each formula makes; each is written with its
derivation beside the test. Inputs are rounded to the kernel's precision before the float64
evaluation, so only the kernel's own arithmetic is judged.
"""

from __future__ import annotations

import numpy as np
import pytest

from kernel_harness import rounded, run
from phongcast import reference as ref
from phongcast.accuracy import N_DOT_L_ERROR_FLOOR, N_DOT_L_ERROR_SLOPE
from phongcast.opencl import VECTOR_WIDTH

PRECISIONS = ["fast", "accurate"]
U = {"fast": 2.0**-24, "accurate": 2.0**-53}
RNG = np.random.default_rng(20261214)


def unit_vectors(count: int) -> np.ndarray:
    v = RNG.normal(size=(count, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def check(name: str, got: np.ndarray, want: np.ndarray, bound: np.ndarray) -> None:
    """|got - want| <= bound everywhere, with the worst case in the message."""
    err = np.abs(got - want)
    excess = np.where(np.isfinite(bound), err / np.maximum(bound, 1e-300), np.inf)
    excess = excess.reshape(len(got), -1).max(axis=1)
    worst = int(np.argmax(excess))
    bad = np.argwhere(~np.isfinite(got))[:3]
    assert np.isfinite(got).all(), f"{name}: non-finite output at {bad}"
    assert excess[worst] <= 1, (f"{name}: error {err.reshape(len(got), -1)[worst]} over bound "
                                f"{np.broadcast_to(bound, err.shape).reshape(len(got), -1)[worst]}"
                                f" at case {worst}: kernel {got[worst]}, float64 {want[worst]}")


@pytest.mark.parametrize("precision", PRECISIONS)
def test_diffuse_factor(precision):
    """max(n.l, 0) is exact: no rounding at all."""
    x = np.concatenate([np.linspace(-1, 1, 4001), [0.0, -0.0, 1e-7, -1e-7, 1e-38, -1e-38]])
    x = rounded(x, precision)
    got = run("diffuse_factor", "s", "s", [x], precision)
    np.testing.assert_array_equal(got, ref.diffuse_factor(x))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_reflect(precision):
    """r = 2 n (n.l) - l: 2 (n.l) is exact, its product with n_i one rounding, the difference
    one more: |dr_i| <= 2u (|2 (n.l) n_i| + |l_i|)."""
    n, l = rounded(unit_vectors(5000), precision), rounded(unit_vectors(5000), precision)
    # hard ones: l = n (r = n), l = -n, l perpendicular to n (r = -l)
    e = np.eye(3)
    n = np.concatenate([n, e, e, e])
    l = np.concatenate([l, e, -e, np.roll(e, 1, axis=0)])
    n_dot_l = rounded(ref.dot(n, l), precision)
    got = run("reflect_light", "vvs", "v", [n, l, n_dot_l], precision)
    want = ref.reflect_light(n, l, n_dot_l)
    check("reflect", got, want, 2 * U[precision] * (np.abs(2 * n_dot_l[:, None] * n) + np.abs(l)))
    np.testing.assert_array_equal(got[-9:-6], e)  # l = n reflects onto itself exactly


@pytest.mark.parametrize("precision", PRECISIONS)
def test_specular_power(precision):
    """x^sh by exponent bits and series (kernels/power.h). y = sh log2 x carries a relative
    error of a few u (log2's roundings and the product), which 2^y turns into a relative
    error of ln2 |y| times that, plus the series' and the scaling's own few u:
    |d(x^sh)| <= u (6 + 6 |ln(x^sh)|) x^sh, and below the smallest normal (2^-126 for float32,
    2^-1022 for float64) the result may be 0: an absolute error of at most that."""
    x = np.concatenate([np.linspace(0, 1, 301), 1 - np.logspace(-7, -1, 60),
                        np.logspace(-40, -1, 60)])
    sh = np.concatenate([[0.0], np.logspace(-3, 6, 55)])
    X, S = (a.ravel() for a in np.meshgrid(x, sh))
    hard = np.array([[0, 0], [0, 1], [0, 1e6], [1, 0], [1, 1], [1, 1e6], [0.5, 1e6],
                     [1e-45, 0.01], [1e-38, 1e-3], [1 - 2**-24, 1e6], [0.999999, 1e4],
                     [2**-126, 1], [np.nextafter(np.float32(1), 0), 1e4], [0.9, 1e-6],
                     [1 + 2**-23, 1e38], [1 + 2**-23, 1e6]])  # r.v rounded above 1: clamped
    X = rounded(np.concatenate([X, hard[:, 0]]), precision)
    S = rounded(np.concatenate([S, hard[:, 1]]), precision)
    got = run("specular_power", "ss", "s", [X, S], precision)
    want = ref.specular_power(X, S)
    smallest = 2.0**-126 if precision == "fast" else 2.0**-1022
    with np.errstate(divide="ignore"):
        log_result = np.abs(np.log(np.where(want > 0, want, 1.0)))
    bound = U[precision] * (6 + 6 * log_result) * want + smallest
    check("specular_power", got, want, bound)
    assert got[-16] == 1.0 and got[-13] == 1.0  # 0^0 = 1 (powr gives NaN), 1^0 = 1
    assert got[-15] == 0.0 and got[-11] == 1.0  # 0^1 = 0, 1^1e6 = 1 exactly
    np.testing.assert_array_equal(got[-2:], 1.0)  # (1 + ulp)^1e38: 1, not inf


@pytest.mark.parametrize("precision", PRECISIONS)
def test_specular_factor_and_its_cutoff(precision):
    """max(r.v, 0)^sh where n.l > 0, for blocks of VW pixels (one work-item). A block where
    no lit lane has r.v above the cutoff is 0, an error of at most cutoff^sh a lane; a block
    with one such lane computes every lane: the bound of test_specular_power applies (with
    its flush to 0 below the smallest normal). Lanes with n.l <= 0 are 0 in every block."""
    vw, sh, cutoff = VECTOR_WIDTH, 50.0, 0.6
    x = np.linspace(0.05, 0.55, vw)  # r.v of a block, every lane below the cutoff
    blocks = {"below": (x, np.ones(vw)), "one above": (np.where(np.arange(vw) == 7, 0.9, x),
                                                       np.ones(vw)),
              "above, unlit": (np.full(vw, 0.95), np.where(np.arange(vw) % 2, 0.5, -0.5))}
    # view = +z; r in the xz plane with r.v = x
    r_dot_v = rounded(np.concatenate([b[0] for b in blocks.values()]), precision)
    n_dot_l = rounded(np.concatenate([b[1] for b in blocks.values()]), precision)
    r = np.column_stack([np.sqrt(1 - r_dot_v**2), np.zeros_like(r_dot_v), r_dot_v])
    r = rounded(r, precision)
    view = np.tile([0.0, 0.0, 1.0], (len(r), 1))
    count = len(r)
    got = run("specular_factor({0}, {1}, {2}, {3}, {4})", "svvss", "s",
              [n_dot_l, r, view, np.full(count, sh), np.full(count, cutoff)], precision)
    want = ref.specular_factor(n_dot_l, r, view, sh)
    below, above, unlit = (slice(k * vw, (k + 1) * vw) for k in range(3))
    np.testing.assert_array_equal(got[below], 0.0)
    assert (np.abs(got[below] - want[below]) <= cutoff**sh).all()
    assert (want[below] > 0).all()  # the skipped highlights were there
    smallest = 2.0**-126 if precision == "fast" else 2.0**-1022
    bound = U[precision] * (6 + 6 * np.abs(np.log(want[above]))) * want[above] + smallest
    check("specular_factor, one lane above", got[above], want[above], bound)
    assert got[above][-1] > 0  # a lane below the cutoff (0.55), computed with its block
    np.testing.assert_array_equal(got[unlit][::2], 0.0)
    check("specular_factor, unlit lanes", got[unlit][1::2], want[unlit][1::2],
          U[precision] * 64 * want[unlit][1::2])


@pytest.mark.parametrize("precision", PRECISIONS)
def test_log2_and_exp2(precision):
    """The two halves of the power. log2: x - 1 is exact near 1 and the series converges
    below u, so the relative error is a few roundings: 8u. exp2 on [-126, 0]: y - round(y) is
    exact, its product with ln 2 and the Horner steps round: 4u relative."""
    x = rounded(np.concatenate([np.logspace(-37, 0, 2000), 1 - np.logspace(-7, -1, 200),
                                [1e-40, 1e-44, 0.5, 2**-0.5, 2**0.5 / 2]]), precision)
    got = run("log2_positive", "s", "s", [x], precision, header="power.h")
    want = np.log2(x)
    check("log2", got, want, 8 * U[precision] * np.abs(want) + 1e-300)
    y = rounded(np.concatenate([np.linspace(-126, 0, 5001), -np.logspace(-8, 0, 100)]),
                precision)
    got = run("exp2_nonpositive", "s", "s", [y], precision, header="power.h")
    want = np.exp2(y)
    check("exp2", got, want, 4 * U[precision] * want)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_distance_window(precision):
    """w = max(1 - (d/R)^4, 0)^2: x = d/R and x^4 round (about 3u relative on x^4), the
    subtraction is exact near x = 1 (Sterbenz) and costs u otherwise, the square doubles the
    relative error of 1 - x^4: |dw| <= 2 (1 - x^4) (3u x^4 + u) + u w <= 10u absolute."""
    d = rounded(np.concatenate([np.linspace(0, 12, 3001), [9.999999, 10, 10.000001, 1e30]]),
                precision)
    inv_range = float(rounded(0.1, precision))
    got = run("distance_window", "su", "s", [d, inv_range], precision, header="lights.h")
    want = ref.distance_window(d, inv_range)
    check("distance_window", got, want, np.full_like(want, 10 * U[precision]))
    assert (got[d * inv_range >= 1] == 0).all()  # exactly 0 from the range on
    half = run("distance_window", "su", "s", [[5.0], inv_range], precision, header="lights.h")
    assert half[0] == pytest.approx((15 / 16) ** 2, rel=10 * U[precision])  # (1 - 1/2^4)^2
    no_range = run("distance_window", "su", "s", [d, 0.0], precision, header="lights.h")
    np.testing.assert_array_equal(no_range, 1.0)  # inv_range = 0: no window


@pytest.mark.parametrize("precision", PRECISIONS)
def test_inverse_square(precision):
    """1 / d^2: two correctly rounded operations, 2u relative (4u allowed for division
    within OpenCL's 2.5 ulp)."""
    d = rounded(np.concatenate([np.logspace(-4, 15, 3000), [1e-4, 1.0, 3.0]]), precision)
    got = run("inverse_square", "s", "s", [d], precision, header="lights.h")
    want = ref.inverse_square(d)
    check("inverse_square", got, want, 4 * U[precision] * want)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_spot_cone(precision):
    """c = clamp((cd - cos_outer) inv_width, 0, 1)^2: the difference and the product round
    once each (2u relative on c), squaring adds one: |dc^2| <= 5u absolute, c^2 <= 1."""
    cos_outer = float(rounded(np.cos(np.radians(30)), precision))
    inv_width = float(rounded(1 / (np.cos(np.radians(20)) - np.cos(np.radians(30))), precision))
    cd = rounded(np.concatenate([np.linspace(-1, 1, 4001), [cos_outer, 1.0]]), precision)
    got = run("spot_cone", "suu", "s", [cd, cos_outer, inv_width], precision, header="lights.h")
    want = ref.spot_cone(cd, cos_outer, inv_width)
    check("spot_cone", got, want, np.full_like(want, 5 * U[precision]))
    assert (got[cd <= cos_outer] == 0).all() and got[-1] == 1.0
    # halfway through a penumbra from cos 0.5 to 0.75 (exact in binary): (1/2)^2 exactly
    mid = run("spot_cone", "suu", "s", [[0.625], 0.5, 4.0], precision, header="lights.h")
    assert mid[0] == 0.25
    # inner = outer: the host floors the width at 1e-4, so the edge is steep but finite
    sharp = run("spot_cone", "suu", "s", [cd, cos_outer, 1e4], precision, header="lights.h")
    assert np.isfinite(sharp).all() and sharp.max() == 1.0


@pytest.mark.parametrize("precision", PRECISIONS)
def test_position_from_barycentrics(precision):
    """p = (1 - u - v) p0 + u p1 + v p2: the weight w = 1 - u - v rounds twice, an absolute
    error of 2u (it is at most 1), each product rounds once, the two sums once each:
    |dp| <= 2u |p0| + 4u (|w p0| + |u p1| + |v p2|) + 2u |p|, componentwise."""
    count = 5000
    p0, p1, p2 = (rounded(RNG.uniform(-10, 10, (count, 3)), precision) for _ in range(3))
    u = rounded(RNG.uniform(0, 1, count), precision)
    v = rounded(RNG.uniform(0, 1, count) * (1 - u), precision)
    got = run("position_from_barycentrics", "vvvss", "v", [p0, p1, p2, u, v], precision,
              header="surface.h")
    want = ref.position_from_barycentrics(p0, p1, p2, u, v)
    w = np.abs(1 - u - v)[:, None]
    bound = 4 * U[precision] * (w * np.abs(p0) + u[:, None] * np.abs(p1)
                                + v[:, None] * np.abs(p2)) + 2 * U[precision] * (np.abs(want)
                                                                                 + np.abs(p0))
    check("position_from_barycentrics", got, want, bound)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_interpolate_normal(precision):
    """The blended vertex normals, normalized. The blend carries an absolute error of
    2u |n0| + 4u sum |w_i n_i| (as the position above); normalizing divides it by the blend's
    length and adds 3u: |dn| <= (2u + 4u sum|w_i n_i|) / |n| + 3u. Where the normals cancel
    exactly, the geometric normal is returned as it is."""
    count = 4000
    n0, n1, n2 = (rounded(unit_vectors(count), precision) for _ in range(3))
    u = rounded(RNG.uniform(0, 1, count), precision)
    v = rounded(RNG.uniform(0, 1, count) * (1 - u), precision)
    ng = rounded(unit_vectors(count), precision)
    # hard: n1 = -n0 at u = 1/2, v = 0 cancels exactly
    n0[:3], n1[:3], n2[:3] = np.eye(3), -np.eye(3), np.eye(3)
    u[:3], v[:3] = 0.5, 0.0
    got = run("interpolate_normal({0}, {1}, {2}, {3}, {4}, {5}, 0)", "vvvssv", "v",
              [n0, n1, n2, u, v, ng], precision, header="surface.h")
    want = ref.interpolate_normal(n0, n1, n2, u, v, ng)
    blend = ref.position_from_barycentrics(n0, n1, n2, u, v)
    length = np.linalg.norm(blend, axis=1, keepdims=True)
    spread = ((1 - u - v)[:, None] * np.abs(n0) + u[:, None] * np.abs(n1)
              + v[:, None] * np.abs(n2)).sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        bound = np.where(length > 0, U[precision] * ((2 + 4 * spread) / length + 3),
                         4 * U[precision])  # cancelled: ng normalized
    check("interpolate_normal", got, want, np.broadcast_to(bound, got.shape).copy())
    # cancelled: the geometric normal, normalized (4u, as v3_safe_normalize)
    np.testing.assert_allclose(got[:3], ng[:3], atol=4 * U[precision])


def test_directional_n_dot_l():
    """A directional light's float32 n.l, from the blended unit vertex normals and the
    float32 rounding of the float64 unit l, against float64's n.l: within
    E = u (3 kappa + 5) absolutely and 8u relatively, kappa = 1 / |N| of the blend
    (accuracy.py's derivation, which sets the blind-spot test of directional lights); normals
    from one direction to 1.2 rad apart, l at every angle to them, grazing most."""
    count, u = 20000, U["fast"]
    axis = unit_vectors(count)
    spread = RNG.choice([0.0, 0.01, 0.1, 0.6], count)[:, None]
    n0, n1, n2 = (rounded(unit_vectors(count) * spread + axis, "fast") for _ in range(3))
    n0, n1, n2 = (rounded(n / np.linalg.norm(n, axis=1, keepdims=True), "fast")
                  for n in (n0, n1, n2))
    uu = rounded(RNG.uniform(0, 1, count), "fast")
    vv = rounded(RNG.uniform(0, 1, count) * (1 - uu), "fast")
    across = np.cross(axis, unit_vectors(count))
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    l = across + RNG.choice([0.0, 1e-6, 1e-3, 0.1, 1.0], count)[:, None] * axis
    l /= np.linalg.norm(l, axis=1, keepdims=True)  # float64: the light table's
    got = run("v3_dot(interpolate_normal({0}, {1}, {2}, {3}, {4}, {5}, 0), {6})", "vvvssvv", "s",
              [n0, n1, n2, uu, vv, n0, l], "fast", header="surface.h")
    blend = ref.position_from_barycentrics(n0, n1, n2, uu, vv)
    kappa = 1 / np.linalg.norm(blend, axis=1)
    want = ref.dot(ref.interpolate_normal(n0, n1, n2, uu, vv, n0), l)
    error = N_DOT_L_ERROR_SLOPE * kappa + N_DOT_L_ERROR_FLOOR  # E = u (3 kappa + 5)
    check("n.l", got, want, error + 8 * u * np.abs(want))


@pytest.mark.parametrize("precision", PRECISIONS)
def test_face_forward(precision):
    """Two-sided flip: exactly n or -n, by the sign of ng.v; ng.v = 0 keeps n. Cases with
    |ng.v| below the dot product's rounding (3u) are left out: their sign is not defined."""
    count = 5000
    n, ng, view = (rounded(unit_vectors(count), precision) for _ in range(3))
    keep = np.abs(ref.dot(ng, view)) > 8 * U[precision]
    n, ng, view = n[keep], ng[keep], view[keep]
    e = np.eye(3)
    n = np.concatenate([n, e])
    ng = np.concatenate([ng, e])
    view = np.concatenate([view, np.roll(e, 1, axis=0)])  # ng.v = 0 exactly
    got = run("face_forward", "vvv", "v", [n, ng, view], precision, header="surface.h")
    np.testing.assert_array_equal(got, ref.face_forward(n, ng, view))
    np.testing.assert_array_equal(got[-3:], e)


@pytest.mark.parametrize("precision", PRECISIONS)
def test_safe_normalize(precision):
    """x / |x| via rsqrt (fast; OpenCL allows it 2 ulp) or 1 / sqrt (accurate): a few
    roundings, 4u per component; the zero vector gives 0, not NaN."""
    x = rounded(np.concatenate([RNG.normal(size=(3000, 3)) * np.logspace(-15, 15, 3000)[:, None],
                                np.zeros((1, 3))]), precision)
    got = run("v3_safe_normalize", "v", "v", [x], precision, header="vec3.h")
    want = ref.normalize(x)
    check("safe_normalize", got, want, np.full_like(want, 4 * U[precision]))
    np.testing.assert_array_equal(got[-1], 0.0)
