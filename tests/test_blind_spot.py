"""Fast mode's blind spot (kernels/lights_at.h, phongcast.blind_spot): lights at and near
surfaces that are not axis-aligned, the build-time rule that leaves the test out where no hit
point can need it, and random flat scenes where that rule decides, every image against the
float64 reference."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import trace_scene
from phongcast import Camera, Light, Material, Scene, SceneObject, blind_spot, embree
from phongcast.accuracy import (
    BLIND_SPOT_SLOPE,
    DIRECTIONAL_GRAZING_FLOOR,
    DIRECTIONAL_GRAZING_SLOPE,
    FLOAT32_EPS,
    GRAZING_SLOPE,
    LARGE_TRIANGLE,
    contract_error,
    contract_floor,
    tolerance,
)
from phongcast.blind_spot import (
    LARGE_BIT,
    blind_light,
    blind_spot_faces,
    blind_spot_rows,
    mark,
    sun_light,
)
from phongcast.geometry import build_geometry
from phongcast.layers import Layers
from phongcast.opencl import KernelConfig
from phongcast.tables import L_POSITION, shading_inputs

LAYERS = ("beauty", *Layers.TERMS)
TILT = (27.0, 0.0, 13.0)  # no axis along the plane's normal
CENTRE = (0.3, -0.7, 0.2)


def plane_scene(lights: tuple[Light, ...], rotate=TILT, size: float = 12.0,
                objects: tuple[SceneObject, ...] = (), pixels: int = 40) -> Scene:
    material = Material(diffuse=(0.7, 0.4, 0.2), specular=(0.6, 0.6, 0.6), shininess=5.0)
    plane = SceneObject(shape="plane", shape_params={"size": size}, material="m",
                        rotate=rotate, translate=CENTRE)
    return Scene(path=Path("plane.toml"), width=pixels, height=pixels,
                 camera=Camera(position=(0.5, 3.0, 4.0), look_at=(0.0, -0.5, 0.0), fov=60.0),
                 materials={"m": material}, objects=(plane, *objects), lights=lights,
                 ambient=(0.0, 0.0, 0.0))


def on_the_plane(rotate=TILT, along: float = 0.4) -> tuple[np.ndarray, np.ndarray]:
    """A world point of the plane `along` from its centre, in the plane of its float32 mesh
    (which the shaders read), and the mesh's unit normal."""
    g = trace_scene(plane_scene((), rotate, pixels=2)).geometry
    corner = g.positions[g.faces[0, 0]].astype(np.float64) + np.asarray(g.eye)
    normal = g.normals[g.faces[0, 0]].astype(np.float64)
    normal /= np.linalg.norm(normal)
    tangent = np.cross(normal, [0.0, 0.0, 1.0])
    point = np.array(CENTRE) + along * tangent / np.linalg.norm(tangent)
    return point - np.dot(point - corner, normal) * normal, normal


def check(traced, precisions=("fast", "auto")) -> None:
    """Every layer of every precision within its bound of the float64 reference."""
    ref = traced.shade("numpy")
    floor = contract_floor(traced.inputs)
    for precision in precisions:
        got = traced.shade("opencl", precision)
        tol = tolerance(precision, traced.inputs)
        for name in LAYERS:
            err = contract_error(getattr(got, name), getattr(ref, name), floor)
            assert err <= tol, f"{precision} {name}: error {err:.3g} > {tol:.3g}"


@pytest.mark.parametrize("height", [0.0, 1e-7, 1e-5, 1e-3])
def test_point_light_at_a_tilted_plane(height):
    """A point light in, or just above, a plane no axis is normal to: float32's rounding of n
    and l (u in each component) is not small against n.l = h/d there, so the lanes in the
    blind spot take n.l from float64 n and l too. Float32 n.l was off by 22 (relative to the
    image's largest value) with the light in the plane, 6.6e-4 at 1e-5 above it."""
    point, normal = on_the_plane()
    light = Light(kind="point", position=tuple(point + height * normal), intensity=2.0)
    check(trace_scene(plane_scene((light,))))


def test_a_flat_scene_clear_of_its_lights_has_no_test():
    """A wall (flat: one normal at all its corners) with point and spot lights well above it:
    no hit point can be in their blind spots, so the program is built without the test (the
    same program as a scene without point lights), and the image is right."""
    lights = (Light(kind="point", position=(0.0, 3.0, 0.0), intensity=4.0),
              Light(kind="spot", position=(1.0, 3.5, 0.5), direction=(0.0, -1.0, 0.0),
                    inner_angle=15.0, outer_angle=35.0, intensity=6.0))
    traced = trace_scene(plane_scene(lights, rotate=(0.0, 0.0, 0.0)))
    assert blind_spot_rows(traced.inputs) == ()
    assert not KernelConfig.for_inputs(traced.inputs, "fast").blind_spot
    check(traced)


def test_what_keeps_the_test():
    """A light near a flat plane, and any light with a smooth sphere in the scene (its
    triangles along the light's terminator are marked), keep it; a directional light keeps
    it on the sphere, not over the plane it shines straight down on, and grazing the
    plane."""
    near = Light(kind="point", position=(0.0, -0.65, 0.0), intensity=1.0)
    far = Light(kind="point", position=(0.0, 3.0, 0.0), intensity=1.0)
    sun = Light(kind="directional", direction=(0.0, -1.0, 0.0))
    flat = (0.0, 0.0, 0.0)
    assert blind_spot_rows(trace_scene(plane_scene((sun, near, far), flat)).inputs) == (1,)
    sphere = SceneObject(shape="sphere", shape_params={"radius": 0.5, "subdivisions": 2},
                         material="m", translate=(0.0, 5.0, -20.0))
    inputs = trace_scene(plane_scene((sun, near, far), flat, objects=(sphere,))).inputs
    assert blind_spot_rows(inputs) == (0, 1, 2)
    assert KernelConfig.for_inputs(inputs, "fast").blind_rows == (0, 1, 2)
    assert KernelConfig.for_inputs(inputs, "accurate").blind_rows == ()
    # n.l = sin(angle) over the flat plane: marked below about 0.111 (6.4 degrees), not above
    for degrees, rows in ((5.5, (0,)), (7.0, ())):
        angle = np.radians(degrees)
        low = Light(kind="directional", direction=(np.cos(angle), -np.sin(angle), 0.0))
        assert blind_spot_rows(trace_scene(plane_scene((low,), flat)).inputs) == rows


def test_a_mesh_above_the_size_limit_keeps_the_test(monkeypatch):
    """The rule does not look at scenes above LARGEST triangles x point and spot lights: the
    test stays, every triangle marked (every block runs the tested copy of the code), and the
    image is right."""
    light = Light(kind="point", position=(0.0, 3.0, 0.0), intensity=1.0)
    traced = trace_scene(plane_scene((light,), (0.0, 0.0, 0.0)))
    inputs = traced.inputs
    assert blind_spot_rows(inputs) == ()
    monkeypatch.setattr(blind_spot, "LARGEST", len(inputs.geometry.faces) - 1)
    assert blind_spot_rows(inputs) == (0,)
    assert (blind_spot.blind_spot_faces(inputs).faces[1:] == 1).all()
    check(traced)


def test_the_size_limit_counts_point_and_spot_lights(monkeypatch):
    """A directional light's rule and the large triangles' cost a few ns a triangle, a point
    or spot light's 13-29: a mesh under directional lights alone is looked at up to
    LARGEST_FACES triangles, whatever LARGEST, and marked without looking above it."""
    sun = Light(kind="directional", direction=(0.0, -1.0, 0.0))
    inputs = trace_scene(plane_scene((sun,), (0.0, 0.0, 0.0))).inputs
    faces = len(inputs.geometry.faces)
    monkeypatch.setattr(blind_spot, "LARGEST", 0)
    assert blind_spot_rows(inputs) == ()  # the sun straight above the plane: clear
    monkeypatch.setattr(blind_spot, "LARGEST_FACES", faces - 1)
    assert blind_spot_rows(inputs) == (0,)
    marks = blind_spot.blind_spot_faces(inputs, large=True)
    assert (marks.faces[1:] == (1 | blind_spot.LARGE_BIT)).all() and marks.large


def test_without_the_native_library_every_triangle_is_marked(monkeypatch):
    """Where the packet tracer's library is unavailable (embreex's loop traces), the rule is
    not run: every triangle is marked for every light, and the image is right."""
    lights = (Light(kind="directional", direction=(0.0, -1.0, 0.0)),
              Light(kind="point", position=(0.0, 3.0, 0.0), intensity=1.0),
              Light(kind="spot", position=(1.0, 3.5, 0.5), direction=(0.0, -1.0, 0.0),
                    inner_angle=15.0, outer_angle=35.0, intensity=6.0))
    traced = trace_scene(plane_scene(lights, (0.0, 0.0, 0.0)))
    assert blind_spot_rows(traced.inputs) == ()  # the native rule: clear of both
    monkeypatch.setattr(blind_spot, "packet_tracer", lambda: None)
    marks = blind_spot_faces(traced.inputs)
    assert marks.rows == (0, 1, 2)
    assert marks.faces[0] == 0 and (marks.faces[1:] == 0b111).all()
    assert KernelConfig.for_inputs(traced.inputs, "fast", blind=marks).blind_rows == (0, 1, 2)
    check(traced)


def fires(corners: np.ndarray, normals: np.ndarray, light: np.ndarray, weights: np.ndarray,
          band: bool = False) -> np.ndarray:
    """(T,) bool: whether the kernel's test fires for a light at `light` at any of the
    barycentric `weights` (W, 3) of each triangle (T corners (3, 3) and vertex normals), in
    float64: D = u (4 |p| + |L|),
    d = |L - p|, h = n.(L - p) with n the normalized blend N / |N| of the vertex normals;
    D > 16u d, or D > 64u h > -2D, or (band: auto) n.l = h / d in the band S kappa + F,
    kappa = 1 / |N| (|h| for either side: the kernel's n is turned to the viewer)."""
    p = np.einsum("wc,tck->twk", weights, corners)
    n = np.einsum("wc,tck->twk", weights, normals)
    length = np.linalg.norm(n, axis=2)
    n /= length[..., None]
    to_light = light - p
    d = np.linalg.norm(to_light, axis=2)
    h = np.abs((n * to_light).sum(axis=2))
    slack = FLOAT32_EPS * (4 * np.abs(p).sum(axis=2) + np.abs(light).sum())
    in_band = band & (h < (DIRECTIONAL_GRAZING_SLOPE / length + DIRECTIONAL_GRAZING_FLOOR) * d)
    return ((slack > BLIND_SPOT_SLOPE * d) | (slack > GRAZING_SLOPE * h) | in_band).any(axis=1)


def native_shim():
    tracer = embree.packet_tracer()
    assert tracer is not None  # else nothing would be looked at
    return tracer.shim


WEIGHTS = np.array([(1 - a - b, a, b) for a in np.linspace(0, 1, 21)
                    for b in np.linspace(0, 1, 21) if a + b <= 1])


def test_marked_triangles_hold_every_point_that_can_fire():
    """The per-triangle rule (blind_spot.c) against the test itself, sampled: curved
    triangles (vertex normals apart, of any length) whose planes pass at heights from 0 to 30
    from a light, near it and far; every triangle on which some sampled point fires is
    marked, and the rule is no blanket (most triangles far from the light are unmarked)."""
    rng = np.random.default_rng(15)
    count = 2000
    shim = native_shim()
    for light in (np.array([0.3, -0.2, 0.5]), np.array([-7.0, 4.0, -12.0])):
        for height in (0.0, 1e-6, 1e-3, 0.05, 0.3, 1.0, 30.0):
            axis = rng.normal(size=(count, 3))
            axis /= np.linalg.norm(axis, axis=1)[:, None]
            tangent = np.cross(axis, rng.normal(size=(count, 3)))
            tangent /= np.linalg.norm(tangent, axis=1)[:, None]
            other = np.cross(axis, tangent)
            spread = rng.uniform(0.01, 3.0, (count, 1, 1))
            offsets = rng.normal(size=(count, 3, 2)) * spread
            corners = (light + height * axis[:, None] + offsets[..., :1] * tangent[:, None]
                       + offsets[..., 1:] * other[:, None]).astype(np.float32)
            normals = ((axis[:, None] + rng.normal(0, 0.2, (count, 3, 3)))
                       * rng.uniform(0.5, 2.0, (count, 3, 1))).astype(np.float32)
            marked = mark(shim, corners.reshape(-1, 3), normals.reshape(-1, 3),
                          np.arange(3 * count).reshape(count, 3), [blind_light(light, 1)]) != 0
            hits = fires(corners.astype(np.float64), normals.astype(np.float64),
                         np.float32(light).astype(np.float64), WEIGHTS)
            assert not (hits & ~marked).any(), f"{light} {height}: unmarked triangles fire"
            if height <= 1e-3:
                assert hits.mean() > 0.5  # the sampling finds the blind spot
            if height == 30.0:
                assert marked.mean() < 0.2


def sun_fires(normals: np.ndarray, towards: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """(T,) bool: whether the kernel's test for a directional light (towards: the unit l)
    fires at any of the barycentric `weights` (W, 3) of each triangle (T vertex normals
    (3, 3)), in float32 in the kernel's order of operations (surface.h's blend and
    normalization, lights_at.h's test): |n.l| < S kappa + F, kappa = 1 / |N|."""
    f = np.float32
    n0, n1, n2 = (normals[:, None, k].astype(f) for k in range(3))
    u, v = (weights[None, :, k, None].astype(f) for k in (1, 2))
    blend = (n0 * ((f(1) - u) - v) + n1 * u) + n2 * v
    len2 = (blend[..., 0] * blend[..., 0] + blend[..., 1] * blend[..., 1]
            + blend[..., 2] * blend[..., 2])
    kappa = f(1) / np.sqrt(np.where(len2 > 0, len2, f(1)))
    n = blend * kappa[..., None]
    l = towards.astype(f)
    n_dot_l = n[..., 0] * l[0] + n[..., 1] * l[1] + n[..., 2] * l[2]
    threshold = f(DIRECTIONAL_GRAZING_SLOPE) * kappa + f(DIRECTIONAL_GRAZING_FLOOR)
    return (np.abs(n_dot_l) < threshold).any(axis=1)


def test_sun_marks_hold_every_point_that_can_fire():
    """blind_spot.c's rule for directional lights against the kernel's test, sampled: curved
    triangles (vertex normals apart, of any length, or one normal at every corner) at every
    angle to the light from grazing to 0.5 (n.l = 0.5); every triangle on which some
    sampled point fires is marked, and the rule is no blanket (a triangle of one normal
    is marked only within 1% of where its n.l can fire)."""
    rng = np.random.default_rng(16)
    count = 4000
    for spread in (0.0, 0.05, 0.3):
        axis = rng.normal(size=(count, 3))
        axis /= np.linalg.norm(axis, axis=1)[:, None]
        tangent = np.cross(axis, rng.normal(size=(count, 3)))
        tangent /= np.linalg.norm(tangent, axis=1)[:, None]
        lengths = rng.uniform(0.5, 2.0, (count, 3, 1)) if spread else 1.0
        normals = ((axis[:, None] + rng.normal(0, spread, (count, 3, 3))) * lengths
                   ).astype(np.float32)
        for towards in (np.array([0.6, 0.0, 0.8]), np.array([-0.48, 0.6, -0.64])):
            # each triangle's axis at n.l = cos(angle), angle up to 60 degrees off grazing
            cosine = rng.uniform(-0.5, 0.5, (count, 1))
            frame = np.cross(towards, tangent)
            frame /= np.linalg.norm(frame, axis=1)[:, None]
            turned = cosine * towards + np.sqrt(1 - cosine**2) * frame
            rotated = normals - (normals @ axis[..., None]) * axis[:, None] \
                + (normals @ axis[..., None]) * turned[:, None]
            rotated = rotated.astype(np.float32)
            marked = mark(native_shim(), np.zeros((3 * count, 3), np.float32),
                          rotated.reshape(-1, 3), np.arange(3 * count).reshape(count, 3),
                          [sun_light(-towards, 1)]) != 0
            hits = sun_fires(rotated, towards, WEIGHTS)
            assert not (hits & ~marked).any(), f"{spread} {towards}: unmarked triangles fire"
            assert hits.mean() > 0.1  # the sampling finds the terminator
            if not spread:
                tau = DIRECTIONAL_GRAZING_SLOPE + DIRECTIONAL_GRAZING_FLOOR
                assert not (marked & (np.abs(cosine[:, 0]) > 1.02 * tau)).any()


def test_large_marks_hold_every_point_that_needs_them():
    """blind_spot.c's large-triangle rule, sampled: triangles of every size from 1e-3 to 1e3
    at distances from 0.1 to 100 from the eye (the origin), some through it. Every triangle
    with a sampled point where the float32 blend's bound u (|p_0| + 2 sum w_j |p_j| + |p|)
    exceeds (3 LARGE_TRIANGLE + 1) u |p| = 5u |p| (|.| the sum of magnitudes: what the rule
    promises, accuracy.py) is marked; at every sampled point of an unmarked one, the float32
    blend (the kernel's order) is within 5u |p| of float64's; and the rule is no blanket
    (triangles a few 1e-3 wide are not marked 0.1 or more from the eye)."""
    rng = np.random.default_rng(17)
    count, u = 3000, FLOAT32_EPS
    distance = 10.0 ** rng.uniform(-1, 2, (count, 1, 1))
    size = 10.0 ** rng.uniform(-3, 3, (count, 1, 1))
    centre = rng.normal(size=(count, 1, 3))
    centre *= distance / np.linalg.norm(centre, axis=2, keepdims=True)
    corners = (centre + size * rng.normal(size=(count, 3, 3))).astype(np.float32)
    normals = np.tile(np.float32([0.0, 0.0, 1.0]), (3 * count, 1))
    marked = mark(native_shim(), corners.reshape(-1, 3), normals,
                  np.arange(3 * count).reshape(count, 3), [], large=True) == LARGE_BIT
    c = corners.astype(np.float64)
    w = WEIGHTS
    p = np.einsum("wc,tck->twk", w, c)
    norm1 = np.abs(p).sum(axis=2)
    corner1 = np.abs(c).sum(axis=2)  # (T, 3)
    blend = corner1[:, None, 0] + 2 * corner1 @ w.T + norm1
    # what the rule promises an unmarked triangle: u (3 P + |p|) <= (3 x 4/3 + 1) u |p|
    promised = 3 * LARGE_TRIANGLE + 1
    needs = (blend > promised * norm1).any(axis=1)
    assert not (needs & ~marked).any(), "unmarked triangles need the float64 blend"
    f = np.float32
    u32, v32 = w[:, 1].astype(f)[None, :, None], w[:, 2].astype(f)[None, :, None]
    p32 = (corners[:, None, 0] * ((f(1) - u32) - v32) + corners[:, None, 1] * u32) \
        + corners[:, None, 2] * v32
    p64 = np.einsum("wc,tck->twk", np.column_stack([1 - w[:, 1].astype(f) - w[:, 2].astype(f),
                                                     w[:, 1:].astype(f)]), c)
    off = np.abs(p32 - p64).sum(axis=2)
    assert (off[~marked] <= promised * u * np.abs(p64[~marked]).sum(axis=2)).all()
    assert needs.mean() > 0.2 and marked.mean() < 0.9  # the sampling finds both kinds
    small = size[:, 0, 0] < 2e-3
    assert not (marked & small & (distance[:, 0, 0] > 0.1)).any()


def test_normals_that_cancel_or_vanish_are_marked():
    """Where a triangle's vertex normals blend to zero somewhere (opposite normals at two
    corners: midway between them; one zero normal: at its corner; every normal zero), the
    kernel's normal falls back to the geometric one (surface.h), which the rule does not
    bound: such a triangle is marked even far from the light, while the same triangle with
    one normal at every corner is not."""
    light = np.array([0.3, -0.2, 0.5])
    corners = (light + np.array([[30.0, 0.0, 0.0], [30.0, 1.0, 0.0], [30.0, 0.0, 1.0]])
               ).astype(np.float32)
    up = np.array([1.0, 0.0, 0.0])
    cases = {"one normal": [up, up, up], "opposite": [up, -up, up],
             "all zero": [0 * up, 0 * up, 0 * up], "one zero": [up, 0 * up, up]}
    normals = np.array(list(cases.values()), np.float32)  # (4 triangles, 3 corners, 3)
    positions = np.tile(corners, (len(cases), 1))
    faces = np.arange(3 * len(cases)).reshape(-1, 3)
    marked = mark(native_shim(), positions, normals.reshape(-1, 3), faces,
                  [blind_light(light, 1)]) != 0
    assert dict(zip(cases, marked.tolist(), strict=True)) == {
        "one normal": False, "opposite": True, "all zero": True, "one zero": True}


SHAPES = (SceneObject(shape="sphere", shape_params={"radius": 1.0, "subdivisions": 3},
                      material="m", translate=(0.4, -0.3, 0.2)),
          SceneObject(shape="torus", shape_params={"major_radius": 1.5, "minor_radius": 0.4},
                      material="m", rotate=(20.0, 0.0, 35.0), translate=(3.0, 0.5, -1.0)),
          SceneObject(shape="box", shape_params={"extents": (1.0, 2.0, 0.5)}, material="m",
                      rotate=(10.0, 30.0, 0.0), translate=(-2.5, 0.0, 1.0)))


@pytest.mark.parametrize("band", [False, True], ids=["fast", "auto"])
def test_marks_hold_every_point_that_can_fire_on_shapes(band):
    """blind_spot_faces on a bind's own inputs (camera-relative, as the kernel reads them): a
    smooth sphere and torus and a flat box (tilted: no axis along a face's normal), with
    point and spot lights on a sphere's vertex, in a torus triangle, just off the box, near
    and far; every triangle on which a sampled point fires is marked for that light (with
    n.l's band in auto), on one thread or two, and a far light leaves most triangles clear
    (in auto, but for its terminators)."""
    base = plane_scene((), objects=SHAPES)
    g = build_geometry(base)
    world = g.positions.astype(np.float64) + np.asarray(g.eye)
    sphere = world[g.faces[g.face_object == 1][5, 0]]
    torus = world[g.faces[g.face_object == 2][7]].mean(axis=0)
    box = world[g.faces[g.face_object == 3][0]].mean(axis=0)
    far = np.array([-7.0, 20.0, 12.0])
    lights = (Light(kind="point", position=tuple(sphere), intensity=1.0),
              Light(kind="point", position=tuple(torus), intensity=1.0),
              Light(kind="spot", position=tuple(box + 1e-4), direction=(0.0, -1.0, 0.0),
                    intensity=1.0),
              Light(kind="point", position=(0.4, 1.0, 0.2), intensity=1.0),
              Light(kind="point", position=tuple(far), intensity=1.0))
    inputs = shading_inputs(plane_scene(lights, objects=SHAPES), g)
    marks = blind_spot_faces(inputs, band=band).faces[1:]
    corners = g.positions[g.faces].astype(np.float64)
    normals = g.normals[g.faces].astype(np.float64)
    for row, position in enumerate(inputs.lights.rows[:, L_POSITION:L_POSITION + 3]):
        marked = (marks & (1 << row)) != 0
        hits = fires(corners, normals, np.float32(position).astype(np.float64), WEIGHTS, band)
        assert not (hits & ~marked).any(), f"light {row}: unmarked triangles fire"
        if np.allclose(position + g.eye, far):
            # auto: the triangles along its terminators too (n.l's band, 0.111)
            assert marked.mean() < 0.2
        else:
            assert hits.any()  # the sampling finds the blind spot
    for threads in (1, 2):
        at = [blind_light(inputs.lights.rows[i, L_POSITION:L_POSITION + 3], 1 << i)
              for i in range(len(lights))]
        np.testing.assert_array_equal(mark(native_shim(), g.positions, g.normals, g.faces, at,
                                           threads, band=band), marks)


@settings(max_examples=20, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(height=st.one_of(st.sampled_from([0.0, 0.5, 1.0, 2.0, 5.0]),
                        st.floats(-7, 1).map(lambda e: 10.0 ** e)),
       along=st.floats(-2, 2), size=st.sampled_from([4.0, 12.0, 40.0]),
       tilt=st.sampled_from([(0.0, 0.0, 0.0), TILT]), kind=st.sampled_from(["point", "spot"]))
def test_random_flat_scenes(height, along, size, tilt, kind):
    """Lights from in the plane to far above it, over planes small and large (a large plane
    has hit points far from the eye, where D is larger, and corners far from its hit points),
    tilted or not: whether the rule leaves the test in or out, fast mode holds its bound and
    auto 1e-5."""
    point, normal = on_the_plane(tilt, along)
    position = tuple(point + height * normal)
    light = (Light(kind="point", position=position, intensity=3.0) if kind == "point" else
             Light(kind="spot", position=position, direction=tuple(-normal), inner_angle=20.0,
                   outer_angle=80.0, intensity=3.0))
    check(trace_scene(plane_scene((light,), tilt, size=size, pixels=24)))


@pytest.mark.parametrize("angle", [1e-5, 1e-3, -1e-7, 0.05])
def test_directional_light_grazing_a_tilted_plane(angle):
    """A directional light `angle` rad above (or, negative, below) a tilted plane's horizon,
    the only light: the diffuse image is faint everywhere, so the contract is relative at
    every pixel. Float32's n.l is off by a few u absolutely (u (3 kappa + 5), accuracy.py):
    at 1e-5, 3.2e-3 relatively in fast and auto before the test took n.l there in float64.
    At 0.05 rad the test still fires (below 0.111); every lane of the plane runs it."""
    _, normal = on_the_plane()
    tangent = np.cross(normal, [0.0, 0.0, 1.0])
    tangent /= np.linalg.norm(tangent)
    light = Light(kind="directional", direction=tuple(-tangent - np.tan(angle) * normal))
    traced = trace_scene(plane_scene((light,)))
    assert blind_spot_rows(traced.inputs) == (0,)
    check(traced)


def test_point_light_over_a_very_large_plane():
    """A point light 1 above a 200-wide plane (two triangles), shininess 5 (float32 in auto):
    the float32 blend of corners 100 units away rounds p by u times the corners, not u |p| as
    D and v assume (2.1e-5 off in fast and auto). The triangles are marked large, and auto
    rebuilds p from its float64 blend there: within 1e-5. Fast keeps the float32 blend: its
    bound grows by the ratio of that rounding to D's 4u |p|, (3 P / q + 1) / 4 (P the
    corners' largest |p_j|_1, q the plane's distance from the eye, at most any hit's
    |p|_1); without the growth it is 8.6e-6 here, which fast exceeds."""
    point, normal = on_the_plane((0.0, 0.0, 0.0), 0.0)
    light = Light(kind="point", position=tuple(point + normal), intensity=3.0)
    traced = trace_scene(plane_scene((light,), (0.0, 0.0, 0.0), size=200.0, pixels=24))
    assert blind_spot_faces(traced.inputs, large=True).large
    assert KernelConfig.for_inputs(traced.inputs, "auto").large_triangles
    assert not KernelConfig.for_inputs(traced.inputs, "fast").large_triangles
    check(traced, ("auto",))
    g = traced.geometry
    corners = g.positions[g.faces].astype(np.float64)
    largest = np.abs(corners).sum(axis=2).max()
    distance = abs(float(np.dot(corners[0, 0], normal)))
    grown = tolerance("fast", traced.inputs) * (3 * largest / distance + 1) / 4
    ref, fast = traced.shade("numpy"), traced.shade("opencl", "fast")
    errors = {name: contract_error(getattr(fast, name), getattr(ref, name),
                                   contract_floor(traced.inputs)) for name in LAYERS}
    for name, err in errors.items():
        assert err <= grown, f"fast {name}: error {err:.3g} > {grown:.3g}"
    assert max(errors.values()) > tolerance("fast", traced.inputs)  # the growth is needed
