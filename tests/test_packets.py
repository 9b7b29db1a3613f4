"""The native packet tracer (phongcast.embree) against embreex's own loop: the same rays bit for
bit, the same hits, and the fallback to embreex with one warning whenever it cannot be had or
disagrees."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from conftest import trace_scene
from phongcast import embree, hits, load_scene
from phongcast.camera import CameraFrame
from phongcast.geometry import build_geometry
from phongcast.hits import Tracer, trace_pixel_samples, trace_primary, trace_samples
from phongcast.model import Camera
from phongcast.samples import SEED, SamplePattern

SPHERE = """
    [image]
    width = {width}
    height = {height}
    [camera]
    position = [0.3, 0.4, 3.5]
    [[objects]]
    shape = "sphere"
    subdivisions = 4
    rotate = [10, 20, 30]
"""
# A grid of 2 x 128 x 128 triangles seen obliquely: many rays pass through shared edges and
# vertices, where only the robust flag keeps them from slipping between two triangles
GRID = """
    [image]
    width = 203
    height = 117
    [camera]
    position = [0.2, 2.0, 3.0]
    look_at = [0, 0, 0]
    [[objects]]
    mesh = "grid.obj"
"""
MIXED = """
    [image]
    width = 161
    height = 90
    [camera]
    position = [1.5, 1.2, 6.0]
    look_at = [0, 0.3, 0]
    fov = 50
    [[objects]]
    shape = "torus"
    major_radius = 1.2
    minor_radius = 0.4
    rotate = [70, 0, 0]
    [[objects]]
    shape = "box"
    extents = [1, 2, 1]
    translate = [1.5, 0, -1]
    [[objects]]
    shape = "plane"
    size = 10
    translate = [0, -1, 0]
"""


def grid_obj(path, cells: int = 128) -> None:
    k = np.arange(cells + 1) / cells * 4 - 2
    x, z = np.meshgrid(k, k)
    lines = [f"v {a:.9g} 0 {b:.9g}" for a, b in zip(x.ravel(), z.ravel(), strict=True)]
    row = cells + 1
    for j in range(cells):
        for i in range(cells):
            a = j * row + i + 1
            lines += [f"f {a} {a + row} {a + 1}", f"f {a + 1} {a + row} {a + row + 1}"]
    path.write_text("\n".join(lines) + "\n")


@pytest.fixture
def without_packets(monkeypatch):
    """Tracers built in the test use embreex's loop, as where the shim is unavailable."""
    monkeypatch.setattr(hits, "packet_tracer", lambda: None)


@pytest.fixture
def fresh_load(monkeypatch):
    """embree.packet_tracer() tries again in this test (and again after it)."""
    monkeypatch.setattr(embree, "_loaded", False)


def scene_geometry(scene_file, text: str):
    scene = load_scene(scene_file(text))
    geometry = build_geometry(scene)
    return geometry, CameraFrame.from_camera(scene.camera or geometry.camera, scene.width,
                                             scene.height)


def test_the_packet_tracer_loads_and_passes_its_self_check():
    """This project's install builds the shim (setup.py); without it the tests below would
    compare embreex with itself."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", embree.PacketWarning)
        tracer = embree.packet_tracer()
    assert tracer is not None
    assert 40000 <= tracer.embree.version < 50000
    assert 12 < embree.probe_hit_layout(tracer.embree) <= embree.PACKET_WORDS


@pytest.mark.parametrize(("width", "height"), [(40, 25), (37, 23), (1, 1), (130, 3)])
def test_the_shims_rays_are_camera_frame_directions_bit_for_bit(width, height):
    """Tile and band edges included: widths and heights that are no multiple of 4 or of the
    band."""
    tracer = embree.packet_tracer()
    for position, look_at, up, fov in [((0, 0, 0), (0, 0, 1), (0, 1, 0), 50.0),
                                       ((1, 2, 3), (-0.3, 0.1, 0.7), (0.2, 1, 0), 37.5),
                                       ((0, 5, 0), (0, 0, 0), (0, 0, -1), 120.0)]:
        frame = CameraFrame.from_camera(Camera(position=position, look_at=look_at, up=up,
                                               fov=fov), width, height)
        ours = tracer.directions(frame)
        assert np.array_equal(ours.view(np.uint32),
                              frame.directions(0, height).view(np.uint32))


def compare_hits(ours, theirs, faces: np.ndarray) -> None:
    """The issue's bar: the same prim id on >= 99.99% of the pixels that are not exact ties
    (two triangles sharing a vertex, at the same t), the same hit or miss everywhere, t
    within 1e-6 relative."""
    assert ours.width == theirs.width and ours.height == theirs.height
    assert np.array_equal(ours.prim >= 0, theirs.prim >= 0)
    differ = np.flatnonzero(ours.prim != theirs.prim)
    ties = [i for i in differ if ours.t[i] == theirs.t[i]
            and set(faces[ours.prim[i]]) & set(faces[theirs.prim[i]])]
    assert len(differ) - len(ties) <= 1e-4 * ours.pixels
    hit = theirs.prim >= 0
    assert hit.mean() > 0.2  # the scene is seen
    assert np.all(np.abs(ours.t[hit] - theirs.t[hit]) <= 1e-6 * theirs.t[hit])
    assert np.all(np.isinf(ours.t[~hit]))
    same = hit & (ours.prim == theirs.prim)
    for a, b in ((ours.u, theirs.u), (ours.v, theirs.v)):
        assert np.all(np.abs(a[same] - b[same]) <= 1e-6)


@pytest.mark.parametrize("text", [SPHERE.format(width=97, height=61), GRID, MIXED],
                         ids=["sphere", "grid", "mixed"])
def test_native_hits_equal_embreex_hits(scene_file, monkeypatch, text):
    if "grid.obj" in text:
        grid_obj(scene_file("", "grid.obj"))
    geometry, frame = scene_geometry(scene_file, text)
    native = Tracer(geometry)
    assert native.native is not None
    ours = trace_primary(native, frame, threads=2)
    monkeypatch.setattr(hits, "packet_tracer", lambda: None)
    loop = Tracer(geometry)
    assert loop.native is None
    compare_hits(ours, trace_primary(loop, frame, threads=2), geometry.faces)


def test_one_thread_and_two_trace_the_same_hits(scene_file):
    geometry, frame = scene_geometry(scene_file, MIXED)
    tracer = Tracer(geometry)
    a, b = trace_primary(tracer, frame, threads=1), trace_primary(tracer, frame, threads=2)
    for name in ("t", "prim", "u", "v"):
        assert np.array_equal(getattr(a, name), getattr(b, name))


def test_a_masked_trace_traces_just_the_masked_pixels(scene_file):
    """The primary rays of the pixels whose mask word has one of the bits (bench/shadows.py's
    primary trace of a light's shadowed pixels): those pixels' hits are the whole trace's
    (which test_native_hits_equal_embreex_hits holds to embreex's), the others untouched,
    whole packets of them among them (the top left quarter has no bit)."""
    geometry, frame = scene_geometry(scene_file, MIXED)
    tracer = Tracer(geometry)
    whole = trace_primary(tracer, frame, threads=1)
    rows, columns = np.divmod(np.arange(frame.width * frame.height), frame.width)
    words = np.where((rows + columns) % 3 == 0, 4, 1).astype(np.uint32)
    words[(rows < frame.height // 2) & (columns < frame.width // 2)] = 8
    masked = hits.HitBuffer.empty(frame.width, frame.height)
    masked.prim[:] = -7  # not what a trace writes
    out = (masked.t, masked.prim, masked.u, masked.v)
    tracer.packets.trace(tracer.native, frame, out, 2, mask=(words, 4 | 2))
    chosen = words == 4
    assert 0.2 < chosen.mean() < 0.4
    for name in ("t", "prim", "u", "v"):
        a, b = getattr(masked, name), getattr(whole, name)
        assert np.array_equal(a[chosen].view(np.uint32), b[chosen].view(np.uint32))
    assert np.all(masked.prim[~chosen] == -7) and np.all(np.isinf(masked.t[~chosen]))
    for bad in (words.astype(np.int64), words[:-1], words.reshape(frame.height, -1)):
        with pytest.raises(ValueError, match="mask"):  # the shim would read past them
            tracer.packets.trace(tracer.native, frame, out, 1, mask=(bad, 4))


def test_native_occlusion_equals_embreex_and_builds_no_embreex_scene(scene_file):
    """Rays between random pairs of points in the scene's box (through the torus, the box,
    the floor, or nothing), some ending short of the first thing on their way."""
    geometry, _ = scene_geometry(scene_file, MIXED)
    tracer = Tracer(geometry)
    rng = np.random.default_rng(5)
    low, high = geometry.positions.min(axis=0), geometry.positions.max(axis=0)
    a, b = (rng.uniform(low, high, (20011, 3)).astype(np.float32) for _ in range(2))
    length = np.linalg.norm(b - a, axis=1)
    directions = ((b - a) / length[:, None]).astype(np.float32)
    tfar = np.where(np.arange(len(a)) % 7 == 0, np.inf, length).astype(np.float32)
    ours = tracer.occluded(a, directions, tfar)
    assert tracer._embree is None  # a render with shadows builds one BVH
    theirs = tracer.embree.run(a, directions, dists=tfar, query="OCCLUDED") >= 0
    assert 0.1 < theirs.mean() < 0.9
    assert np.array_equal(ours, theirs)


def test_no_triangles_trace_misses_without_native_code(scene_file):
    traced = trace_scene(scene_file("""
        [image]
        width = 8
        height = 4
        [camera]
        position = [0, 0, 3]
    """))
    assert np.all(traced.hits.prim == -1) and np.all(np.isinf(traced.hits.t))


def fallback_warning() -> str:
    with pytest.warns(embree.PacketWarning) as caught:
        assert embree.packet_tracer() is None
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "\n" not in message and "embreex" in message
    return message


def test_a_missing_shim_falls_back_to_embreex_with_one_warning(fresh_load, monkeypatch,
                                                               scene_file):
    def missing():
        raise embree.NativeUnavailable("_embree_packets was not built at install time")

    monkeypatch.setattr(embree, "find_shim", missing)
    assert "not built" in fallback_warning()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # once a process: no second warning
        assert embree.packet_tracer() is None
        geometry, frame = scene_geometry(scene_file, SPHERE.format(width=32, height=24))
        tracer = Tracer(geometry)
    assert tracer.native is None and tracer.embree is not None
    hit = trace_primary(tracer, frame).prim >= 0
    assert 0.2 < hit.mean() < 1


def test_occlusion_that_differs_from_embreex_falls_back(fresh_load, monkeypatch):
    occluded = embree.PacketTracer.occluded

    def one_wrong(self, scene, origins, directions, tfar):
        blocked = occluded(self, scene, origins, directions, tfar)
        blocked[500] = not blocked[500]
        return blocked

    monkeypatch.setattr(embree.PacketTracer, "occluded", one_wrong)
    assert "occlusion rays differ" in fallback_warning()


def test_rays_that_differ_by_one_bit_fall_back(fresh_load, monkeypatch):
    directions = embree.PacketTracer.directions

    def one_bit_off(self, frame):
        d = directions(self, frame)
        d.view(np.uint32)[7, 1] ^= 1
        return d

    monkeypatch.setattr(embree.PacketTracer, "directions", one_bit_off)
    assert "rays differ" in fallback_warning()


@pytest.mark.parametrize("field", [1, 0])
def test_hits_that_differ_from_embreex_fall_back(fresh_load, monkeypatch, field):
    """A wrong prim id on three rays, or a t off by 1e-5 on one."""
    trace = embree.PacketTracer.trace

    def wrong(self, scene, frame, out, threads):
        trace(self, scene, frame, out, threads)
        hit = np.flatnonzero(out[1] >= 0)
        if field == 1:
            out[1][hit[:3]] = (out[1][hit[:3]] + 7) % 320
        else:
            out[0][hit[100]] *= 1 + 1e-5

    monkeypatch.setattr(embree.PacketTracer, "trace", wrong)
    assert "hits differ" in fallback_warning()


def test_another_embree_version_falls_back(fresh_load, monkeypatch):
    """The version check itself: the major version alone (4) read where the full one
    (40400) is expected stands for another library."""
    monkeypatch.setattr(embree, "RTC_DEVICE_PROPERTY_VERSION", 1)  # ..._VERSION_MAJOR
    assert "not 4.x" in fallback_warning()


def test_the_environment_turns_packets_off_silently(fresh_load, monkeypatch):
    monkeypatch.setenv(embree.ENVIRONMENT, "0")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert embree.packet_tracer() is None


# -- sub-pixel samples ----------------------------------------------------------------------

@pytest.mark.parametrize("k", [1, 2, 3, 4, 8])
@pytest.mark.parametrize(("width", "height"), [(1920, 1080), (37, 23), (32768, 2)])
def test_the_shims_sample_rays_are_sample_patterns_bit_for_bit(k, width, height):
    """The positions samples.SamplePattern gives (its fixed seed) and the rays
    CameraFrame.directions_at makes through them, equal to the last bit: a render traces
    the same rays with or without native code."""
    frame = CameraFrame.from_camera(Camera(position=(1, 2, 3), look_at=(-0.3, 0.1, 0.7),
                                           up=(0.2, 1, 0), fov=37.5), width, height)
    rng = np.random.default_rng(k)
    pixels = np.concatenate([[0, width * height - 1], rng.integers(0, width * height, 3000)])
    x, y, d = embree.packet_tracer().sample_rays(frame, pixels, k, SEED)
    want_x, want_y = SamplePattern(k).positions(pixels, width)
    assert np.array_equal(x.view(np.uint64), want_x.view(np.uint64))
    assert np.array_equal(y.view(np.uint64), want_y.view(np.uint64))
    assert np.array_equal(d.view(np.uint32), frame.directions_at(want_x, want_y).view(np.uint32))


def mixed_samples(scene_file):
    """The MIXED scene (hits, misses, silhouettes) and every third pixel of it."""
    geometry, frame = scene_geometry(scene_file, MIXED)
    pixels = np.arange(1, frame.width * frame.height, 3)
    return geometry, frame, pixels


@pytest.mark.parametrize("k", [2, 3, 4])
def test_native_sample_hits_equal_embreex_hits(scene_file, monkeypatch, k):
    geometry, frame, pixels = mixed_samples(scene_file)
    ours = trace_pixel_samples(Tracer(geometry), frame, pixels, k, SEED, threads=2)
    monkeypatch.setattr(hits, "packet_tracer", lambda: None)
    theirs = trace_samples(Tracer(geometry), frame, *SamplePattern(k).positions(
        pixels, frame.width), threads=2)
    assert ours.width == len(pixels) * k * k
    compare_hits(ours, theirs, geometry.faces)


def test_sample_hits_do_not_depend_on_threads_or_the_split(scene_file):
    """One thread or two, the pixels in one call or two (split at a whole block of 16
    pixels, as tiles are): the same 16 samples go to each packet, the same hits bit for
    bit."""
    geometry, frame, pixels = mixed_samples(scene_file)
    tracer = Tracer(geometry)
    one = trace_pixel_samples(tracer, frame, pixels, 3, SEED, threads=1)
    two = trace_pixel_samples(tracer, frame, pixels, 3, SEED, threads=2)
    cut = 16 * 37
    parts = [trace_pixel_samples(tracer, frame, part, 3, SEED, threads=2)
             for part in (pixels[:cut], pixels[cut:])]
    for name in ("t", "prim", "u", "v"):
        assert np.array_equal(getattr(one, name), getattr(two, name))
        assert np.array_equal(getattr(one, name),
                              np.concatenate([getattr(p, name) for p in parts]))


def test_sample_rays_that_differ_by_one_bit_fall_back(fresh_load, monkeypatch):
    sample_rays = embree.PacketTracer.sample_rays

    def one_bit_off(self, frame, pixels, k, seed):
        x, y, d = sample_rays(self, frame, pixels, k, seed)
        d.view(np.uint32)[20, 2] ^= 1
        return x, y, d

    monkeypatch.setattr(embree.PacketTracer, "sample_rays", one_bit_off)
    assert "sample rays differ" in fallback_warning()
