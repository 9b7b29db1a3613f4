"""Relighting on a cached hit buffer, EXR metadata read back, the lecture's figures."""

from __future__ import annotations

import json
import subprocess

import numpy as np
import pytest

from conftest import PHONGCAST, SCENES
from phongcast import RenderOptions, load_lights, load_scene, relight, render

SMALL = RenderOptions(width=96, height=72)


def test_relight_equals_a_full_render_with_those_lights(monkeypatch):
    """The hit buffer does not depend on the lights: shading new lights on it gives exactly
    what tracing again would, and traces nothing (tracing is made to fail while it runs)."""
    import importlib

    pipeline = importlib.import_module("phongcast.pipeline")  # the module, not the function

    scene = load_scene(SCENES / "default.toml")
    other = load_lights(SCENES / "lights.toml", scene)
    first = render(scene, SMALL)
    fresh = render(scene.with_lights(other), SMALL)

    def no_tracing(*args, **kwargs):
        raise AssertionError("relight traced or built a BVH")

    monkeypatch.setattr(pipeline, "trace_primary", no_tracing)
    monkeypatch.setattr(pipeline, "Tracer", no_tracing)
    again = relight(first, other)
    assert again.hits is first.hits and not again.traced
    assert again.seconds["trace"] == 0 and again.seconds["bvh"] == 0
    for name in ("beauty", "diffuse", "specular"):
        np.testing.assert_array_equal(getattr(again.layers, name), getattr(fresh.layers, name))
    assert not np.array_equal(again.layers.beauty, first.layers.beauty)


def test_cli_lights_from_shows_no_trace(tmp_path):
    out = tmp_path / "terms.exr"
    done = subprocess.run([str(PHONGCAST), "render", str(SCENES / "terms.toml"), "-o", str(out),
                           "--width", "64", "--height", "48", "--stats",
                           "--lights-from", str(SCENES / "lights.toml"),
                           "--lights-from", str(SCENES / "default.toml")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    stats = [json.loads(line) for line in done.stdout.splitlines()]
    assert [s["traced"] for s in stats] == [True, False, False]
    assert stats[0]["trace"] > 0 and stats[1]["trace"] == 0 and stats[2]["bvh"] == 0
    assert [s["lights"] for s in stats] == [1, 3, 2]
    for name in ("terms.exr", "terms-lights.exr", "terms-default.exr"):
        assert (tmp_path / name).stat().st_size > 0
    assert "\r" not in done.stderr  # no progress bar off a terminal


def test_info_prints_metadata_and_layers(tmp_path):
    out = tmp_path / "a.exr"
    subprocess.run([str(PHONGCAST), "render", str(SCENES / "terms.toml"), "-o", str(out),
                    "--width", "32", "--height", "24", "--precision", "accurate"], check=True,
                   capture_output=True, timeout=300)
    done = subprocess.run([str(PHONGCAST), "info", str(out)], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 0, done.stderr
    text = done.stdout
    assert "32x24" in text and "precision: accurate" in text and "scene_sha256:" in text
    assert "version:" in text and "camera: position=" in text and "device:" in text
    for layer in ("beauty (R G B A)", "diffuse (R G B)", "Z (Z)", "N (X Y Z)"):
        assert layer in text, layer
    bad = subprocess.run([str(PHONGCAST), "info", str(SCENES / "terms.toml")],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and "is not an OpenEXR file" in bad.stderr


def test_version_is_the_installed_distributions():
    """version.py is the one place the version is written: the wheel's metadata comes from it."""
    from importlib.metadata import version

    done = subprocess.run([str(PHONGCAST), "--version"], capture_output=True, text=True)
    assert done.returncode == 0
    assert done.stdout.split() == ["phongcast", version("phongcast")], done.stdout


@pytest.mark.parametrize("name", ["terms", "lobe", "incidence", "lights"])
def test_figures(tmp_path, name):
    from phongcast.figures import FIGURES

    path = FIGURES[name](tmp_path)
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000  # a picture, not an empty canvas


def test_relight_holds_new_lights_to_the_brightness_rule():
    from phongcast import Light, SceneError

    first = render(SCENES / "terms.toml", SMALL)
    blinding = (Light(kind="point", position=(0.0, 0.0, 2.0), intensity=1e35),)
    with pytest.raises(SceneError, match="float32"):
        relight(first, blinding)
