"""bench/blind_spot.py runs and reports what it says (timings are not asserted)."""

from __future__ import annotations

from phongcast.bench.blind_spot import main


def test_quick_mode_compares_with_and_without_the_test(capsys):
    assert main(["--quick", "--scenes", "wall,on,grazing", "--layers", "beauty"]) == 0
    out = capsys.readouterr().out
    # the flat wall clear of its lights is built without the test, the light in a plane with
    # it, and the plane under a grazing directional light too
    assert "wall 320x180 beauty fast (5 rounds; B WITHOUT the test)" in out
    assert "on 320x180 beauty fast (5 rounds; B with the test)" in out
    assert "grazing 320x180 beauty fast (5 rounds; B with the test)" in out
    for ratio in ("noise A2/A", "cost   B/A", "points P/A", "sun    B/P", "large  B/L"):
        assert out.count(ratio) == 3, ratio


def test_quick_mode_in_auto(capsys):
    assert main(["--quick", "--scenes", "benchmark", "--precision", "auto"]) == 0
    out = capsys.readouterr().out
    assert "benchmark 320x180" in out and " auto (5 rounds; B with the test)" in out
    assert "large  B/L" in out  # auto ships the large triangles' float64 p
