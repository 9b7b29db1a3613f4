"""Antialiasing (docs/antialiasing.md): sample positions, coverage against the exact area
under a straight edge, constant colour under any sample count, consistent layers, the
accuracy contract per pixel, adaptive against uniform, tiles, relighting and the command line."""

from __future__ import annotations

import itertools
import json
import math
import subprocess

import numpy as np
import pytest

from conftest import PHONGCAST
from phongcast import (
    Camera,
    Light,
    Material,
    Mesh,
    RenderOptions,
    Scene,
    SceneObject,
    embree,
    hits,
    refine,
    render,
)
from phongcast.accuracy import contract_error, contract_floor, tolerance
from phongcast.budget import BYTES_PER_TRIANGLE
from phongcast.camera import CameraFrame
from phongcast.choices import square_root
from phongcast.errors import FieldError, SceneError
from phongcast.geometry import build_geometry
from phongcast.hits import Tracer, trace_primary
from phongcast.layers import Layers
from phongcast.pipeline import shade
from phongcast.reconstruct import BLACKMAN_HARRIS, RADIUS, Film, ShadedSamples, filter_weight
from phongcast.refine import CONTRAST, CONTRAST_FLOOR
from phongcast.samples import SamplePattern, jitter
from phongcast.tables import shading_inputs

SIZE = 48  # pixels a side of the edge scene
FOV = 60.0


# -- the edge of a large triangle, in pixel space ------------------------------------------

def pixel_to_world(points: np.ndarray) -> np.ndarray:
    """Pixel-space points (x right, y down, in pixels) to the plane z = -1 seen by a camera
    at the origin looking down -z: the image plane at distance 1, so the map is affine."""
    h = math.tan(math.radians(FOV) / 2)
    x = (2 * points[:, 0] / SIZE - 1) * h
    y = (1 - 2 * points[:, 1] / SIZE) * h
    return np.column_stack([x, y, -np.ones(len(points))])


def edge_scene(x0: float, y0: float, angle: float) -> Scene:
    """A triangle covering the half-plane left of the line through (x0, y0) at `angle`
    (degrees, pixel space), its other edges some 700 pixels away."""
    d = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    normal = np.array([-d[1], d[0]])
    c, far = np.array([x0, y0]), 1000.0
    corners = np.array([c - far * d, c + far * d, c + far * normal])
    mesh = Mesh(positions=pixel_to_world(corners), faces=np.array([[0, 1, 2]]))
    return Scene(camera=Camera(position=(0.0, 0.0, 0.0), look_at=(0.0, 0.0, -1.0), fov=FOV),
                 width=SIZE, height=SIZE, objects=(SceneObject(mesh=mesh),),
                 lights=(Light(kind="directional", direction=(0.0, 0.0, -1.0)),))


def clipped_area(square: np.ndarray, normal: np.ndarray, offset: float) -> float:
    """The area of the polygon `square` where normal . p >= offset (Sutherland-Hodgman
    against one line, then the shoelace formula)."""
    kept = []
    for a, b in zip(square, np.roll(square, -1, axis=0), strict=True):
        da, db = normal @ a - offset, normal @ b - offset
        if da >= 0:
            kept.append(a)
        if da * db < 0:
            kept.append(a + (b - a) * da / (da - db))
    if len(kept) < 3:
        return 0.0
    p = np.array(kept)
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], -1))
                           - np.dot(p[:, 1], np.roll(p[:, 0], -1))))


def exact_coverage(x0: float, y0: float, angle: float) -> np.ndarray:
    d = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    normal = np.array([-d[1], d[0]])
    offset = float(normal @ np.array([x0, y0]))
    area = np.empty((SIZE, SIZE))
    for py in range(SIZE):
        for px in range(SIZE):
            square = np.array([[px, py], [px + 1, py], [px + 1, py + 1], [px, py + 1]], float)
            area[py, px] = clipped_area(square, normal, offset)
    return area


EDGES = [(23.37, 24.61, 27.0), (24.2, 23.9, 71.5), (22.9, 25.3, 143.0)]


@pytest.mark.parametrize("edge", EDGES, ids=["27deg", "71.5deg", "143deg"])
def test_alpha_is_the_exact_covered_area_within_the_stratified_bound(edge):
    """k x k strata: a straight line crosses at most 2k - 1 of them, each off by at most its
    area 1/k^2, so |alpha - area| <= (2k - 1)/k^2 (about 2/k); and the mean error over the
    pixels the edge crosses falls as k grows."""
    scene, area = edge_scene(*edge), exact_coverage(*edge)
    crossed = (area > 0) & (area < 1)
    assert crossed.sum() > 40  # the edge runs across the image
    means = []
    for k in (1, 2, 4, 8):
        for sampling in ("uniform", "adaptive"):
            alpha = render(scene, samples=k * k, sampling=sampling,
                           layers=("beauty",)).layers.beauty[..., 3]
            error = np.abs(alpha - area)
            assert error.max() <= (2 * k - 1) / k**2 + 1e-5, (k, sampling, error.max())
            np.testing.assert_array_equal(alpha[area == 0], 0)  # no sample across the edge
            np.testing.assert_array_equal(alpha[area == 1], 1)
        means.append(error[crossed].mean())
    assert all(a > b for a, b in itertools.pairwise(means)), means
    assert means[-1] < 0.03, means


# -- a uniformly lit plane ------------------------------------------------------------------

M_D, M_A, S_A, LIT = (0.6, 0.3, 0.2), (0.2, 0.4, 0.5), (0.1, 0.1, 0.1), 0.8


def plane_scene(width: int = 40, height: int = 30) -> Scene:
    """A plane facing the camera filling the view, a directional light along the view axis:
    n.l = 1 everywhere, no specular; the colour is s_d m_d + s_a m_a at every point."""
    return Scene(
        camera=Camera(position=(0.0, 0.0, 3.0), fov=40.0), width=width, height=height,
        materials={"m": Material(diffuse=M_D, ambient=M_A)},
        objects=(SceneObject(shape="plane", shape_params={"size": 50.0}, material="m",
                             rotate=(90.0, 0.0, 0.0)),),
        lights=(Light(kind="directional", direction=(0.0, 0.0, -1.0), intensity=LIT),),
        ambient=S_A)


@pytest.mark.parametrize("backend", ["opencl", "numpy"])
@pytest.mark.parametrize("filter", ["box", "gaussian", "blackman-harris"])
def test_uniformly_lit_plane_has_the_same_colour_at_every_sample_count(backend, filter):
    want = LIT * np.array(M_D) + np.array(S_A) * np.array(M_A)
    for samples in (1, 4, 16):
        for sampling in ("uniform", "adaptive"):
            layers = render(plane_scene(), samples=samples, sampling=sampling, filter=filter,
                            backend=backend).layers
            np.testing.assert_allclose(layers.beauty[..., :3], np.broadcast_to(
                want, layers.beauty[..., :3].shape), rtol=2e-6, err_msg=f"{samples} {filter}")
            np.testing.assert_array_equal(layers.beauty[..., 3], 1)
            np.testing.assert_allclose(layers.normal, np.broadcast_to(
                [0, 0, 1], layers.normal.shape), atol=1e-6)


# -- scenes with edges ----------------------------------------------------------------------

def edges_scene(width: int = 64, height: int = 48) -> Scene:
    """A sphere and a thin box in front of a wall, a point and a spot light, a grey
    background: silhouettes, a shadow terminator, highlights."""
    return Scene(
        camera=Camera(position=(0.0, 0.0, 3.2), fov=50.0), width=width, height=height,
        materials={"ball": Material(diffuse=(0.7, 0.3, 0.2), specular=(0.5, 0.5, 0.5),
                                    shininess=20.0),
                   "wall": Material(diffuse=(0.4, 0.5, 0.5))},
        objects=(SceneObject(shape="sphere", material="ball",
                             shape_params={"radius": 0.8, "subdivisions": 3}),
                 SceneObject(shape="box", material="wall", shape_params={
                     "extents": (0.08, 2.0, 0.08)}, translate=(1.1, 0.0, 0.5),
                     rotate=(0.0, 0.0, 20.0)),
                 SceneObject(shape="plane", material="wall", shape_params={"size": 3.0},
                             rotate=(90.0, 0.0, 0.0), translate=(0.0, 0.0, -1.0))),
        lights=(Light(kind="point", position=(1.5, 2.0, 2.5), intensity=6.0),
                Light(kind="spot", position=(-2.0, 1.0, 3.0), direction=(2.0, -1.0, -3.0),
                      outer_angle=30.0, inner_angle=10.0, intensity=8.0)),
        ambient=(0.05, 0.05, 0.05), background=(0.2, 0.3, 0.4))


@pytest.fixture(scope="module")
def edges():
    return edges_scene()


@pytest.mark.parametrize("filter", ["box", "gaussian"])
@pytest.mark.parametrize("sampling", ["uniform", "adaptive"])
def test_terms_add_up_to_the_beauty_with_the_coverage(edges, filter, sampling):
    """With `transparent` (what a compositor reads) alpha is the coverage and the beauty RGB
    the four terms alone, premultiplied; with the scene's background colour, opaque, the
    background fills the uncovered share: beauty RGB = terms + (1 - coverage) background and
    alpha 1, at partly covered pixels too."""
    layers = render(edges, samples=16, sampling=sampling, filter=filter,
                    transparent=True).layers
    alpha = layers.beauty[..., 3:]
    assert ((alpha > 0.05) & (alpha < 0.95)).sum() > 20  # the test sees real edges
    terms = sum(getattr(layers, t) for t in Layers.TERMS)
    np.testing.assert_allclose(layers.beauty[..., :3], terms, rtol=1e-5, atol=1e-6)
    unit = np.linalg.norm(layers.normal, axis=-1)
    np.testing.assert_allclose(unit[alpha[..., 0] > 0], 1, atol=1e-5)  # renormalized
    np.testing.assert_array_equal(unit[alpha[..., 0] == 0], 0)
    opaque = render(edges, samples=16, sampling=sampling, filter=filter).layers
    np.testing.assert_array_equal(opaque.beauty[..., 3], 1)
    np.testing.assert_allclose(opaque.beauty[..., :3],
                               terms + (1 - alpha) * np.array(edges.background),
                               rtol=1e-5, atol=1e-6)


def test_depth_is_the_nearest_sample(edges):
    """At a silhouette the depth is the sphere's (the nearer surface), never a blend: it is
    one of the depths the pixel's own samples hit."""
    result = render(edges, samples=16, sampling="uniform")
    sampling = result.sampling
    t = np.concatenate([h.t for h in sampling.hits]).reshape(-1, 16)
    np.testing.assert_array_equal(result.layers.depth.reshape(-1), t.min(axis=1))


@pytest.mark.parametrize("filter", ["box", "blackman-harris"])
@pytest.mark.parametrize("precision", ["fast", "accurate"])
def test_opencl_matches_the_reference_per_pixel(edges, filter, precision):
    """The reference shades the same samples: the contract holds pixel by pixel."""
    options = dict(samples=9, sampling="uniform", filter=filter)
    got = render(edges, precision=precision, **options)
    want = render(edges, backend="numpy", **options)
    inputs = shading_inputs(edges, got.geometry)
    tol, floor = tolerance(precision, inputs), contract_floor(inputs)
    for name in Layers.DEFAULT:
        a, b = getattr(got.layers, name), getattr(want.layers, name)
        assert contract_error(a, b, floor) <= tol, name
    np.testing.assert_array_equal(got.layers.depth, want.layers.depth)


def test_adaptive_agrees_with_uniform_within_the_documented_bound(edges):
    """Refined pixels have the uniform render's very samples: equal. An unrefined pixel's 3x3
    neighbourhood showed no discontinuity: its value is within CONTRAST c + CONTRAST_FLOOR of
    the uniform one, c the largest of its neighbourhood, channel by channel, and its coverage
    is the uniform one's (nothing in the scene is thinner than two pixels)."""
    adaptive = render(edges, samples=16)
    uniform = render(edges, samples=16, sampling="uniform")
    refined = np.zeros(edges.width * edges.height, bool)
    refined[adaptive.sampling.refined] = True
    refined = refined.reshape(edges.height, edges.width)
    assert 0.05 < refined.mean() < 0.6, refined.mean()
    a, u = adaptive.layers.beauty, uniform.layers.beauty
    np.testing.assert_array_equal(a[refined], u[refined])
    rgb = np.pad(a[..., :3], ((1, 1), (1, 1), (0, 0)), mode="edge")
    c = np.max([rgb[1 + dy:1 + dy + edges.height, 1 + dx:1 + dx + edges.width]
                for dy in (-1, 0, 1) for dx in (-1, 0, 1)], axis=0)
    bound = CONTRAST * c + CONTRAST_FLOOR
    off = np.abs(a[..., :3] - u[..., :3])
    assert (off[~refined] <= bound[~refined] + 1e-6).all(), (off - bound).max()
    np.testing.assert_array_equal(a[~refined][:, 3], u[~refined][:, 3])
    assert adaptive.sampling.samples_traced < 0.6 * uniform.sampling.samples_traced


def test_adaptive_refines_an_edge_the_contrast_alone_shows(edges):
    """The first pass's pixel at the edge of a different object is refined; the middle of
    the wall, far from everything, is not."""
    adaptive = render(edges, samples=4)
    refined = set(adaptive.sampling.refined.tolist())
    hits = adaptive.hits
    ids = adaptive.geometry.face_object[np.maximum(hits.prim, 0)]
    w = edges.width
    border = [p for p in range(w, hits.pixels - w) if p % w and ids[p] != ids[p + 1]]
    assert border and all(p in refined and p + 1 in refined for p in border)
    assert (w * 2 + 2) not in refined  # the wall's top-left corner region: flat, dim


@pytest.mark.parametrize("threads", [1, 2, 3])
def test_native_and_numpy_refine_the_same_pixels(threads):
    """refine.c and the NumPy bands make the same float32 tests in the same order: the same
    pixels, whatever the bands of rows (one a thread; NumPy's of BAND_ROWS) and the beauty's
    precision (float32 from OpenCL, float64 from the reference)."""
    scene = edges_scene(97, 150)  # taller than a NumPy band, and a band a thread
    first = render(scene)
    packets = embree.packet_tracer()
    assert packets is not None
    beauty = first.layers.planes["beauty"]
    want = refine._numpy(first.hits, beauty, refine.surface_ids(first.geometry),
                         refine.face_normals(first.geometry))
    assert 0.05 < want.mean() < 0.6
    for planes in (beauty, beauty.astype(np.float64)):
        got = refine.discontinuities(first.hits, planes, first.geometry, packets, threads)
        np.testing.assert_array_equal(got, np.flatnonzero(want))


@pytest.mark.parametrize(("width", "height"), [(1, 40), (40, 1), (3, 2), (1, 1)])
def test_native_and_numpy_refine_the_same_pixels_of_narrow_images(width, height):
    """The image's borders in refine.c: a column, a row, a single pixel, more threads than
    rows."""
    first = render(edges_scene(width, height))
    beauty = first.layers.planes["beauty"]
    want = refine.discontinuities(first.hits, beauty, first.geometry)
    packets = embree.packet_tracer()
    assert packets is not None  # else both sides would be NumPy's
    for threads in (1, 2):
        np.testing.assert_array_equal(refine.discontinuities(
            first.hits, beauty, first.geometry, packets, threads), want)


def test_face_normals_are_the_same_in_c_and_numpy(edges):
    """Bit for bit, unit, the planar normal of float64 arithmetic, and (0, 0, 1) for a miss
    after the last triangle."""
    geometry = build_geometry(edges)
    packets = embree.packet_tracer()
    assert packets is not None  # else both sides would be NumPy's
    native = refine.face_normals(geometry, packets)
    numpy = refine.face_normals(geometry)
    np.testing.assert_array_equal(native.view(np.uint32), numpy.view(np.uint32))
    p = geometry.positions[geometry.faces].astype(np.float64)
    n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    np.testing.assert_allclose(native[:, :-1].T, n / np.linalg.norm(n, axis=1)[:, None],
                               atol=2e-6)
    np.testing.assert_array_equal(native[:, -1], [0, 0, 1])


def test_an_adaptive_render_is_the_same_without_native_code(edges, monkeypatch):
    """Native (the shim's sample rays, refine.c) or not (NumPy's positions through embreex's
    loop, NumPy's test): the same refined pixels and the same image bit for bit. (The two
    tracers may take the other triangle of an edge two triangles share, 18 of the 3,072
    first samples here on the wall's diagonal, at the same t: fast's float32 blend rounds
    that point the same from either; auto's float64 blend on large triangles may not.)"""
    native = render(edges, samples=16)
    assert native.sampling.tracer.native is not None
    monkeypatch.setattr(hits, "packet_tracer", lambda: None)
    loop = render(edges, samples=16)
    assert loop.sampling.tracer.native is None
    np.testing.assert_array_equal(native.sampling.refined, loop.sampling.refined)
    for name in Layers.DEFAULT:
        np.testing.assert_array_equal(getattr(native.layers, name), getattr(loop.layers, name))


def geometry_bytes(scene) -> int:
    """What the scene's geometry takes of the memory budget before any sample (budget.py)."""
    return build_geometry(scene).triangle_count * BYTES_PER_TRIANGLE


def test_supersampled_renders_are_reproducible_and_tiles_do_not_change_them(edges):
    """Sample positions are a function of (pixel, sample): a budget that forces many tiles
    (and keeps no hits) gives the same image bit for bit."""
    whole = render(edges, samples=16)
    assert len(whole.sampling.tiles) == 1 and whole.sampling.hits is not None
    needs = edges.width * edges.height * RenderOptions().bytes_per_pixel + geometry_bytes(edges)
    tiled = render(edges, samples=16, memory_budget=needs + 300 * RenderOptions().sample_bytes)
    assert len(tiled.sampling.tiles) > 3 and tiled.sampling.hits is None
    again = render(edges, samples=16)
    for name in Layers.DEFAULT:
        np.testing.assert_array_equal(getattr(tiled.layers, name), getattr(whole.layers, name))
        np.testing.assert_array_equal(getattr(again.layers, name), getattr(whole.layers, name))


def test_one_sample_is_the_render_without_sampling(edges):
    """samples=1, box: the pixel-centre render exactly, with no sampling stage."""
    result = render(edges)
    assert result.sampling is None and "samples" not in result.stats()
    frame = CameraFrame.from_camera(edges.camera, edges.width, edges.height)
    hits = trace_primary(Tracer(result.geometry), frame)
    layers, _ = shade(hits, shading_inputs(edges, result.geometry))
    for name in Layers.DEFAULT:
        np.testing.assert_array_equal(getattr(result.layers, name), getattr(layers, name))
    np.testing.assert_array_equal(render(edges, samples=1).layers.beauty, layers.beauty)


@pytest.mark.parametrize("sampling", ["uniform", "adaptive"])
@pytest.mark.parametrize("budget", ["kept", "traced again"])
def test_relight_shades_the_same_samples(edges, sampling, budget):
    """Relit with other lights: the same as rendering those lights, on the render's samples
    (uniform: every pixel; adaptive: the pixels the first render refined)."""
    needs = edges.width * edges.height * RenderOptions().bytes_per_pixel + geometry_bytes(edges)
    memory = {"memory_budget": needs + 500 * RenderOptions().sample_bytes} \
        if budget == "traced again" else {}
    first = render(edges, samples=9, sampling=sampling, **memory)
    assert (first.sampling.hits is None) == (budget == "traced again")
    lights = (Light(kind="directional", direction=(1.0, -1.0, -1.0), color=(1.0, 0.5, 0.2)),)
    relit = first.relight(lights)
    fresh = render(edges.with_lights(lights), samples=9, sampling="uniform")
    assert relit.traced is False and relit.stats()["samples_traced"] > 0
    if sampling == "uniform":
        for name in Layers.DEFAULT:
            np.testing.assert_array_equal(getattr(relit.layers, name),
                                          getattr(fresh.layers, name))
    else:
        on = first.sampling.refined
        np.testing.assert_array_equal(relit.layers.flat("beauty")[:, on],
                                      fresh.layers.flat("beauty")[:, on])


# -- the pieces -----------------------------------------------------------------------------

def test_sample_positions_lie_in_their_strata_and_do_not_depend_on_the_batch():
    pattern, width = SamplePattern(4), 7
    pixels = np.array([0, 3, 8, 40])
    x, y = pattern.positions(pixels, width)
    j = np.tile(np.arange(16), len(pixels))
    px, py = np.repeat(pixels % width, 16), np.repeat(pixels // width, 16)
    sx, sy = (x - px) * 4, (y - py) * 4
    np.testing.assert_array_equal(np.floor(sx), j % 4)
    np.testing.assert_array_equal(np.floor(sy), j // 4)
    alone_x, alone_y = pattern.positions(pixels[2:3], width)
    np.testing.assert_array_equal(alone_x, x[32:48])
    np.testing.assert_array_equal(alone_y, y[32:48])
    assert SamplePattern(1).positions(pixels, width)[0][1] == 3.5  # the centre
    u, v = jitter(np.arange(100000), np.zeros(100000, np.int64))
    assert abs(u.mean() - 0.5) < 0.01 and abs(v.mean() - 0.5) < 0.01
    assert abs(np.corrcoef(u, v)[0, 1]) < 0.02


def test_filter_weights():
    x = np.array([0.0, 0.5, 1.0, RADIUS, 2.0])
    g = filter_weight("gaussian", x)
    np.testing.assert_allclose(g[:3], np.exp(-x[:3] ** 2 / 0.5) - math.exp(-RADIUS**2 / 0.5))
    assert g[3] == 0 and g[4] == 0
    b = filter_weight("blackman-harris", x)
    assert b[0] == pytest.approx(sum(BLACKMAN_HARRIS)) and b[0] == pytest.approx(1.0)
    assert b[4] == 0 and 0 < filter_weight("blackman-harris", np.array([1.49]))[0] < 1e-3
    assert list(b[:3]) == sorted(b[:3], reverse=True)


def test_sample_counts():
    assert [square_root(n) for n in (1, 4, 9, 16, 256, 2, 8, 15, 0)] == [
        1, 2, 3, 4, 16, None, None, None, None]
    for bad in (2, 0, 15, 2048, 4.0):
        with pytest.raises(FieldError, match="samples"):
            RenderOptions(samples=bad)
    with pytest.raises(FieldError, match="filter"):
        RenderOptions(filter="tent")
    with pytest.raises(FieldError, match="sampling"):
        RenderOptions(sampling="random")


def test_command_line(tmp_path, scene_file):
    scene = scene_file("""
        [camera]
        position = [0, 0, 3]
        fov = 40
        [image]
        width = 32
        height = 24
        [[objects]]
        shape = "sphere"
        radius = 0.8
        [[lights]]
        type = "directional"
        direction = [0, 0, -1]
        """)
    out = tmp_path / "out.exr"
    bad = subprocess.run([PHONGCAST, "render", scene, "-o", out, "--samples", "8"],
                         capture_output=True, text=True)
    assert bad.returncode == 2 and not out.exists()
    assert bad.stderr.count("\n") == 1 and "perfect square" in bad.stderr
    ok = subprocess.run([PHONGCAST, "render", scene, "-o", out, "--samples", "16", "--stats",
                         "--filter", "gaussian", "--quiet"], capture_output=True, text=True)
    assert ok.returncode == 0, ok.stderr
    stats = json.loads(ok.stdout)
    info = subprocess.run([PHONGCAST, "info", out], capture_output=True, text=True, check=True)
    assert "samples: 16" in info.stdout and "filter: gaussian" in info.stdout
    assert stats["samples"] == 16 and stats["sampling"] == "adaptive"
    assert 0 < stats["refined"] < 1
    assert stats["samples_traced"] == 32 * 24 + round(stats["refined"] * 32 * 24) * 16


@pytest.mark.parametrize("filter", ["gaussian", "blackman-harris"])
def test_centre_samples_are_filtered_as_any_samples(filter):
    """The wide filters' shortcut for the first pass's centre samples (a separable
    convolution) gives what the general splat of each sample does."""
    rng = np.random.default_rng(3)
    width, height = 13, 70  # more rows than a band of the convolution
    keep = rng.random(width * height) < 0.7
    pixels = np.flatnonzero(keep)
    image = Layers({name: rng.random((Layers.CHANNELS[name], height, width))
                    for name in Layers.DEFAULT})
    t = image.flat("depth")[0]
    samples = Layers({name: image.flat(name)[:, None, pixels] for name in Layers.DEFAULT})
    films = [Film(width, height, Layers.DEFAULT, filter, np.float64) for _ in range(2)]
    films[0].add_centres(image, t, keep)
    films[1].add(ShadedSamples(pixels, 1, pixels % width + 0.5, pixels // width + 0.5,
                               t[pixels], samples))
    a, b = (film.finish() for film in films)
    for name in Layers.DEFAULT:
        np.testing.assert_allclose(a.planes[name], b.planes[name], rtol=1e-12, err_msg=name)


def test_a_budget_too_small_for_the_samples_is_refused_before_tracing(edges):
    """The image fits, but not 16 pixels' samples beside it: refused like any render over
    the budget, naming the scene's image."""
    options = RenderOptions(samples=1024)
    fits = edges.width * edges.height * options.bytes_per_pixel + geometry_bytes(edges)
    with pytest.raises(SceneError, match="memory budget"):
        render(edges, options, memory_budget=fits + 1024 * options.sample_bytes)
    render(edges, samples=4, memory_budget=fits + 16 * 4 * RenderOptions(
        samples=4).sample_bytes)  # and just enough is enough


def test_shadows_with_samples_are_refused_before_tracing(edges):
    """Supersampled renders do not trace shadows yet: asked together, one error naming the
    scene's shadows, not an image without them."""
    with pytest.raises(SceneError, match="shadows: are not traced for supersampled renders"):
        render(edges, samples=4, shadows=True)


def test_a_uniform_render_writes_its_camera_like_any_other(edges, tmp_path):
    """Uniform sampling has no one-sample first pass (no hit buffer of pixel centres): its EXR
    still carries the camera of the scene at its size, the same matrices as a one-sample
    render's."""
    import OpenEXR

    headers = []
    for name, settings in (("u", {"samples": 4, "sampling": "uniform"}), ("one", {})):
        result = render(edges, **settings)
        result.write(tmp_path / f"{name}.exr")
        with OpenEXR.File(str(tmp_path / f"{name}.exr"), header_only=True) as exr:
            header = exr.header()
            headers.append({key: np.array(header[key]) for key in ("worldToCamera",
                                                                   "worldToNDC")})
    for key in ("worldToCamera", "worldToNDC"):
        np.testing.assert_array_equal(headers[0][key], headers[1][key])
