"""bench/floor.py runs and reports each part of the floor (timings are not asserted)."""

from __future__ import annotations

import re

from phongcast.bench.floor import STEPS, main


def test_the_floor_reports_every_part_and_the_render(capsys):
    assert main(["--size", "64x48", "--rounds", "1"]) == 0
    out = capsys.readouterr().out
    for name in (*STEPS, "EXR bytes, no encoding", "floor (their sum)",
                 "render: trace + shade", "render: whole process"):
        # a step's cost is a difference of medians: on one round it may come out below 0
        assert re.search(rf"^  {re.escape(name)} +-?[0-9.]+ ms", out, re.M), (name, out)
    assert re.search(r"^  \(over an earlier EXR: +[0-9.]+ ms more", out, re.M), out
    ratio = re.search(r"render: trace \+ shade +[0-9.]+ ms = +([0-9.]+)x", out)
    assert ratio and ratio.group(1) == "1.0", out  # the unit of the ratios
