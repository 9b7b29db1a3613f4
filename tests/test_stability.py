"""The stability corpus: the inputs where naive ways of computing Phong fail (NaN, Inf,
artifacts), each named, each rendered by the OpenCL kernel in both precisions and by the
float64 reference. For each case: no NaN, no Inf, the two agree within the contract of
docs/lighting.md, and the case's own expected value holds. docs/stability.md tabulates what
the naive method does on each case; bench/stability_figures.py measures it."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from conftest import overhead_plane, trace_scene
from kernel_harness import rounded, run
from phongcast import Light
from phongcast.accuracy import contract_error, contract_floor, highlight_cutoff, tolerance
from phongcast.layers import Layers
from phongcast.opencl import PRECISIONS
from phongcast.readers.meshes import GeometryWarning
from phongcast.tables import light_row

SIZE = 33  # odd: the centre pixel's ray is the camera axis


def overhead(material: str, lights: str, size: int = SIZE, height: float = 5.0,
             fov: float = 40.0) -> str:
    """A plane seen from straight above, the camera axis through its origin."""
    return overhead_plane(material, lights, size=size, height=height, fov=fov, plane=20)


def shade_all(path, fast_tol: float | None = None) -> dict[str, Layers]:
    """Shade with every method; assert finite output and agreement within the contract
    (fast: fast_tolerance(sh) unless the case states its own bound; accurate and auto: 1e-5)."""
    traced = trace_scene(path)
    out = {"numpy": traced.shade("numpy")}
    floor = contract_floor(traced.inputs)
    for precision in PRECISIONS:
        layers = traced.shade("opencl", precision)
        tol = fast_tol if precision == "fast" and fast_tol else tolerance(precision, traced.inputs)
        for name in ("beauty", *Layers.TERMS, "normal"):
            got, want = getattr(layers, name), getattr(out["numpy"], name)
            assert np.isfinite(got).all(), f"{precision} {name}: NaN or Inf"
            err = contract_error(got, want, floor)
            assert err <= tol, f"{precision} {name}: error {err:.3g} > {tol:.3g}"
        out[precision] = layers
    assert np.isfinite(out["numpy"].beauty).all()
    return out


def centre(image: np.ndarray) -> np.ndarray:
    return image[SIZE // 2, SIZE // 2]


def test_shininess_zero_with_r_dot_v_zero(scene_file):
    """sh = 0: x^0 = 1 for every x >= 0, 0^0 included (powr(0, 0) is NaN): the specular term
    is s_s m_s wherever n.l > 0, even where r.v <= 0."""
    path = scene_file(overhead("specular = 0.5\nshininess = 0", """
        [[lights]]
        type = "directional"
        direction = [1, -0.2, 0]   # grazing from -x: r points away from the camera
    """))
    for layers in shade_all(path).values():
        np.testing.assert_allclose(layers.specular, 0.5, rtol=1e-6)
    assert run("specular_power", "ss", "s", [[0.0], [0.0]], "fast")[0] == 1.0


@pytest.mark.parametrize(("sh", "fov"), [(1e4, 4.0), (1e6, 0.4)])
def test_huge_shininess(scene_file, sh, fov):
    """sh = 1e4 and 1e6, the light straight down: the highlight falls off as
    exp(-sh theta^2 / 2) with the view angle theta, so a narrow field of view spreads it over
    the image. float32 rounding of r.v is amplified sh times: fast mode's bound
    fast_tolerance(sh) covers it; accurate holds 1e-5."""
    path = scene_file(overhead(f"specular = 1\nshininess = {sh:g}", """
        [[lights]]
        type = "directional"
        direction = [0, -1, 0]
    """, size=65, fov=fov))
    layers = shade_all(path)
    spec = layers["numpy"].specular[..., 0]
    assert spec.max() == pytest.approx(1.0) and spec.min() < 0.01  # the whole falloff
    assert ((spec > 0.01) & (spec < 0.99)).mean() > 0.2


@pytest.mark.parametrize("sh", [5000.0, 1e20])
def test_r_dot_v_exactly_one(scene_file, sh):
    """The camera axis straight down, the light straight down: on the centre pixel r = n = v
    and (r.v)^sh = 1 exactly, for any sh. At sh = 1e20 the highlight cutoff c^(1/sh) rounds
    to 1 in float32 and float64: it is kept below 1, or the peak itself would be dropped."""
    path = scene_file(overhead(f"specular = 0.75\nshininess = {sh:g}", """
        [[lights]]
        type = "directional"
        direction = [0, -1, 0]
    """))
    for name, layers in shade_all(path).items():
        np.testing.assert_allclose(centre(layers.specular), 0.75, rtol=1e-6, err_msg=name)
    one = run("specular_power", "ss", "s", [[1.0, 1.0], [5000.0, 1e6]], "fast")
    np.testing.assert_array_equal(one, 1.0)


def test_highlight_below_the_cutoff_everywhere(scene_file):
    """A purely specular plane (m_d = 0, no ambient) whose r.v stays below the kernel's
    highlight cutoff over the whole image: the kernel skips every power (kernels/phong.h),
    while the reference's highlight, up to 0.8^200 = 4e-20, is positive. The beauty is then
    nothing but that highlight, M falls to the contract's floor, and the contract is
    absolute: the worst case for the skip (accuracy.highlight_cutoff), and it must hold."""
    path = scene_file(overhead("diffuse = [0, 0, 0]\nspecular = 1\nshininess = 200", """
        [[lights]]
        type = "directional"
        direction = [1, -0.5, 0]   # r 63 degrees from the normal; the view within 27
    """))
    traced = trace_scene(path)
    cutoff = highlight_cutoff(np.array([200.0]), traced.inputs)[0]
    layers = shade_all(path)
    spec = layers["numpy"].specular
    assert 0 < spec.max() <= cutoff**200, (spec.max(), cutoff**200)
    for precision in ("fast", "accurate"):
        np.testing.assert_array_equal(layers[precision].specular, 0, err_msg=precision)


@pytest.mark.parametrize("n_dot_l", [1e-7, 0.0, -1e-7])
def test_grazing_light(scene_file, n_dot_l):
    """Light at n.l = 1e-7, 0 and -1e-7: the diffuse term is n.l m_d (or 0), and the
    specular term is cut wherever n.l <= 0."""
    y = -n_dot_l / math.sqrt(1 - n_dot_l**2)
    path = scene_file(overhead("specular = 1\nshininess = 1", f"""
        [[lights]]
        type = "directional"
        direction = [0, {y!r}, -1]
    """))
    for name, layers in shade_all(path).items():
        want = max(n_dot_l, 0) * 0.8
        np.testing.assert_allclose(layers.diffuse, want, rtol=1e-4, atol=1e-12, err_msg=name)
        if n_dot_l <= 0:
            np.testing.assert_array_equal(layers.specular, 0, err_msg=name)


def test_light_on_the_surface_point():
    """A point light exactly at p: d is floored at 1e-4 (no division by zero), l = 0, so
    n.l = 0 and no direct light arrives: no NaN from 0/0."""
    row = light_row(Light(kind="point", position=(1.0, 2.0, 3.0), intensity=5.0),
                    np.zeros(3))
    p = np.array([[1.0, 2.0, 3.0], [1.0, 2.0, 3.0 + 1e-6]])
    for precision in ("fast", "accurate"):
        att = run("point_light({1}, {0}).att", "vt", "s", [p, row], precision, "lights.h")
        l = run("point_light({1}, {0}).l", "vt", "v", [p, row], precision, "lights.h")
        np.testing.assert_allclose(att, 5 / 1e-8, rtol=1e-5)  # d = max(|L|, 1e-4)
        assert np.isfinite(l).all() and np.linalg.norm(l[0]) == 0
        assert np.linalg.norm(l[1]) <= 1e-6 / 1e-4 + 1e-9  # |L| / d: short, never NaN


def test_point_light_in_the_plane(scene_file):
    """A point light in the plane itself: n.l = 0 on the whole plane, no light, no NaN; the
    nearest pixel is a pitch away from it, and fast mode meets its ordinary bound."""
    path = scene_file(overhead("", """
        [[lights]]
        type = "point"
        position = [0.3, 0, 0.3]
        [[lights]]
        type = "directional"
        direction = [0, -1, 0]
    """))
    layers = shade_all(path)
    np.testing.assert_allclose(layers["numpy"].diffuse, 0.8, rtol=1e-6)


@pytest.mark.parametrize("height", [5.0, 4.0])
def test_point_light_just_above_the_surface(scene_file, height):
    """A point light h = 1e-6 above the plane, over the centre pixel, the eye 4 or 5 units
    away: the distance floor holds the attenuation at I / 1e-8, so nothing overflows. In
    float32 the hit position is about 4u |p| off, and n.l = h / d would move by that over h:
    up to 4u |p| / h ~ 1.2 (fast mode's former blind spot). The lanes where float32 cannot
    resolve the light take float64 light geometry (kernels/lights_at.h): fast mode meets its
    ordinary bound, auto and accurate 1e-5."""
    path = scene_file(overhead("", """
        [[lights]]
        type = "point"
        position = [0, 1e-6, 0]
    """, height=height))
    layers = shade_all(path)
    assert 0 < layers["accurate"].diffuse.max() <= 1e8 * 0.8 * 1.0001
    for precision in PRECISIONS:  # the brightest pixel, where float32 alone was off most
        np.testing.assert_allclose(centre(layers[precision].diffuse),
                                   centre(layers["numpy"].diffuse), rtol=1e-5)


def test_point_light_on_the_plane_seen_from_above(scene_file):
    """A point light exactly in the plane, the only light, the eye straight above: n.l = 0
    exactly everywhere, so the reference is black, and the contract, its M at its floor, is
    absolute. Float32 cannot tell the light's height above the plane from its rounding noise
    (it wrote up to 0.005 near the light): those lanes take float64 light geometry, and every
    precision writes black: at most the float64 rounding of the hit position rebuilt from
    float32 barycentrics, (1 - u - v) y0 + u y1 + v y2 for y0 = y1 = y2, a few 1e-16 of the
    light's I / d^2 (measured 1.5e-16 with the packet tracer's barycentrics)."""
    path = scene_file(overhead("specular = 0.5\nshininess = 8", """
        [[lights]]
        type = "point"
        position = [0.31, 0, -0.17]
    """))
    for name, layers in shade_all(path).items():
        np.testing.assert_allclose(layers.diffuse, 0, atol=1e-12, err_msg=name)
        np.testing.assert_allclose(layers.specular, 0, atol=1e-12, err_msg=name)


def test_range_exactly_and_below_the_floor(scene_file):
    """At d = range the window is exactly 0; a range below the distance floor (1e-5 < 1e-4)
    lights nothing at all, and nothing divides by zero."""
    path = scene_file(overhead("", """
        [[lights]]
        type = "point"
        position = [0, 1e-6, 0]
        range = 1e-5
    """))
    for layers in shade_all(path).values():
        np.testing.assert_array_equal(layers.diffuse, 0)
    window = run("distance_window", "su", "s", [[10.0, 1e-4], 0.1], "fast", "lights.h")
    np.testing.assert_array_equal(window, [0.0, 1.0 - 0.0])  # d = range; d << range


@pytest.mark.parametrize(("inner", "outer"), [(30, 30), (0, 90), (90, 90)])
def test_spot_degenerate_cones(scene_file, inner, outer):
    """inner = outer: the penumbra's width 0 is floored at 1e-4 (naively 0/0 on the edge);
    outer = 90: the cone is the whole lower half-space, cos(outer) = 6e-17, not 0."""
    path = scene_file(overhead("", f"""
        [[lights]]
        type = "spot"
        position = [0, 2, 0]
        direction = [0, -1, 0]
        inner_angle = {inner}
        outer_angle = {outer}
        intensity = 4
    """))
    layers = shade_all(path)
    assert centre(layers["numpy"].diffuse)[0] == pytest.approx(4 / 4 * 0.8, rel=1e-5)


def test_normals_that_cancel(scene_file):
    """Vertex normals +z, -z, +z: their blend is zero on the line u = 1/2 (v = 0) and tiny near
    it; the geometric normal stands in where it is exactly zero (naively 0/0)."""
    mesh = scene_file("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nvn 0 0 1\nvn 0 0 -1\nvn 0 0 1\n"
                      "f 1//1 2//2 3//3\n", "cancel.obj")
    path = scene_file(f"""
        [image]
        width = 41
        height = 41
        [camera]
        position = [0, 0, 3]
        [[objects]]
        mesh = "{mesh.name}"
        [[lights]]
        type = "directional"
        direction = [0, 0, -1]
    """)
    shade_all(path)
    n0, n1, n2 = (np.array([[0, 0, s]], float) for s in (1, -1, 1))
    got = run("interpolate_normal({0}, {1}, {2}, {3}, {4}, {5}, 0)", "vvvssv", "v",
              [n0, n1, n2, [0.5], [0.0], [[0.0, 0.0, 1.0]]], "fast", "surface.h")
    np.testing.assert_array_equal(got, [[0, 0, 1]])


def test_degenerate_triangles_are_dropped(scene_file):
    """A zero-area triangle (three collinear vertices) beside a good one: dropped with a
    warning, the render is finite; in the kernel its normal would be normalize(0)."""
    mesh = scene_file("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nv 2 2 0\nv 3 3 0\nv 4 4 0\n"
                      "f 1 2 3\nf 4 5 6\n", "degenerate.obj")
    path = scene_file(f"""
        [image]
        width = 17
        height = 17
        [camera]
        position = [0, 0, 4]
        [[objects]]
        mesh = "{mesh.name}"
        [[lights]]
        type = "directional"
        direction = [0, 0, -1]
    """)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        traced = trace_scene(path)
    assert any(issubclass(w.category, GeometryWarning) and "degenerate" in str(w.message)
               for w in caught)
    assert traced.geometry.triangle_count == 1
    shade_all(path)


def test_camera_far_from_the_origin(scene_file):
    """A unit sphere and its camera 1e5 from the world origin render as they do at the origin:
    the host subtracts the eye in float64 (lighting.md), so float32 spacing at 1e5 (0.008)
    never enters."""
    def sphere_at(offset: float, name: str):
        return scene_file(f"""
            [image]
            width = 48
            height = 48
            [camera]
            position = [{offset}, 0, {offset + 4}]
            look_at = [{offset}, 0, {offset}]
            [materials.m]
            specular = 1
            shininess = 200
            [[objects]]
            shape = "sphere"
            material = "m"
            translate = [{offset}, 0, {offset}]
            [[lights]]
            type = "point"
            position = [{offset + 2}, 2, {offset + 4}]
            intensity = 10
        """, name)

    near = shade_all(sphere_at(0.0, "near.toml"))
    far = shade_all(sphere_at(1e5, "far.toml"))
    for method in near:
        err = contract_error(far[method].beauty, near[method].beauty)
        assert err < 1e-4, f"{method}: far from the origin differs by {err:.3g}"


@pytest.mark.parametrize("intensity", [1e30, 1e-30])
def test_extreme_intensities(scene_file, intensity):
    """1e30 and 1e-30 stay finite and relative: the results (about 1e29 and 1e-31) are
    inside float32's range, and the contract's M scales with them."""
    path = scene_file(overhead("specular = 0.5\nshininess = 20", f"""
        [[lights]]
        type = "point"
        position = [0.5, 2, 0.5]
        intensity = {intensity:g}
    """))
    layers = shade_all(path)
    peak = layers["fast"].diffuse.max()
    assert intensity * 0.01 < peak < intensity


def centre_of(image: np.ndarray, size: int) -> float:
    return float(image[size // 2, size // 2, 0])


FLOAT32_MAX = float(np.finfo(np.float32).max)


@pytest.mark.parametrize("kind", ["point", "spot"])
@pytest.mark.parametrize("intensity", [1.0, 1e20, 1e29, 1e30, 1e31, 1e35])
def test_float32_overflow_is_the_only_inf(kind, intensity):
    """Documented: an attenuation I / max(d, 1e-4)^2 beyond float32's 3.4e38 is the one input
    that yields Inf in fast mode (the input overflows float32, not the method): over a grid
    of intensities and distances, the fast kernel's att is +inf exactly where that partial
    product exceeds float32's largest (a cone below 1 multiplies it after: the brightness
    rule counts it as 1 for this reason), and finite and right everywhere else; accurate is
    right everywhere. No case sits within a factor 2 of the limit, where rounding decides. (A spot
    light on its own axis, with inner 0 and outer 90, has the cone cd^2 with
    cd = |L| / max(|L|, 1e-4): the floored l is shorter than a unit vector below 1e-4.)"""
    light = Light(kind=kind, position=(0.0, 0.0, 0.0), intensity=intensity,
                  **({"direction": (0.0, 0.0, 1.0), "outer_angle": 90.0} if kind == "spot"
                     else {}))
    row = light_row(light, np.zeros(3))
    d = np.array([1e-6, 1e-5, 1e-4, 1e-3, 1.0, 1e3])
    p = np.column_stack([np.zeros_like(d), np.zeros_like(d), d])  # on the spot's axis
    falloff = intensity / np.maximum(d, 1e-4) ** 2  # I w / d^2, the partial product
    want = falloff.copy()
    if kind == "spot":  # cone = cd^2 (inner 0, outer 90); l = L / max(|L|, 1e-4): cd = d / 1e-4
        want *= np.minimum(d / 1e-4, 1.0) ** 2
    for x in (falloff, want):
        assert np.all((x > 2 * FLOAT32_MAX) | (x < FLOAT32_MAX / 2)), x
    att = run(f"{kind}_light({{1}}, {{0}}).att", "vt", "s", [p, row], "fast", "lights.h")
    np.testing.assert_array_equal(np.isposinf(att), falloff > FLOAT32_MAX, err_msg=str(falloff))
    finite = falloff < FLOAT32_MAX
    np.testing.assert_allclose(att[finite], want[finite], rtol=1e-5)
    att64 = run(f"{kind}_light({{1}}, {{0}}).att", "vt", "s", [p, row], "accurate",
                "lights.h")
    np.testing.assert_allclose(att64, want, rtol=1e-12)
    assert rounded(1e39, "fast") == np.inf
