"""bench/blind_spot.py runs and reports what it says (timings are not asserted)."""

from __future__ import annotations

from phongcast.bench.blind_spot import main


def test_quick_mode_compares_with_and_without_the_test(capsys):
    assert main(["--quick", "--scenes", "wall,on", "--layers", "beauty"]) == 0
    out = capsys.readouterr().out
    # the flat wall clear of its lights is built without the test, the light in a plane with it
    assert "wall 320x180 beauty (5 rounds; B WITHOUT the test)" in out
    assert "on 320x180 beauty (5 rounds; B with the test)" in out
    assert out.count("noise A2/A") == 2 and out.count("cost   B/A") == 2
