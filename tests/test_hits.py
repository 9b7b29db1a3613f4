"""The hit buffer against a float64 ray-triangle reference (Moller-Trumbore over every
triangle), rays through shared edges and vertices, and grazing rays."""

from __future__ import annotations

import math

import numpy as np
import pytest

from conftest import trace_scene
from phongcast.camera import CameraFrame


def reference_hits(origin_free_dirs: np.ndarray, tri: np.ndarray):
    """Nearest hit of rays from the origin: (t, prim, u, v, margin) in float64, margin being
    the smallest barycentric coordinate of the hit (how far inside its triangle it lies)."""
    d = origin_free_dirs.astype(np.float64)[:, None, :]  # (R, 1, 3)
    p0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]  # (T, 3)
    pvec = np.cross(d, e2)  # (R, T, 3)
    det = (pvec * e1).sum(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tvec = -p0  # origin - p0, the origin being the eye
        u = (tvec * pvec).sum(-1) * inv
        qvec = np.cross(tvec, e1)
        v = (d * qvec).sum(-1) * inv
        t = (e2 * qvec).sum(-1) * inv
    margin = np.minimum(np.minimum(u, v), 1 - u - v)
    valid = (np.abs(det) > 1e-300) & (margin >= 0) & (t > 0)
    t = np.where(valid, t, np.inf)
    prim = np.argmin(t, axis=1)
    rows = np.arange(len(t))
    t_best = t[rows, prim]
    hit = np.isfinite(t_best)
    return (t_best, np.where(hit, prim, -1), u[rows, prim], v[rows, prim],
            np.where(hit, margin[rows, prim], -np.inf), margin)


def test_hits_match_float64_reference(scene_file):
    """Every pixel: the triangle, t to 1e-5 relative, u and v to 1e-4, where the float64 hit
    lies clearly inside one triangle (margin 1e-4); misses where the reference misses all."""
    path = scene_file("""
        [image]
        width = 48
        height = 40
        [camera]
        position = [0.3, 0.4, 3.5]
        [[objects]]
        shape = "sphere"
        subdivisions = 2
        rotate = [10, 20, 30]
    """)
    traced = trace_scene(path)
    g, hits = traced.geometry, traced.hits
    frame = CameraFrame.from_camera(traced.scene.camera, hits.width, hits.height)
    dirs = frame.directions(0, hits.height)
    tri = g.positions[g.faces].astype(np.float64)
    t, prim, u, v, margin, _ = reference_hits(dirs, tri)
    inside = margin > 1e-4
    assert inside.sum() > 0.3 * hits.pixels  # the sphere fills a good part of the view
    np.testing.assert_array_equal(hits.prim[inside], prim[inside])
    np.testing.assert_allclose(hits.t[inside], t[inside], rtol=1e-5)
    np.testing.assert_allclose(hits.u[inside], u[inside], atol=1e-4)
    np.testing.assert_allclose(hits.v[inside], v[inside], atol=1e-4)
    clear_miss = prim == -1
    assert (hits.prim[clear_miss] == -1).all() and np.isposinf(hits.t[clear_miss]).all()
    # where the reference hits near an edge, Embree hits one of the triangles sharing it
    near_edge = (prim >= 0) & ~inside
    assert (hits.prim[near_edge] >= 0).all()


def test_no_holes_at_shared_edges_and_vertices(scene_file):
    """A fan of triangles around the centre, seen from straight above with an odd image
    side: the centre pixel's ray goes through the shared vertex, the diagonal pixels' rays
    along the fan's diagonal edges. A watertight traversal hits every pixel."""
    size, h = 63, 4.0
    sectors = 8
    ring = [(3 * math.cos(2 * math.pi * k / sectors), 3 * math.sin(2 * math.pi * k / sectors))
            for k in range(sectors)]
    obj = ["v 0 0 0"] + [f"v {x:.17g} 0 {z:.17g}" for x, z in ring]
    obj += [f"f 1 {2 + (k + 1) % sectors} {2 + k}" for k in range(sectors)]
    mesh = scene_file("\n".join(obj) + "\n", "fan.obj")
    path = scene_file(f"""
        [image]
        width = {size}
        height = {size}
        [camera]
        position = [0, {h}, 0]
        up = [0, 0, -1]
        fov = 40
        [[objects]]
        mesh = "{mesh.name}"
    """)
    hits = trace_scene(path).hits
    prim = hits.prim.reshape(size, size)
    # the fan covers a disc of radius 3 ~ the view's half-width h tan(20) = 1.46, everything
    assert (prim >= 0).all(), f"holes at {np.argwhere(prim < 0)[:5]}"
    centre = size // 2
    assert hits.t.reshape(size, size)[centre, centre] == pytest.approx(h, rel=1e-6)


@pytest.mark.parametrize("height", [1e-2, 1e-4])
def test_grazing_rays_on_a_plane(scene_file, height):
    """A camera just above a plane, looking along it: the rays meet it at angles down to
    about height/distance. Every ray that meets the plane hits it, at the distance of the
    ray-plane closed form t = height / (-d_y); rays going up miss; shading stays finite."""
    path = scene_file(f"""
        [image]
        width = 32
        height = 32
        [camera]
        position = [0, {height}, 0]
        look_at = [0, {height}, -1]
        fov = 30
        [[objects]]
        shape = "plane"
        size = 200
    """)
    traced = trace_scene(path)
    hits = traced.hits
    frame = CameraFrame.from_camera(traced.scene.camera, hits.width, hits.height)
    d = frame.directions(0, hits.height).astype(np.float64)
    down = d[:, 1] < -1e-3  # rays that meet the plane within its 100-unit half-size
    t_plane = height / -d[:, 1]
    expect_hit = down & (t_plane * np.abs(d[:, 2]) < 90) & (t_plane * np.abs(d[:, 0]) < 90)
    assert expect_hit.sum() > 100
    assert (hits.prim[expect_hit] >= 0).all()
    np.testing.assert_allclose(hits.t[expect_hit], t_plane[expect_hit], rtol=2e-4)
    assert (hits.prim[d[:, 1] >= 0] == -1).all()  # rays going up miss
    layers = traced.shade("opencl", "fast")
    assert np.isfinite(layers.beauty).all()
