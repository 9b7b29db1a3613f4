"""The command line end to end, as a user runs it."""

from __future__ import annotations

import json
import subprocess

import OpenEXR
import pytest

from conftest import PHONGCAST, SCENES


def run(*args, cwd=None):
    return subprocess.run([str(PHONGCAST), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_render_with_stats(tmp_path):
    exr, png = tmp_path / "lights.exr", tmp_path / "lights.png"
    done = run("render", SCENES / "lights.toml", "-o", exr, "--png", png, "--stats",
               "--width", 160, "--height", 120)
    assert done.returncode == 0, done.stderr
    stats = json.loads(done.stdout.strip().splitlines()[-1])
    # the whole process, stage after stage
    whole = ("startup", "imports", "scene", "opencl", "load", "bvh", "rays", "trace",
             "compile", "touch", "shade", "write")
    for stage in (*whole, "exr", "png", "wall"):
        assert isinstance(stats[stage], float) and stats[stage] >= 0, stage
    assert sum(stats[s] for s in whole) <= stats["wall"] + 0.02  # a clock tick of slack
    assert stats["exr"] <= stats["write"] and stats["png"] <= stats["write"]
    assert isinstance(stats["kernel_compiled"], bool)
    assert stats["compression"] == "none" and stats["half"] is False
    assert stats["width"] == 160 and stats["height"] == 120
    assert "pthread" in stats["device"] or "Portable" in stats["device"]
    assert exr.stat().st_size > 0 and png.stat().st_size > 0
    with OpenEXR.File(str(exr)) as f:
        assert f.channels()["RGBA"].pixels.shape == (120, 160, 4)


def test_render_says_where_files_went(tmp_path):
    exr = tmp_path / "a.exr"
    done = run("render", SCENES / "terms.toml", "-o", exr, "--width", 32, "--height", 24,
               "--backend", "numpy")
    assert done.returncode == 0, done.stderr
    assert str(exr) in done.stdout


def test_devices_lists_and_marks_one():
    done = run("devices")
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert sum(line.startswith("*") for line in lines) == 1
    assert any("Portable Computing Language" in line for line in lines)


@pytest.mark.parametrize("command", [[], ["render"], ["sequence"], ["devices"], ["bench"], ["info"],
                                     ["figure"]])
def test_help_everywhere(command):
    done = run(*command, "--help")
    assert done.returncode == 0
    assert "usage: phongcast" in done.stdout
    if command:
        assert "example" in done.stdout


def test_bad_scene_is_one_line_exit_2(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nposition = [0, 0, 5]\n[[lights]]\ntype = 'spot'\n"
                   "position = [0, 1, 0]\ndirection = [0, -1, 0]\n"
                   "inner_angle = 30\nouter_angle = 20\n")
    out = tmp_path / "x.exr"
    done = run("render", bad, "-o", out)
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0, done.stderr
    assert "Traceback" not in done.stderr
    assert "lights[0].outer_angle" in done.stderr and "inner_angle (30)" in done.stderr
    assert not out.exists()


# importlib.metadata: 27 ms of start-up on its own (--version used to read the version with it)
HEAVY = ("numpy", "trimesh", "pyopencl", "embreex", "OpenEXR", "PIL", "matplotlib",
         "importlib.metadata")


def modules_loaded_by(args: list[str]) -> set[str]:
    """The heavy packages (HEAVY) imported by `phongcast ARGS`, in a fresh interpreter."""
    code = ("import sys\nfrom phongcast import cli\ntry:\n    cli.main(sys.argv[1:])\n"
            "except SystemExit:\n    pass\n"
            "top = {m.split('.')[0] for m in sys.modules} | set(sys.modules)\n"
            f"print('loaded:', *sorted(top & set({HEAVY!r})))")
    done = subprocess.run([str(PHONGCAST.parent / "python"), "-c", code, *args],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    last = done.stdout.splitlines()[-1]
    assert last.startswith("loaded:"), done.stdout
    return set(last.split()[1:])


@pytest.mark.parametrize("args", [["--help"], ["--version"], ["render", "--help"],
                                  ["render", "x.toml", "-o", "x.exr", "--width", "0"]])
def test_help_version_and_usage_errors_import_nothing_heavy(args):
    """Start-up: the parser is built from phongcast.choices alone, so --help, --version and a
    usage error never wait for NumPy, trimesh, Embree or OpenCL."""
    assert modules_loaded_by(args) == set()


def test_render_imports_only_what_it_uses(tmp_path):
    """The reference backend needs no OpenCL, and nothing draws charts (Pillow comes with
    trimesh)."""
    scene = tmp_path / "s.toml"
    scene.write_text((SCENES / "terms.toml").read_text())
    loaded = modules_loaded_by(["render", str(scene), "-o", str(tmp_path / "s.exr"), "--width",
                                "16", "--height", "12", "--backend", "numpy", "--quiet"])
    assert {"numpy", "OpenEXR", "embreex"} <= loaded  # it did render
    assert not loaded & {"pyopencl", "matplotlib"}, loaded
# Output formats follow the file name; typos and contradictions are refused before rendering.
def test_png_output_writes_a_png_and_no_exr(tmp_path):
    out = tmp_path / "t.png"
    done = run("render", SCENES / "terms.toml", "-o", out, "--width", 32, "--height", 24)
    assert done.returncode == 0, done.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["t.png"]


@pytest.mark.parametrize(("args", "fragment"), [
    (["-o", "{d}/t.jpg"], "argument -o/--output: must end in .exr (every layer) or .png"),
    (["-o", "{d}/t"], "got none"),
    (["-o", "{d}/t.exr", "--png", "{d}/t.jpg"], "argument --png: must end in .png"),
    (["-o", "{d}/t.exr", "--precison", "accurate"],
     "unrecognized argument '--precison' (did you mean --precision?)"),
    (["-o", "{d}/t.exr", "--backend", "numpy", "--precision", "accurate"],
     "--precision is the OpenCL shader's; --backend numpy is the float64 reference"),
    (["-o", "{d}/t.exr", "--backend", "numpy", "--device", "0"], "--device picks an OpenCL"),
    (["-o", "{d}/t.png", "--png", "{d}/u.png"], "writes the PNG already"),
    (["-o", "{d}/t.png", "--layers", "depth"], "--layers needs an EXR output"),
    (["-o", "{d}/t.exr", "--exposure", "1"], "no PNG is written"),
    (["-o", "{d}/t.exr", "--backend", "nump"], "did you mean 'numpy'?"),
])
def test_refused_options(tmp_path, args, fragment):
    """One line naming the problem, pointing at `phongcast render --help`, exit 2, nothing
    written (refused before rendering)."""
    done = run("render", SCENES / "terms.toml", *(a.format(d=tmp_path) for a in args))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1, done.stderr
    assert fragment in done.stderr
    assert done.stderr.rstrip().endswith("(see 'phongcast render --help')")
    assert list(tmp_path.iterdir()) == []


def test_command_typo_suggests_the_command():
    done = run("rendr", "x.toml")
    assert done.returncode == 2
    assert "did you mean 'render'?" in done.stderr and "(see 'phongcast --help')" in done.stderr
