"""bench/shadows.py runs and counts what it says (timings are not asserted)."""

from __future__ import annotations

import pytest
from phongcast.bench.shadows import (
    ShadowPlan,
    bumpy_sphere,
    classes,
    measure,
    pixel_classes,
    shadow_scene,
)
from phongcast.bench.workloads import KIND_CYCLE, mixed_lights

from phongcast.camera import CameraFrame
from phongcast.geometry import build_geometry
from phongcast.hits import Tracer, trace_primary
from phongcast.pipeline import shadow_slots_of
from phongcast.shadows import trace_shadows
from phongcast.tables import shading_inputs


def test_bumpy_sphere_has_the_icosphere_triangles():
    mesh = bumpy_sphere(3)
    assert len(mesh.faces) == 20 * 4**3
    radii = (mesh.positions**2).sum(axis=1) ** 0.5
    assert 0.8 < radii.min() < 0.9 < 1.1 < radii.max() < 1.2  # bumps of +-0.18 at most


@pytest.mark.parametrize("cpu", [False, True])
def test_shadow_bench_rows(cpu):
    rows = measure(ShadowPlan(size=(40, 30), subdivisions=(2,), lights=(1, 4), repeats=1), cpu)
    assert [r["lights"] for r in rows] == [1, 4]
    assert rows[0]["marginal_vs_trace"] is None and rows[1]["marginal_vs_trace"] is not None
    for r in rows:
        assert r["clock"] == ("cpu" if cpu else "wall") and (r["threads"] == 1 or not cpu)
        assert 0 < r["pixels_traced"] <= 1
        assert 0 < r["rays"] <= r["lights"] * 40 * 30
        assert r["rays_per_pixel"] == r["rays"] / (40 * 30)
        assert r["triangles"] == 20 * 4**2 + 2  # the sphere and the floor's two
        assert min(r["trace_s"], r["shadows_s"], r["shade_s"], r["shade_shadows_s"]) > 0
        assert r["needed_trace_s"] > 0  # the primary rays of the shadowed pixels, per light
    assert rows[1]["rays"] > rows[0]["rays"]


def test_the_classes_split_one_lights_rays():
    plan = ShadowPlan(size=(40, 30), subdivisions=(2,), lights=(1,), repeats=1)
    split = classes(plan)
    rays = measure(plan, cpu=True)[0]["rays"]
    assert [r["class"] for r in split] == ["sphere, blocked", "sphere, open", "floor, blocked",
                                          "floor, open"]
    assert sum(r["rays"] for r in split) == rays  # every ray in one class
    assert split[3]["rays"] > 0 and split[2]["rays"] > 0  # the floor lit, and in shadow
    assert all(r["shadow_ns_per_ray"] > 0 and r["primary_ns_per_pixel"] > 0
               for r in split if r["rays"])


def test_the_classes_of_a_point_light_split_its_rays():
    """--kind point: the first point light of mixed_lights alone, its every ray in one class
    (counted here from its own trace, independent of the bench's loop)."""
    plan = ShadowPlan(size=(40, 30), subdivisions=(2,), lights=(1,), repeats=1)
    split = classes(plan, "point")
    light = mixed_lights(4)[KIND_CYCLE.index("point")]
    assert light.kind == "point"
    scene = shadow_scene(bumpy_sphere(2), 1, plan.size).with_lights((light,))
    geometry = build_geometry(scene)
    tracer = Tracer(geometry)
    hits = trace_primary(tracer, CameraFrame.from_camera(scene.camera, *plan.size))
    inputs = shading_inputs(scene, geometry)
    visibility = trace_shadows(tracer, hits, inputs, shadow_slots_of(scene, inputs))
    assert {r["light"] for r in split} == {"point"}
    assert sum(r["rays"] for r in split) == visibility.rays() > 0
    masks = [where for _, where in pixel_classes(hits, visibility, 20 * 4**2)]
    assert (sum(m.astype(int) for m in masks) <= 1).all()  # no pixel in two classes
    assert sum(int(m.sum()) for m in masks) == visibility.rays()
