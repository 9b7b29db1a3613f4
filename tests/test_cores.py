"""PHONGCAST_THREADS: the count read, a bad one refused in one line naming it, and the same
pixels on one thread as on every core (the share a LocalCluster gives its workers)."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import OpenEXR
import pytest

from conftest import PHONGCAST, write_scene
from phongcast import RenderOptions, SceneError, load_scene, render
from phongcast.cores import ENVIRONMENT, cores, limited
from phongcast.film import exr_channels
from phongcast.layers import Layers

# A sphere on a plane under a point light that casts shadows: tracing, shadow bands and the
# kernel each run on the threads the count gives
SCENE = """
    shadows = true
    [image]
    width = 96
    height = 64
    [camera]
    position = [0, 1.5, 4]
    look_at = [0, 0.5, 0]
    [materials.red]
    diffuse = [0.8, 0.2, 0.1]
    specular = 0.5
    shininess = 24
    [[objects]]
    shape = "plane"
    size = 6
    [[objects]]
    shape = "sphere"
    material = "red"
    translate = [0, 0.6, 0]
    radius = 0.6
    [[lights]]
    type = "point"
    position = [2, 4, 2]
    intensity = 12
"""


def test_every_core_unless_set(monkeypatch):
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    assert cores() == (os.cpu_count() or 1)
    assert not limited()
    monkeypatch.setenv(ENVIRONMENT, " 3 ")
    assert cores() == 3
    assert limited()


@pytest.mark.parametrize("value", ["0", "-2", "two", "1.5"])
def test_bad_count_names_the_variable(monkeypatch, value):
    monkeypatch.setenv(ENVIRONMENT, value)
    with pytest.raises(SceneError) as caught:
        cores()
    assert caught.value.key == ENVIRONMENT
    assert f"at least 1, not {value!r}" in caught.value.message


def test_one_thread_renders_the_same_pixels(tmp_path, monkeypatch):
    scene_file = write_scene(tmp_path, SCENE)
    out = tmp_path / "one.exr"
    subprocess.run([str(PHONGCAST), "render", str(scene_file), "-o", str(out), "--layers",
                    "all"], check=True, capture_output=True, env={**os.environ, ENVIRONMENT: "1"})
    monkeypatch.delenv(ENVIRONMENT, raising=False)
    every = exr_channels(render(load_scene(scene_file), RenderOptions(layers=Layers.ALL)).layers)
    with OpenEXR.File(str(out), separate_channels=True) as f:
        one = {name: np.ascontiguousarray(c.pixels) for name, c in f.channels().items()}
    assert set(one) == set(every)
    assert "shadow.Y" in one and 0 < np.count_nonzero(one["shadow.Y"]) < one["shadow.Y"].size
    for name, a in every.items():
        assert one[name].tobytes() == a.tobytes(), name


def test_bad_count_exits_2_without_output(tmp_path):
    scene_file = write_scene(tmp_path, SCENE)
    out = tmp_path / "never.exr"
    done = subprocess.run([str(PHONGCAST), "render", str(scene_file), "-o", str(out)],
                          capture_output=True, text=True, env={**os.environ, ENVIRONMENT: "x"})
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and ENVIRONMENT in done.stderr
    assert "Traceback" not in done.stderr
    assert not out.exists()
