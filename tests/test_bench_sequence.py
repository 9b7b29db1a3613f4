"""bench/sequence.py end to end on a tiny plan: every path renders every frame it is given and
the figures are there. No timing is asserted."""

from __future__ import annotations

import math

import numpy as np
from phongcast.bench.sequence import Plan, bumpy_sphere, run


def test_bumpy_sphere_is_closed():
    vertices, faces = bumpy_sphere(12)
    assert len(faces) == 2 * 12 * 11
    # closed: every edge is shared by exactly two triangles, once each way
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    assert len({tuple(e) for e in edges}) == len(edges)
    assert {tuple(e) for e in edges} == {tuple(e[::-1]) for e in edges}
    assert faces.min() == 0 and faces.max() == len(vertices) - 1


def test_tiny_run_measures_every_path(tmp_path):
    plan = Plan(frames=3, width=48, height=32, per_process=1, grid=16, warm=2)
    result = run(plan, tmp_path)
    assert result["triangles"] == 2 * 16 * 15
    for path, count in (("per_process", 1), ("serial", 3), ("cluster_2_workers", 3)):
        assert result[path]["fps"] > 0, path
        assert result[path]["frames"] == count, path  # EXRs found, then removed
    assert not list(tmp_path.glob("*.exr"))
    for path in ("serial", "cluster_2_workers"):
        assert result[path]["frame_seconds"] > 0, path
        cpu = result[path]["cpu_seconds_per_frame"]  # CPU ticks: 0 when tiny
        assert isinstance(cpu, int | float) and math.isfinite(cpu) and cpu >= 0, (path, cpu)
    assert result["cluster_2_workers"]["task_seconds"] > 0
