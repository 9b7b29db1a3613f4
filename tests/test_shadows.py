"""Shadows against closed forms: which pixels of a floor a sphere or a cube shadows, derived by
hand from the pinhole and the shapes, independent of the tracer; no acne far from the origin
or under grazing light; and both shaders with the same visibility, within the contract.

The closed-form tests run on both paths (the `path` fixture): the shim's pc_trace_shadows and
shadows.py's NumPy code with embreex, which traces where the shim is unavailable; the two give
the same bits on the same hits.

The floor is the plane y = 0, the first object (its two triangles are primitives 0 and 1).
Each pixel's floor point comes from the camera's own formula (camera.py's docstring: the
direction forward + x right + y up through the pixel centre), intersected with y = 0 in
float64. A pixel is judged only where the camera sees the floor, and not within one pixel of
the shadow's boundary (where a neighbour's closed-form answer differs): there the pixel
centre's answer and the tessellated shape's may differ.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

import phongcast
from phongcast import Camera, Light, Material, Scene, SceneObject, embree, hits, shadows
from phongcast.accuracy import contract_error, contract_floor, tolerance
from phongcast.camera import CameraFrame
from phongcast.geometry import build_geometry, rotation_matrix
from phongcast.hits import Tracer, trace_primary
from phongcast.layers import Layers
from phongcast.opencl import KernelConfig
from phongcast.pipeline import opencl_shader, shadow_slots_of
from phongcast.tables import shading_inputs
from phongcast.visibility import Visibility

SIZE = 160  # image side, pixels


@pytest.fixture(params=["shim", "numpy"])
def path(request, monkeypatch) -> str:
    """Renders in the test trace their shadows in the shim, or with shadows.py's NumPy code
    and embreex (tracers built without the packet tracer, as where it is unavailable)."""
    if request.param == "numpy":
        monkeypatch.setattr(hits, "packet_tracer", lambda: None)
    else:
        assert embree.packet_tracer() is not None
    return request.param


def floor_points(camera: Camera, width: int, height: int) -> np.ndarray:
    """The point of y = 0 on each pixel's ray, (H, W, 3) world coordinates (NaN above the
    horizon)."""
    eye = np.asarray(camera.position, dtype=np.float64)
    forward = np.subtract(camera.look_at, eye)
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, camera.up)
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    t = math.tan(math.radians(camera.fov) / 2)
    x = (2 * (np.arange(width) + 0.5) / width - 1) * t * width / height
    y = (1 - 2 * (np.arange(height) + 0.5) / height) * t
    d = forward + x[None, :, None] * right + y[:, None, None] * up
    s = -eye[1] / d[..., 1]
    points = eye + s[..., None] * d
    return np.where((s > 0)[..., None], points, np.nan)


def judged(inside: np.ndarray) -> np.ndarray:
    """Pixels whose 8 neighbours have the same closed-form answer: not within one pixel of
    the boundary."""
    padded = np.pad(inside, 1, mode="edge")
    same = np.ones_like(inside)
    h, w = inside.shape
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            same &= padded[1 + dy:1 + dy + h, 1 + dx:1 + dx + w] == inside
    return same


def reaches(result, slot: int = 0) -> np.ndarray:
    """Whether the light of `slot` reaches each pixel, (H, W)."""
    word, bit = Visibility.word_bit(slot)
    bits = result.visibility.bits[word].reshape(result.hits.height, result.hits.width)
    return (bits & bit) != 0


def floor_seen(result) -> np.ndarray:
    prim = result.hits.prim.reshape(result.hits.height, result.hits.width)
    return (prim >= 0) & (prim < 2)


def check_shadow(result, inside: np.ndarray, slot: int = 0, least: int = 200) -> None:
    """The visibility of the light of `slot` on the floor is the closed form's, but within one
    pixel of its boundary; `least` shadowed pixels at least are judged (the test has teeth)."""
    mask = floor_seen(result) & judged(inside)
    got = reaches(result, slot)
    wrong = mask & (got == inside)  # reaching where the closed form shadows, or the reverse
    assert not wrong.any(), f"{wrong.sum()} pixels differ from the closed form, e.g. " \
                            f"{np.argwhere(wrong)[:5].tolist()}"
    assert (mask & inside).sum() >= least
    assert (mask & ~inside).sum() >= least


def floor_object(size: float = 12.0) -> SceneObject:
    return SceneObject(shape="plane", shape_params={"size": size}, material="floor")


MATERIALS = {"floor": Material(diffuse=(0.8, 0.8, 0.8), specular=0.3, shininess=20),
             "thing": Material(diffuse=(0.7, 0.3, 0.2), specular=0.5, shininess=40)}


def render(scene: Scene, **options):
    return phongcast.render(scene, layers=("beauty",), **options)


# ---- a sphere above the floor ----------------------------------------------------------------

RADIUS, CENTRE = 0.6, np.array([0.2, 1.4, -0.1])


def sphere_scene(light: Light, camera: Camera | None = None) -> Scene:
    return Scene(camera=camera or Camera(position=(0.5, 6.0, 4.0), look_at=(0.5, 0.0, 0.3),
                                         fov=50.0),
                 width=SIZE, height=SIZE, materials=MATERIALS, shadows=True,
                 objects=(floor_object(),
                          SceneObject(shape="sphere", material="thing", translate=tuple(CENTRE),
                                      shape_params={"radius": RADIUS, "subdivisions": 6})),
                 lights=(light,))


def test_sphere_under_a_directional_light_casts_its_projected_ellipse(path):
    d = np.array([0.5, -1.0, 0.3])
    d /= np.linalg.norm(d)  # the way the light travels
    result = render(sphere_scene(Light(kind="directional", direction=tuple(d))))
    # The shadow is the cylinder of radius r along d through the centre, cut by y = 0: an
    # ellipse centred where the centre projects along d, with semi-axes r across d and
    # r / |d_y| along d's direction in the floor.
    centre = CENTRE - CENTRE[1] / d[1] * d
    along = np.array([d[0], 0.0, d[2]]) / math.hypot(d[0], d[2])
    across = np.cross(along, [0.0, 1.0, 0.0])
    q = floor_points(result.scene.camera, SIZE, SIZE) - centre
    a, b = RADIUS, RADIUS / abs(d[1])
    inside = (q @ across / a) ** 2 + (q @ along / b) ** 2 < 1
    check_shadow(result, inside)


def test_sphere_under_a_point_light_casts_a_disc_of_similar_triangles(path):
    height = 4.0  # the light, straight above the sphere's centre
    light = (CENTRE[0], height, CENTRE[2])
    result = render(sphere_scene(Light(kind="point", position=light, intensity=16.0)))
    # The tangent cone from the light: sin(alpha) = r / (height - y_c); on the floor, at the
    # light's height below it, a disc of radius height tan(alpha).
    rise = height - CENTRE[1]
    shadow_radius = height * RADIUS / math.sqrt(rise**2 - RADIUS**2)
    q = floor_points(result.scene.camera, SIZE, SIZE)
    inside = np.hypot(q[..., 0] - CENTRE[0], q[..., 2] - CENTRE[2]) < shadow_radius
    check_shadow(result, inside)


# ---- a cube resting on the floor -------------------------------------------------------------

def test_cube_resting_on_the_floor_leaks_no_light_under_its_edges(path):
    """A low light from behind the cube throws its shadow towards the camera: the floor
    pixels right against the cube's near bottom edges are deep in the shadow, judged without
    the one-pixel margin (their neighbours across the edge see the cube, whose floor point
    lies under it, in the shadow too)."""
    yaw = 25.0  # degrees about y, so that no edge is aligned with the pixels
    d = np.array([0.2, -0.45, 1.0])
    d /= np.linalg.norm(d)
    scene = Scene(camera=Camera(position=(0.8, 3.2, 5.5), look_at=(0.0, 0.2, 0.8), fov=50.0),
                  width=SIZE, height=SIZE, materials=MATERIALS, shadows=True,
                  objects=(floor_object(),
                           SceneObject(shape="box", material="thing", rotate=(0.0, yaw, 0.0),
                                       translate=(0.0, 0.5, 0.0))),
                  lights=(Light(kind="directional", direction=tuple(d)),))
    result = render(scene)
    # A floor point is in the shadow when its ray towards the light, -d, meets the unit cube:
    # the slab test in the cube's frame (rotated by -yaw about y, centre at y = 0.5).
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    to_cube = np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])  # R_y(yaw) transposed
    q = (floor_points(scene.camera, SIZE, SIZE) - [0.0, 0.5, 0.0]) @ to_cube.T
    towards = to_cube @ -d
    with np.errstate(divide="ignore", invalid="ignore"):
        t0, t1 = (-0.5 - q) / towards, (0.5 - q) / towards
    near = np.minimum(t0, t1).max(axis=-1)
    far = np.maximum(t0, t1).min(axis=-1)
    inside = (far >= np.maximum(near, 0)) & np.isfinite(q).all(axis=-1)
    check_shadow(result, inside)
    # the floor pixels beside the cube's image, in its shadow: none may be lit
    cube = result.hits.prim.reshape(SIZE, SIZE) >= 2
    beside = np.zeros_like(cube)
    beside[1:] |= cube[:-1]
    beside[:-1] |= cube[1:]
    beside[:, 1:] |= cube[:, :-1]
    beside[:, :-1] |= cube[:, 1:]
    contact = beside & floor_seen(result) & inside
    assert contact.sum() >= 20
    assert not reaches(result)[contact].any()


# ---- no acne --------------------------------------------------------------------------------

def grazing_scene(distance: float) -> Scene:
    """A tilted floor alone, `distance` from the camera, under lights 1 and 0.05 degrees above
    it."""
    tilt = (4.0, 0.0, 7.0)
    scale = distance / 10
    normal = rotation_matrix(tilt) @ [0.0, 1.0, 0.0]
    tangent = np.cross(normal, [0.0, 0.0, 1.0])
    tangent /= np.linalg.norm(tangent)
    lights = tuple(Light(kind="directional", direction=tuple(
        -(math.sin(math.radians(e)) * normal + math.cos(math.radians(e)) * tangent)))
        for e in (1.0, 0.05))
    return Scene(camera=Camera(position=(0.0, 4.0 * scale, 9.0 * scale), look_at=(0, 0, 0),
                               fov=40.0),
                 width=SIZE, height=SIZE, materials=MATERIALS, shadows=True,
                 objects=(replace(floor_object(30.0 * scale), rotate=tilt),),
                 lights=lights)


@pytest.mark.parametrize("distance", [10.0, 1e5])
def test_no_acne_under_grazing_light_near_and_far_from_the_origin(path, distance):
    """Nothing can block the lights of grazing_scene, so every pixel the floor shows must be
    reached. (Float32 positions 1e5 from the eye are 0.008 apart: the origins' offset must
    scale with them.)"""
    result = render(grazing_scene(distance))
    seen = floor_seen(result)
    assert seen.sum() > SIZE * SIZE / 2
    assert result.visibility.pixels_traced() == seen.sum()  # both lights light every pixel
    for slot in (0, 1):
        acne = seen & ~reaches(result, slot)
        assert not acne.any(), f"light {slot}: {acne.sum()} pixels blocked by their own floor"


def test_without_the_offset_the_far_floor_has_acne(path, monkeypatch):
    """The test above has teeth: rays that start on the float32 hit point itself are blocked
    by their own triangle on many pixels of the far floor (both paths read the constants)."""
    for name in ("INT_SCALE", "FLOAT_SCALE", "TRIANGLE_SCALE"):
        monkeypatch.setattr(shadows, name, 0.0)
    with pytest.raises(AssertionError, match="blocked by their own floor"):
        test_no_acne_under_grazing_light_near_and_far_from_the_origin(path, 1e5)


# ---- the same visibility in both shaders ---------------------------------------------------

def mixed_scene(shadows: bool = True) -> Scene:
    """A sphere and a cube on a floor under one light of each kind, two of them casting."""
    return Scene(camera=Camera(position=(1.0, 4.0, 6.0), look_at=(0.0, 0.5, 0.0), fov=45.0),
                 width=96, height=72, materials=MATERIALS, shadows=shadows,
                 ambient=(0.05, 0.05, 0.05),
                 objects=(floor_object(),
                          SceneObject(shape="sphere", material="thing",
                                      translate=(-0.8, 0.7, 0.0),
                                      shape_params={"radius": 0.7, "subdivisions": 4}),
                          SceneObject(shape="box", material="thing", translate=(1.0, 0.5, 0.5))),
                 lights=(Light(kind="directional", direction=(0.4, -1.0, -0.3), intensity=0.8),
                         Light(kind="point", position=(2.0, 3.0, 2.0), intensity=12.0,
                               shadows=False),
                         Light(kind="spot", position=(-1.0, 4.0, 2.0), intensity=30.0,
                               direction=(0.3, -1.0, -0.5), outer_angle=40.0)))


@pytest.mark.parametrize("precision", ["fast", "accurate"])
def test_opencl_matches_the_reference_with_shadows(precision):
    layers = (*Layers.ALL, "shadow")
    want = phongcast.render(mixed_scene(), backend="numpy", layers=layers)
    got = phongcast.render(mixed_scene(), precision=precision, layers=layers)
    assert got.visibility.count == 2  # the point light says shadows = false
    np.testing.assert_array_equal(got.visibility.bits, want.visibility.bits)
    inputs = shading_inputs(want.scene, want.geometry)
    floor, tol = contract_floor(inputs), tolerance(precision, inputs)
    for name in ("beauty", *Layers.TERMS, "normal"):
        err = contract_error(getattr(got.layers, name), getattr(want.layers, name), floor)
        assert err <= tol, f"{precision} {name}: {err:.3g} over {tol:.3g}"
    np.testing.assert_array_equal(got.layers.shadow, want.layers.shadow)
    # the shadows are there: pixels the casting lights could light but do not reach
    assert (want.layers.shadow < 1).sum() > 100
    lit = phongcast.render(mixed_scene(shadows=False), backend="numpy")
    darker = lit.layers.diffuse.sum(axis=-1) > want.layers.diffuse.sum(axis=-1) + 1e-3
    assert darker.sum() > 100


def test_shadow_layer_is_the_fraction_of_casting_lights_that_reach():
    result = phongcast.render(mixed_scene(), backend="numpy", layers=("shadow",))
    vis, hit = result.visibility, result.hits.prim >= 0
    traced = [(vis.traced[0] >> s) & 1 for s in range(2)]
    reached = [traced[s] & (vis.bits[0] >> s) & 1 for s in range(2)]
    count = traced[0] + traced[1]
    want = np.where(count > 0, (reached[0] + reached[1]) / np.maximum(count, 1), 1.0)
    shadow = result.layers.shadow.reshape(-1)
    np.testing.assert_array_equal(shadow[hit], want[hit])
    assert (shadow[~hit] == 0).all()
    assert set(np.unique(shadow[hit])) == {0.0, 0.5, 1.0}


def test_rays_only_where_a_light_could_light_the_point():
    """The spot light's cone covers part of the floor: no ray outside it, nor on faces turned
    away from the directional light (the closed form: n.l <= 0 on the sphere's far side)."""
    result = phongcast.render(mixed_scene(), backend="numpy", layers=("normal", "diffuse"))
    vis = result.visibility
    directional, spot = ((vis.traced[0] >> s) & 1 for s in range(2))
    n = result.layers.normal.reshape(-1, 3)
    d = np.array([0.4, -1.0, -0.3]) / np.linalg.norm([0.4, -1.0, -0.3])
    hit = result.hits.prim >= 0
    n_dot_l = n @ -d
    assert not directional[hit & (n_dot_l < -1e-6)].any()
    assert directional[hit & (n_dot_l > 1e-6)].all()
    assert 0 < spot.sum() < hit.sum()
    assert vis.rays() == directional.sum() + spot.sum()


# ---- shadows off: the local model as before --------------------------------------------------

def test_shadows_off_by_default_trace_nothing_and_build_the_kernel_without_them():
    result = phongcast.render(replace(mixed_scene(), shadows=False))
    assert result.visibility is None
    assert "shadows" not in result.seconds and "shadow_rays" not in result.stats()
    options = KernelConfig((1, 1, 1), "fast").options()
    assert "-DSHADOWS=0" in options and not any("SHADOW_SLOT" in o for o in options)
    # every light says shadows = false: the same
    quiet = replace(mixed_scene(), lights=tuple(replace(light, shadows=False)
                                                for light in mixed_scene().lights))
    assert phongcast.render(quiet).visibility is None


@pytest.mark.parametrize("precision", ["fast", "accurate"])
def test_every_light_reaching_is_bit_identical_to_no_shadows(precision):
    """The SHADOWS kernel with every bit set computes exactly what the kernel without shadows
    computes, every layer to the bit."""
    result = phongcast.render(replace(mixed_scene(), shadows=False), precision=precision)
    inputs = shading_inputs(result.scene, result.geometry)
    shader = opencl_shader(None, precision)
    plain = shader.shade(result.hits, inputs)
    slots = shadow_slots_of(mixed_scene(), inputs)
    shadowed = shader.shade(result.hits, inputs,
                            visibility=Visibility.unblocked(slots, result.hits.pixels))
    for name in plain.names:  # the layers shaded by default
        np.testing.assert_array_equal(shadowed.planes[name], plain.planes[name], name)
    np.testing.assert_array_equal(plain.planes["beauty"], result.layers.planes["beauty"])


def test_relight_traces_the_new_lights_shadows():
    result = phongcast.render(mixed_scene(), backend="numpy")
    lights = (Light(kind="directional", direction=(-0.5, -1.0, 0.2)),)
    again = result.relight(lights)
    assert not again.traced and again.visibility.count == 1
    fresh = phongcast.render(mixed_scene().with_lights(lights), backend="numpy")
    np.testing.assert_array_equal(again.visibility.bits, fresh.visibility.bits)
    np.testing.assert_array_equal(again.layers.beauty, fresh.layers.beauty)


def test_render_options_turn_the_scene_default_on():
    scene = replace(mixed_scene(), shadows=False)
    result = phongcast.render(scene, shadows=True, backend="numpy", layers=("beauty",))
    assert result.scene.shadows and result.visibility.count == 2  # the point light: false
    with pytest.raises(phongcast.FieldError, match="shadows"):
        phongcast.RenderOptions(shadows="yes")


# ---- the pieces ----------------------------------------------------------------------------

def steps_towards(x: float, k: int, up: bool) -> np.float32:
    value = np.float32(x)
    for _ in range(k):
        value = np.nextafter(value, np.float32(np.inf if up else -np.inf))
    return value


def shim_offset(p: np.ndarray, n: np.ndarray, span: np.ndarray | None = None) -> np.ndarray:
    return embree.packet_tracer().offset_origins(shadows.shadow_rule(), p, n, span)


@pytest.mark.parametrize("offset", [shadows.offset_ray_origin, shim_offset],
                         ids=["numpy", "shim"])
def test_offset_moves_each_coordinate_its_share_of_256_ulps_towards_the_normal(offset):
    """Wachter and Binder: 256 n_i ulps (truncated) away from 0 or towards it as n_i says;
    below 1/32 a step of n_i / 65536 instead."""
    p = np.array([[1.0, -2.0, 1e-3], [-3e5, 7.5, -0.02]], np.float32)
    n = np.array([[0.6, 0.8, 0.0], [0.0, -0.6, 0.8]], np.float32)
    got = offset(p, n)
    want = [[steps_towards(1.0, 153, True), steps_towards(-2.0, 204, True), np.float32(1e-3)],
            [np.float32(-3e5), steps_towards(7.5, 153, False),
             np.float32(-0.02) + np.float32(0.8 / 65536)]]
    np.testing.assert_array_equal(got, np.array(want, np.float32))


def many_lights_scene() -> Scene:
    """mixed_scene under 34 shadow-casting directional lights."""
    lights = tuple(Light(kind="directional", intensity=0.05,
                         direction=(math.cos(a), -1.5, math.sin(a)))
                   for a in np.linspace(0, 2 * math.pi, 34, endpoint=False))
    return mixed_scene().with_lights(lights)


def test_more_than_32_casting_lights_take_a_second_word():
    """34 shadow-casting lights: slots 32 and 33 are bits 0 and 1 of each pixel's second
    word, in the reference and the kernel alike."""
    scene = many_lights_scene()
    want = phongcast.render(scene, backend="numpy", layers=("beauty", "diffuse"))
    got = phongcast.render(scene, precision="accurate", layers=("beauty", "diffuse"))
    assert want.visibility.bits.shape[0] == 2
    second = want.visibility.traced[1] & ~want.visibility.bits[1]  # traced and blocked
    assert (second & 1).sum() > 50 and (second & 2).sum() > 50
    inputs = shading_inputs(want.scene, want.geometry)
    for name in ("beauty", "diffuse"):
        err = contract_error(getattr(got.layers, name), getattr(want.layers, name),
                             contract_floor(inputs))
        assert err <= tolerance("accurate", inputs), name
    # and the blocked lights matter: the shadows darken what the local model lights
    local = phongcast.render(replace(scene, shadows=False), backend="numpy", layers=("beauty",))
    assert (local.layers.beauty[..., 0] > want.layers.beauty[..., 0] + 1e-3).sum() > 100


def test_two_sided_floor_seen_from_below(path):
    """The floor seen from below is lit as a front (its normal turned to the viewer): a light
    below reaches every pixel, the sphere above being on the floor's other side; a light above
    lights no pixel of it (n.l < 0 after the turn), so no ray is traced towards it."""
    scene = Scene(camera=Camera(position=(0.3, -5.0, 0.5), look_at=(0.0, 0.0, 0.0), fov=50.0,
                                up=(0.0, 0.0, -1.0)),
                  width=64, height=64, materials=MATERIALS, shadows=True,
                  objects=(floor_object(),
                           SceneObject(shape="sphere", material="thing", translate=(0, 1.0, 0),
                                       shape_params={"radius": 0.6, "subdivisions": 3})),
                  lights=(Light(kind="directional", direction=(0.2, 1.0, 0.1)),
                          Light(kind="directional", direction=(-0.2, -1.0, 0.1))))
    result = render(scene)
    seen = floor_seen(result)
    assert seen.all()  # the floor fills the view
    from_below, from_above = reaches(result, 0), result.visibility.traced[0] & 2
    assert from_below[seen].all()
    assert result.visibility.pixels_traced() == seen.sum()
    assert not from_above.any()


def big_floor_scene(size: float) -> Scene:
    """A tilted floor of two triangles `size` wide, the camera 1 unit above it, lit 0.05
    degrees above grazing."""
    tilt = (3.0, 13.0, 5.0)
    normal = rotation_matrix(tilt) @ [0.0, 1.0, 0.0]
    tangent = np.cross(normal, [0.0, 0.0, 1.0])
    tangent /= np.linalg.norm(tangent)
    e = math.radians(0.05)
    ahead = np.cross(normal, tangent)
    return Scene(camera=Camera(position=tuple(normal), look_at=tuple(3 * ahead), fov=60.0),
                 width=64, height=64, materials=MATERIALS, shadows=True,
                 objects=(replace(floor_object(size), rotate=tilt),),
                 lights=(Light(kind="directional", direction=tuple(
                     -(math.sin(e) * normal + math.cos(e) * tangent))),))


@pytest.mark.parametrize("size", [1e3, 1e4, 1e6])
def test_no_acne_on_triangles_far_larger_than_their_distance(path, size):
    """Embree's intersection rounds in proportion to the triangle's size: the origin's offset
    covers it (shadows.TRIANGLE_SCALE), where the hit position's magnitude, 1, would not."""
    result = render(big_floor_scene(size))
    seen = floor_seen(result)
    assert seen.sum() > 64 * 64 / 2
    assert not (seen & ~reaches(result)).any()


def test_without_the_triangle_term_large_triangles_have_acne(path, monkeypatch):
    monkeypatch.setattr(shadows, "TRIANGLE_SCALE", 0.0)
    result = render(big_floor_scene(1e4))
    assert (floor_seen(result) & ~reaches(result)).sum() > 100


def point_light_scene() -> Scene:
    """A floor, a wall with a point light in its plane, a sphere just above another."""
    wall = SceneObject(shape="plane", shape_params={"size": 12.0}, rotate=(90.0, 0.0, 0.0),
                       translate=(0.0, 0.0, -1.0), material="thing")  # normal +z, at z = -1
    beyond = SceneObject(shape="sphere", material="thing", translate=(0.0, 2.6, -0.2),
                         shape_params={"radius": 0.5, "subdivisions": 3})
    return Scene(camera=Camera(position=(0.0, 3.0, 5.0), look_at=(0.0, 0.5, 0.0), fov=60.0),
                 width=96, height=96, materials=MATERIALS, shadows=True,
                 objects=(floor_object(), wall, beyond),
                 lights=(Light(kind="point", position=(0.0, 2.0, -0.2), intensity=10.0),
                         Light(kind="point", position=(1.0, 1.0, -1.0), intensity=10.0)))


def test_rays_end_at_a_point_light(path):
    """A sphere just beyond a point light (above it) blocks nothing on the floor below, and a
    wall the light sits on blocks nothing in front of it: rays stop short of the light. The
    wall itself, the light in its plane (n.l = 0 but for the float32 rounding of its points:
    some get rays, along the wall), is not blocked either."""
    result = render(point_light_scene())
    seen = floor_seen(result)
    assert seen.sum() > 2000
    assert reaches(result, 0)[seen].all() and reaches(result, 1)[seen].all()
    assert result.visibility.pixels_traced() >= seen.sum()
    prim = result.hits.prim.reshape(96, 96)
    on_wall = (prim >= 2) & (prim < 4)
    assert on_wall.sum() > 500
    assert reaches(result, 1)[on_wall].all()


def test_the_shims_offset_is_shadows_offset_bit_for_bit():
    """Both paths' origins, triangle term included, on points of every magnitude and sign
    (below 1/32, where the step is absolute, and 0 and -0 among them) along random normals."""
    rng = np.random.default_rng(16)
    k = 4000
    magnitude = 10.0 ** rng.uniform(-6, 6, (k, 3))
    p = (magnitude * rng.choice([-1.0, 1.0], (k, 3))).astype(np.float32)
    p[:8] = [[0.0, -0.0, 1 / 32], [-1 / 32, 0.031, -0.0]] * 4
    n = rng.normal(size=(k, 3))
    n = (n / np.linalg.norm(n, axis=1)[:, None]).astype(np.float32)
    span = (10.0 ** rng.uniform(-4, 6, k)).astype(np.float32)
    for spans in (None, span):
        want = shadows.offset_ray_origin(p, n, spans)
        got = shim_offset(p, n, spans)
        np.testing.assert_array_equal(got.view(np.uint32), want.view(np.uint32))
    assert (shim_offset(p, n, span) != shim_offset(p, n)).sum() > k  # the term is there


def both_paths(scene: Scene, monkeypatch, threads: int = 2):
    """The visibility of the scene's primary hits (the shim's) traced by each path."""
    geometry = build_geometry(scene)
    frame = CameraFrame.from_camera(scene.camera, scene.width, scene.height)
    native = Tracer(geometry)
    assert native.native is not None
    primary = trace_primary(native, frame)
    inputs = shading_inputs(scene, geometry)
    slots = shadow_slots_of(scene, inputs)
    ours = shadows.trace_shadows(native, primary, inputs, slots, threads)
    with monkeypatch.context() as m:
        m.setattr(hits, "packet_tracer", lambda: None)
        loop = Tracer(geometry)
    assert loop.native is None
    return ours, shadows.trace_shadows(loop, primary, inputs, slots, threads)


@pytest.mark.parametrize("scene", ["mixed", "odd size", "point light in a wall", "34 lights",
                                   "far floor"])
def test_the_shim_and_numpy_trace_the_same_rays_and_bits(monkeypatch, scene):
    """The same rule: the same rays (`traced`) and the same answers (`bits`), on a scene of
    every light kind (and at a size no multiple of the shim's tiles, chunks and bands), one
    whose wall has n.l = 0 but for float32 rounding (where only the same arithmetic decides
    alike), two visibility words, and a floor 1e5 from the eye."""
    if scene == "mixed":
        chosen = mixed_scene()
    elif scene == "odd size":
        chosen = replace(mixed_scene(), width=133, height=23)
    elif scene == "point light in a wall":
        chosen = point_light_scene()
    elif scene == "34 lights":
        chosen = many_lights_scene()
    else:
        chosen = grazing_scene(1e5)
    ours, theirs = both_paths(chosen, monkeypatch)
    assert ours.rays() > 1000 and (ours.traced & ~ours.bits).any() == (scene != "far floor")
    np.testing.assert_array_equal(ours.traced, theirs.traced)
    np.testing.assert_array_equal(ours.bits, theirs.bits)


def test_one_thread_and_two_trace_the_same_shadows():
    """The shim's threads share the bands: each pixel traced once, by one of them."""
    scene = mixed_scene()
    geometry = build_geometry(scene)
    tracer = Tracer(geometry)
    assert tracer.native is not None
    primary = trace_primary(tracer, CameraFrame.from_camera(
        scene.camera, scene.width, scene.height))
    inputs = shading_inputs(scene, geometry)
    slots = shadow_slots_of(scene, inputs)
    one, two = (shadows.trace_shadows(tracer, primary, inputs, slots, threads)
                for threads in (1, 2))
    assert (one.traced & ~one.bits).any()  # some rays blocked
    np.testing.assert_array_equal(one.bits, two.bits)
    np.testing.assert_array_equal(one.traced, two.traced)
