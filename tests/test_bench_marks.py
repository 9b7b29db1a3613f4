"""bench/marks.py runs and reports what it says (timings are not asserted)."""

from __future__ import annotations

from phongcast.bench.marks import main


def test_quick_mode_times_the_marks_of_each_scene(capsys):
    assert main(["--quick"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[:2] == ["scene", "triangles"]
    default, bumpy = lines[1].split(), lines[2].split()
    # default.toml: 24,578 triangles, a point and a directional light; the bumpy sphere
    # 20 x 4^5 and a floor, 4 lights (every kind has a test)
    assert default[:3] == ["default.toml", "24,578", "2"]
    assert bumpy[3:5] == ["lights", "20,482"] and bumpy[5] == "4"
    assert "medians of 3 calls" in lines[3]
