"""bench/shadows.py runs and counts what it says (timings are not asserted)."""

from __future__ import annotations

import pytest
from phongcast.bench.shadows import ShadowPlan, bumpy_sphere, classes, measure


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
