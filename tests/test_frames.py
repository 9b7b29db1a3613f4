"""Sequences rendered: serially, on a 2-worker Dask LocalCluster (one per module: it takes
seconds to start), and frame by frame with `phongcast render --frame K`. The oracle of every
pixel is `pipeline.render` of `frame_scene(scene, sequence, k)`: a fresh render of that frame
alone, sharing nothing with the Renderer's kept meshes, BVH and hit buffers."""

from __future__ import annotations

import os
import re
import signal
import subprocess

import distributed  # installed by the Makefile (.[cluster])
import numpy as np
import OpenEXR
import pytest

from conftest import PHONGCAST, gone_pid
from phongcast import RenderOptions, load_scene, render
from phongcast.cores import cores
from phongcast.film import exr_channels
from phongcast.frames import FramePattern, frame_complete, scene_digest
from phongcast.readers import load_sequence
from phongcast.renderer import Renderer
from phongcast.sequence import frame_scene
from phongcast.sequencer import render_sequence

ORBIT = """
ambient = [0.05, 0.05, 0.05]

[camera]
position = [0, 1.5, 5]
look_at = [0, 0.5, 0]

[materials.shiny]
diffuse = [0.7, 0.3, 0.2]
specular = 0.6
shininess = 32

[[objects]]
shape = "plane"
size = 8

[[objects]]
shape = "torus"
material = "shiny"
translate = [0.5, 0.6, 0]
rotate = [50, 0, 0]

[[lights]]
type = "point"
position = [2, 4, 3]
intensity = 12

[sequence]
frames = [0, 11]

[sequence.orbit]
degrees = 360

[[sequence.keyframes]]
frame = 0
lights.0.position = [2, 4, 3]
materials.shiny.shininess = 4

[[sequence.keyframes]]
frame = 11
lights.0.position = [-3, 4, 1]
materials.shiny.shininess = 200
"""

SIZE = {"width": 160, "height": 120}
FRAMES = range(12)


def pixels(path) -> dict[str, bytes]:
    """An EXR's channels as bytes (the metadata names paths and may differ)."""
    with OpenEXR.File(str(path), separate_channels=True) as f:
        return {name: np.ascontiguousarray(c.pixels).tobytes()
                for name, c in f.channels().items()}


def parts(folder) -> list[str]:
    return [p.name for p in folder.iterdir() if p.name.endswith(".part")]


@pytest.fixture(scope="module")
def orbit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("orbit")
    path = folder / "orbit.toml"
    path.write_text(ORBIT)
    scene = load_scene(path)
    return path, scene, load_sequence(path, scene)


@pytest.fixture(scope="module")
def oracle(orbit):
    """Each frame's pixels from a render of that frame alone."""
    _, scene, sequence = orbit
    out = {}
    for k in FRAMES:
        result = render(frame_scene(scene, sequence, k), RenderOptions(**SIZE))
        out[k] = _channels(result.layers)
    return out


def _channels(layers) -> dict[str, bytes]:
    return {name: a.tobytes() for name, a in exr_channels(layers).items()}


@pytest.fixture(scope="module")
def serial(orbit, tmp_path_factory):
    _, scene, sequence = orbit
    out = tmp_path_factory.mktemp("serial")
    done = render_sequence(scene, sequence, FramePattern(str(out / "f-####.exr")),
                           FramePattern(str(out / "f-####.png")), options=RenderOptions(**SIZE))
    assert done == list(FRAMES)
    return out


@pytest.fixture(scope="module")
def client():
    from phongcast.cluster import local_cluster

    with local_cluster(2) as cluster, distributed.Client(cluster) as c:
        c.wait_for_workers(2)
        yield c


def test_serial_frames_match_single_renders(serial, oracle):
    for k in FRAMES:
        assert pixels(serial / f"f-{k:04d}.exr") == oracle[k], k
        assert (serial / f"f-{k:04d}.png").stat().st_size > 0
    # the orbit moved the camera: no two frames alike
    assert len({v["R"] for v in oracle.values()}) == len(FRAMES)


def test_frames_record_number_and_scene_hash(serial, orbit):
    _, scene, _ = orbit
    options = RenderOptions(**SIZE)
    for k in FRAMES:
        exr, png = serial / f"f-{k:04d}.exr", serial / f"f-{k:04d}.png"
        with OpenEXR.File(str(exr), header_only=True) as f:
            header = dict(f.header())  # the file's header is gone once it is closed
        assert header["phongcast/frame"] == str(k)
        assert header["phongcast/scene_sha256"] == scene_digest(scene) != ""
        assert frame_complete(exr, png, scene_digest(scene), k, options, scene)
        assert not frame_complete(exr, png, scene_digest(scene), k + 1, options, scene)
        assert not frame_complete(exr, png, "0" * 64, k, options, scene)


def test_distributed_frames_are_the_serial_frames(client, orbit, serial, tmp_path):
    _, scene, sequence = orbit
    finished = []
    done = render_sequence(scene, sequence, FramePattern(str(tmp_path / "d-####.exr")),
                           options=RenderOptions(**SIZE), client=client,
                           on_frame=finished.append)
    assert done == list(FRAMES) and sorted(finished) == list(FRAMES)
    for k in FRAMES:
        assert pixels(tmp_path / f"d-{k:04d}.exr") == pixels(serial / f"f-{k:04d}.exr"), k
    assert parts(tmp_path) == []


def test_killed_worker_costs_only_a_retry(client, orbit, serial, tmp_path):
    _, scene, sequence = orbit
    pids = client.run(os.getpid)  # {worker address: pid}
    finished, killed = [], []

    def on_frame(k: int) -> None:
        if not killed:  # at the first frame back, kill a worker that holds frames
            busy = {addr: keys for addr, keys in client.processing().items() if keys}
            victim = sorted(busy)[0]
            os.kill(pids[victim], signal.SIGKILL)
            killed.append((pids[victim], len(busy[victim]), len(finished)))
        finished.append(k)

    render_sequence(scene, sequence, FramePattern(str(tmp_path / "k-####.exr")),
                    options=RenderOptions(**SIZE), client=client, on_frame=on_frame)
    [(victim, held, before)] = killed
    assert held >= 1 and before == 0  # it died holding frames, 11 frames from the end
    assert sorted(finished) == list(FRAMES)  # each frame once: its frames were re-run
    options = RenderOptions(**SIZE)
    for k in FRAMES:  # every frame complete, valid and the same image
        exr = tmp_path / f"k-{k:04d}.exr"
        assert frame_complete(exr, None, scene_digest(scene), k, options, scene), k
        assert pixels(exr) == pixels(serial / f"f-{k:04d}.exr"), k
    assert parts(tmp_path) == []  # no half-written temporary file of the killed worker
    client.wait_for_workers(2, timeout=60)  # the nanny restarted it
    assert victim not in client.run(os.getpid).values()


def _worker_settings() -> tuple[str | None, ...]:
    import dask

    return (os.environ.get("PHONGCAST_THREADS"), os.environ.get("MALLOC_TRIM_THRESHOLD_"),
            os.environ.get("MALLOC_MMAP_THRESHOLD_"),
            dask.config.get("distributed.worker.profile.enabled"))


def test_workers_share_the_cores(client):
    # each of the 2 workers renders on its half of this process's cores (at least one), keeps
    # up to 1 GiB that its frames free and runs no profiler (the nannies hold these settings
    # for any worker they restart; this sees the workers alive when it runs)
    share = str(max(1, cores() // 2))
    expected = (share, str(1 << 30), str(1 << 25), False)
    assert list(client.run(_worker_settings).values()) == [expected] * 2


def run(*args, cwd=None):
    return subprocess.run([str(PHONGCAST), *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def test_render_frame_is_the_sequence_frame(orbit, serial, tmp_path):
    path, _, _ = orbit
    for k in (0, 7):
        exr = tmp_path / f"one-{k}.exr"
        done = run("render", path, "--frame", k, "-o", exr, "--width", 160, "--height", 120)
        assert done.returncode == 0, done.stderr
        assert f"frame {k}" in done.stdout
        assert pixels(exr) == pixels(serial / f"f-{k:04d}.exr"), k
        with OpenEXR.File(str(exr), header_only=True) as f:
            assert f.header()["phongcast/frame"] == str(k)


def test_resume_renders_exactly_the_missing_frames(orbit, tmp_path):
    path, _, _ = orbit
    pattern = str(tmp_path / "frames" / "r-####.exr")
    args = ("sequence", path, "-o", pattern, "--width", 160, "--height", 120, "--quiet")
    first = run(*args)
    assert first.returncode == 0, first.stderr
    assert "wrote 12 frames of 0 to 11" in first.stdout
    frames = {k: tmp_path / "frames" / f"r-{k:04d}.exr" for k in FRAMES}
    before = {k: (p.stat().st_mtime_ns, pixels(p)) for k, p in frames.items()}
    frames[3].unlink()
    frames[8].unlink()
    again = run(*args, "--resume")
    assert again.returncode == 0, again.stderr
    assert re.search(r"wrote 2 frames of 0 to 11 .*10 complete, skipped", again.stdout)
    for k, p in frames.items():
        mtime, data = before[k]
        assert pixels(p) == data, k
        assert (p.stat().st_mtime_ns == mtime) == (k not in (3, 8)), k


def test_resume_redoes_frames_that_do_not_match(orbit, serial, tmp_path):
    _, scene, sequence = orbit
    pattern = FramePattern(str(tmp_path / "m-####.exr"))
    for k in FRAMES:
        (tmp_path / f"m-{k:04d}.exr").write_bytes((serial / f"f-{k:04d}.exr").read_bytes())
    (tmp_path / "m-0005.exr").write_bytes((serial / "f-0006.exr").read_bytes())  # frame 6's
    whole = (serial / "f-0009.exr").read_bytes()
    (tmp_path / "m-0009.exr").write_bytes(whole[: len(whole) // 2])  # cut short
    # film's temporary name, of a writer process that is gone
    (tmp_path / f".m-0002.exr.phongcast-{gone_pid()}-0123abcd.part").write_bytes(
        b"left by a killed writer")
    done = render_sequence(scene, sequence, pattern, options=RenderOptions(**SIZE),
                           resume=True)
    assert done == [5, 9]
    for k in FRAMES:
        assert pixels(tmp_path / f"m-{k:04d}.exr") == pixels(serial / f"f-{k:04d}.exr"), k
    assert parts(tmp_path) == []
    # another size or precision is another image: nothing matches
    assert render_sequence(scene, sequence, pattern, frames=range(0, 2), resume=True,
                           options=RenderOptions(width=80, height=60)) == [0, 1]
    assert render_sequence(scene, sequence, pattern, frames=range(0, 2), resume=True,
                           options=RenderOptions(width=80, height=60,
                                                 precision="accurate")) == [0, 1]


def test_light_and_material_sweep_shades_without_tracing(tmp_path):
    """Only lights and materials change: the hit buffer is kept, and the pixels are those of
    a render of each frame alone."""
    path = tmp_path / "sweep.toml"
    path.write_text(ORBIT.replace("[sequence.orbit]\ndegrees = 360\n", ""))
    scene = load_scene(path)
    sequence = load_sequence(path, scene)
    renderer = Renderer(RenderOptions(**SIZE))
    for k in (0, 4, 11):
        frame = frame_scene(scene, sequence, k)
        result = renderer.render(frame)
        assert result.traced == (k == 0)
        alone = render(frame, RenderOptions(**SIZE))
        assert _channels(result.layers) == _channels(alone.layers), k


def main(*args) -> tuple[int, str]:
    """The CLI in this process (a subprocess costs a second of imports): status, stderr."""
    import contextlib
    import io

    from phongcast.cli import main as cli_main

    err = io.StringIO()
    with contextlib.redirect_stderr(err):
        try:
            status = cli_main([str(a) for a in args])
        except SystemExit as exit_:  # argparse's usage errors
            status = exit_.code
    return status, err.getvalue()


def test_sequence_cli_errors_are_one_line(orbit, tmp_path):
    path, _, _ = orbit
    plain = tmp_path / "plain.toml"
    plain.write_text(ORBIT.split("[sequence]")[0])
    cases = [
        (("sequence", path, "-o", tmp_path / "f.exr"), "needs one run of #"),
        (("sequence", path, "-o", tmp_path / "f-#.exr", "--frames", "5:20"),
         "sequence.frames: has frames 0 to 11; 5 to 20 is not within them"),
        (("sequence", path, "-o", tmp_path / "f-#.exr", "--frames", "x"), "FIRST:LAST"),
        (("sequence", path, "-o", tmp_path / "f-#.exr", "--workers", "2", "--scheduler",
          "tcp://127.0.0.1:1"), "not allowed with argument"),
        (("render", path, "-o", tmp_path / "f.exr", "--frame", "12"),
         "has frames 0 to 11; 12 to 12 is not within them"),
        (("sequence", plain, "-o", tmp_path / "f-#.exr"), "plain.toml: sequence: is required"),
        (("sequence", path, "-o", plain / "f-#.exr"), "cannot make its folder"),
    ]
    for args, fragment in cases:
        status, err = main(*args)
        assert status == 2, (args, err)
        assert fragment in err, (args, err)
        assert len(err.strip().splitlines()) == 1, err
    assert not list(tmp_path.glob("f*"))
