"""Fewer layers (`--layers`, RenderOptions.layers): the kernel is built to write only those,
the beauty is unchanged, and the EXR holds exactly the layers asked for."""

from __future__ import annotations

import subprocess

import numpy as np
import OpenEXR
import pytest

from conftest import PHONGCAST, SCENES, trace_scene
from phongcast.accuracy import contract_error, contract_floor, tolerance
from phongcast.buffers import ALIGNMENT
from phongcast.hits import HitBuffer
from phongcast.reference import shade_reference
from phongcast.render import RenderOptions, opencl_shader, render, write_outputs
from phongcast.shading import Layers


@pytest.fixture(scope="module")
def traced():
    return trace_scene(SCENES / "lights.toml", 160, 120)


def test_select_keeps_the_beauty_and_the_order():
    assert Layers.select(["normal", "diffuse"]) == ("beauty", "diffuse", "normal")
    assert Layers.select([]) == ("beauty",)
    assert Layers.select(list(reversed(Layers.ALL))) == Layers.ALL
    with pytest.raises(ValueError, match="unknown layer 'albedo'"):
        Layers.select(["albedo"])


@pytest.mark.parametrize("precision", ["fast", "accurate"])
@pytest.mark.parametrize("names", [("beauty",), ("specular", "depth"), ("normal",)])
def test_fewer_layers_match_the_reference(traced, precision, names):
    """Each layer the kernel built for `names` writes is within the contract of the float64
    reference's same layer, and no other layer is made."""
    got = opencl_shader(None, precision).shade(traced.hits, traced.inputs, layers=names)
    ref = shade_reference(traced.hits, traced.inputs, layers=names)
    assert got.names == ref.names == Layers.select(names)
    tol, floor = tolerance(precision, traced.inputs), contract_floor(traced.inputs)
    for name in got.names:
        if name == "depth":  # the hit buffer's t, copied
            np.testing.assert_array_equal(got.depth, ref.depth)
            continue
        err = contract_error(got.planes[name], ref.planes[name], floor)
        assert err <= tol, f"{name}: contract error {err:.3g} > {tol:.3g} ({precision})"


def test_beauty_only_equals_the_beauty_of_all_layers(traced):
    """Leaving layers out removes stores only: the beauty is the same float for float."""
    shader = opencl_shader(None, "fast")
    alone = shader.shade(traced.hits, traced.inputs, layers=("beauty",))
    every = shader.shade(traced.hits, traced.inputs)
    np.testing.assert_array_equal(alone.beauty, every.beauty)


def test_a_missing_layer_says_so(traced):
    layers = shade_reference(traced.hits, traced.inputs, layers=("beauty",))
    with pytest.raises(AttributeError, match="no 'normal'"):
        _ = layers.normal


@pytest.mark.parametrize("backend", ["opencl", "numpy"])
def test_the_exr_holds_the_layers_asked_for(tmp_path, backend):
    result = render(SCENES / "terms.toml", RenderOptions(width=48, height=32, backend=backend,
                                                         layers=("depth", "specular")))
    write_outputs(result, tmp_path / "out.exr")
    with OpenEXR.File(str(tmp_path / "out.exr"), separate_channels=True) as exr:
        channels = set(exr.channels())
    assert channels == {"R", "G", "B", "A", "Z", "specular.R", "specular.G", "specular.B"}


def test_cli_layers(tmp_path):
    out = tmp_path / "beauty.exr"
    done = subprocess.run([PHONGCAST, "render", SCENES / "terms.toml", "-o", out, "--width",
                           "32", "--height", "24", "--layers", "beauty", "--quiet"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with OpenEXR.File(str(out), separate_channels=True) as exr:
        assert set(exr.channels()) == {"R", "G", "B", "A"}


def test_cli_unknown_layer_is_one_line_exit_2(tmp_path):
    out = tmp_path / "x.exr"
    done = subprocess.run([PHONGCAST, "render", SCENES / "terms.toml", "-o", out,
                           "--layers", "beauty,albedo"], capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "--layers" in lines[0] and "albedo" in lines[0], done.stderr
    assert "Traceback" not in done.stderr and not out.exists()


def test_kernel_buffers_are_aligned():
    """Every array the kernel reads or writes in place starts on a 128-byte boundary (so
    that no 16-lane access straddles two cache lines) and holds its fill value."""
    hits = HitBuffer.empty(37, 11)
    layers = Layers.touched(37, 11, ("beauty", "depth"))
    for name, a in [*((f"hits.{k}", getattr(hits, k)) for k in ("t", "prim", "u", "v")),
                    *layers.planes.items()]:
        assert a.ctypes.data % ALIGNMENT == 0, name
        assert a.flags.c_contiguous and a.flags.writeable, name
    assert np.isposinf(hits.t).all() and (hits.prim == -1).all() and (hits.u == 0).all()
    assert layers.planes["beauty"].shape == (4, 11, 37) and (layers.planes["beauty"] == 0).all()
