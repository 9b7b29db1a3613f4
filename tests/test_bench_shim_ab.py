"""bench/shim_ab.py's cases and labels (building shims needs zig, a build requirement only:
the tool itself is run by hand, bench/README.md)."""

from __future__ import annotations

from phongcast.bench.shim_ab import cases, label
from phongcast.bench.workloads import mixed_lights


def test_the_cases_are_the_light_counts_then_a_point_and_a_spot_light_alone():
    got = cases((1, 4, 16))
    assert [c.name for c in got] == ["1 light", "4 lights", "16 lights", "point alone",
                                     "spot alone"]
    assert [len(c.lights) for c in got] == [1, 4, 16, 1, 1]
    assert got[0].lights == mixed_lights(1) and got[0].lights[0].kind == "directional"
    assert [c.lights[0].kind for c in got[3:]] == ["point", "spot"]


def test_a_patched_revision_is_labelled_by_the_patch_name():
    assert label("HEAD") == "HEAD"
    assert label("HEAD~2+bench/results/experiments/shadow_reverse.patch") == \
        "HEAD~2+shadow_reverse"
