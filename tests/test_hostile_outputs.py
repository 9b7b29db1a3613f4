"""Hostile outputs and faults (issue 13, items 1, 8, 9, 10 and 11): outputs onto device
nodes, FIFOs and sockets; symbolic links planted in sticky folders; temporary files left by
killed writers; signals; the process's own streams; odd option values and names. Devices are
made with mknod in the test's own folder (as root); no test names a real /dev node as an
output."""

from __future__ import annotations

import os
import signal
import socket
import stat
import subprocess
import sys
import warnings

import OpenEXR
import pytest

from conftest import PHONGCAST, gone_pid
from hostile import (
    ROOT,
    TRIANGLE_OBJ,
    finish,
    launch,
    needs_root,
    one_line_error,
    render,
    scene_with,
    snapshot,
)
from phongcast import RenderOptions, cli
from phongcast import render as render_api
from phongcast.film import OutputError, remove_stale_temporaries, write_png

EXR_MAGIC, PNG_MAGIC = b"v/1\x01", b"\x89PNG"


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "m.obj").write_text(TRIANGLE_OBJ)
    scene_with(tmp_path, "m.obj")
    return tmp_path


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    (folder / "m.obj").write_text(TRIANGLE_OBJ)
    return render_api(scene_with(folder, "m.obj"), RenderOptions(width=8, height=6,
                                                                 backend="numpy"))


def temporaries(folder) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


# ---- 1. an existing output that is not a regular file is refused --------------------------

def special(folder, kind: str, suffix: str = ".exr"):
    """A special file named as an output may be (.exr, .png), so that it is refused for what
    it is, not for its name."""
    path = folder / f"{kind}{suffix}"
    if kind == "char-device":  # as /dev/full (1, 7), made here
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        server = socket.socket(socket.AF_UNIX)
        server.bind(str(path))
        server.close()  # the socket file stays
    return path


KINDS = [pytest.param("char-device", marks=needs_root), "fifo", "socket"]
NAMED = {"char-device": "a character device", "fifo": "a FIFO", "socket": "a socket"}


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("option", ["-o", "--png"])
def test_special_output_is_refused(folder, kind, option):
    target = special(folder, kind, ".exr" if option == "-o" else ".png")
    args = [target] if option == "-o" else [folder / "out.exr", "--png", target]
    before = snapshot(folder)
    status, _, err = render(folder / "scene.toml", *args)
    one_line_error(status, err, f"{target}: is {NAMED[kind]}; outputs replace only regular "
                                "files")
    assert snapshot(folder) == before  # the node is still there, as it was


@pytest.mark.parametrize("kind", KINDS)
def test_special_output_is_refused_by_the_api(folder, result, kind):
    target = special(folder, kind)
    mode = target.lstat().st_mode
    with pytest.raises(OutputError, match="outputs replace only regular files"):
        write_png(target, result.layers.beauty)
    assert target.lstat().st_mode == mode and temporaries(folder) == []


def test_symlink_to_a_special_file_is_refused(folder):
    fifo = special(folder, "fifo")
    (folder / "link.exr").symlink_to(fifo)
    status, _, err = render(folder / "scene.toml", folder / "link.exr")
    one_line_error(status, err, "link.exr: is a FIFO")
    assert stat.S_ISFIFO(fifo.lstat().st_mode)


def test_own_stdout_as_output_is_refused_before_rendering(folder, tmp_path):
    """`-o /dev/stdout` rendered first, then failed: now the name is refused (an output ends
    in .exr or .png), and a link to the process's own stdout (a pipe, here as
    /proc/self/fd/1) named like an output is refused with the other output checks."""
    status, out, err = render(folder / "scene.toml", "/proc/self/fd/1")
    one_line_error(status, err, "must end in .exr (every layer) or .png")
    assert out == ""
    link = tmp_path / "stdout.exr"
    link.symlink_to("/proc/self/fd/1")
    status, out, err = render(folder / "scene.toml", link)
    one_line_error(status, err, "stdout.exr: is a FIFO; outputs replace only regular")
    assert out == ""


# ---- 8. symbolic links planted in a sticky world-writable folder --------------------------

@pytest.fixture
def sticky(tmp_path):
    """A folder like /tmp: world-writable and sticky, owned by this user (root)."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    folder.chmod(0o1777)
    return folder


OTHER_USER = 54321


@needs_root
@pytest.mark.parametrize("where", ["output", "folder"])
def test_planted_symlink_is_not_followed(folder, sticky, where):
    """Another user's link in the sticky folder, to a file of ours: as protected_symlinks
    refuses to follow it for open(), the output is refused and the file kept."""
    victim = folder / "precious.exr"
    victim.write_bytes(b"keep me")
    if where == "output":
        link = sticky / "out.exr"
        link.symlink_to(victim)
        out = link
    else:  # a link to our folder, planted in the sticky one, as a folder of the path
        link = sticky / "dir"
        link.symlink_to(folder)
        out = link / "precious.exr"
    os.lchown(link, OTHER_USER, OTHER_USER)
    status, _, err = render(folder / "scene.toml", out)
    one_line_error(status, err, f"goes through the symbolic link {link}, owned by another user")
    assert victim.read_bytes() == b"keep me"


@needs_root
def test_own_symlink_in_sticky_folder_is_followed(folder, sticky):
    """The link of the folder's owner (or one's own) is followed, as the kernel does."""
    target = folder / "mine.exr"
    (sticky / "out.exr").symlink_to(target)
    status, _, err = render(folder / "scene.toml", sticky / "out.exr")
    assert status == 0, err
    assert target.read_bytes()[:4] == EXR_MAGIC and (sticky / "out.exr").is_symlink()


# ---- 9. temporary files: recognisable names, stale ones removed, SIGHUP -------------------

def test_temporary_name_says_whose_it_is(folder, result, monkeypatch):
    from phongcast import film

    seen = []
    real_encode = film.encode_png
    monkeypatch.setattr(film, "encode_png",
                        lambda tmp, *a, **k: (seen.append(os.path.basename(tmp)),
                                              real_encode(tmp, *a, **k)))
    write_png(folder / "out.png", result.layers.beauty)
    name, = seen
    assert name.startswith(".out.png.phongcast-") and name.endswith(".part")
    pid, _, random = name.removeprefix(".out.png.phongcast-").removesuffix(".part").partition("-")
    assert int(pid) == os.getpid() and len(random) == 8
    assert temporaries(folder) == []


def test_stale_temporaries_of_gone_writers_are_removed(folder, result):
    """A SIGKILLed writer's temporary goes at the next write to its folder; a live writer's,
    another user's and other programs' files stay."""
    dead = f".out.exr.phongcast-{gone_pid()}-0123abcd.part"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = f".out.exr.phongcast-{sleeper.pid}-0123abcd.part"
        foreign = ".out.exr.0123abcd.part"  # the old naming, or another program's
        for name in (dead, live, foreign):
            (folder / name).write_bytes(b"partial")
        if ROOT:
            theirs = f".x.phongcast-{gone_pid()}-89abcdef.part"
            (folder / theirs).write_bytes(b"partial")
            os.chown(folder / theirs, OTHER_USER, OTHER_USER)
        write_png(folder / "out.png", result.layers.beauty)
        left = temporaries(folder)
        assert dead not in left and live in left and foreign in left
        if ROOT:
            assert theirs in left
    finally:
        sleeper.kill()
        sleeper.wait()


def test_remove_stale_temporaries_in_a_missing_folder(tmp_path):
    assert remove_stale_temporaries(tmp_path / "missing") == []


def killed_writer(folder, sig: signal.Signals):
    """A render killed by `sig` while it writes (its PNG encoder made slow by a wrapper
    module): its exit status and stderr, and what it left."""
    (folder / "slow.py").write_text(
        "import sys, threading, time\nfrom phongcast import film\nreal = film.png_chunks\n"
        "def joining():\n"  # the main thread waits for this one: the EXR is written
        "    frame = sys._current_frames()[threading.main_thread().ident]\n"
        "    while frame is not None and (frame.f_code.co_name, frame.f_code.co_filename[-10:])"
        " != ('join', 'outputs.py'):\n"
        "        frame = frame.f_back\n"
        "    return frame is not None\n"
        "def chunks(*a, **k):\n    yield from real(*a, **k)\n"
        "    while not joining():\n        time.sleep(0.01)\n"
        "    print('WRITING', flush=True)\n    time.sleep(60)\n"
        "film.png_chunks = chunks\n"
        "from phongcast.cli import main\nsys.exit(main(sys.argv[1:]))\n")
    process = subprocess.Popen([sys.executable, str(folder / "slow.py"), "render",
                                str(folder / "scene.toml"), "-o", str(folder / "out.exr"),
                                "--png", str(folder / "out.png"), "--width", "8", "--height",
                                "6", "--backend", "numpy", "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert process.stdout.readline() == "WRITING\n"  # inside the PNG's write, EXR written
    process.send_signal(sig)
    _, err = process.communicate(timeout=120)
    return process.returncode, err


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGTERM, 143), (signal.SIGHUP, 129),
                                             (signal.SIGINT, 130)],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
def test_signal_while_writing_cleans_up(folder, sig, status):
    (folder / "out.exr").write_bytes(b"an earlier EXR")
    (folder / "out.png").write_bytes(b"an earlier PNG")
    code, err = killed_writer(folder, sig)
    assert code == status, err
    assert err == "phongcast: interrupted; no file was left half-written\n"
    assert (folder / "out.exr").read_bytes() == b"an earlier EXR"
    assert (folder / "out.png").read_bytes() == b"an earlier PNG"
    assert temporaries(folder) == []


def test_sigkill_leftovers_go_with_the_next_write(folder):
    code, _ = killed_writer(folder, signal.SIGKILL)
    assert code == -signal.SIGKILL
    left = temporaries(folder)
    assert len(left) == 2 and all(".phongcast-" in name for name in left)  # EXR and PNG
    status, _, err = render(folder / "scene.toml", folder / "again.exr")
    assert status == 0, err
    assert temporaries(folder) == []


# ---- 10. a signal between the EXR's rename and the PNG's ----------------------------------

def test_signal_between_the_renames_leaves_a_consistent_pair(folder, capsys, monkeypatch):
    """SIGTERM right after the EXR's rename: it is handled once the PNG is renamed too, and
    the message says both were written."""
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)  # main() sets its own
    exr, png = folder / "out.exr", folder / "out.png"
    exr.write_bytes(b"an earlier EXR")
    png.write_bytes(b"an earlier PNG")
    real_replace = os.replace

    def replace_then_terminated(src, dst):
        real_replace(src, dst)
        if str(dst) == str(exr):
            os.kill(os.getpid(), signal.SIGTERM)

    monkeypatch.setattr(os, "replace", replace_then_terminated)
    status = cli.main(["render", str(folder / "scene.toml"), "-o", str(exr), "--png",
                       str(png), "--width", "8", "--height", "6", "--backend", "numpy",
                       "--quiet"])
    err = capsys.readouterr().err
    assert status == 143
    assert exr.read_bytes()[:4] == EXR_MAGIC and png.read_bytes()[:4] == PNG_MAGIC
    assert err == (f"phongcast: interrupted; {exr} and {png} written in full before it; no "
                   "file was left half-written\n")
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL  # put back
    assert temporaries(folder) == []


# ---- 11. the smaller ones -----------------------------------------------------------------

@pytest.mark.parametrize("value", ["1e300", "inf", "nan", "0", "-1"])
def test_memory_budget_out_of_range(folder, value):
    status, _, err = render(folder / "scene.toml", folder / "out.exr", "--memory-budget",
                            value)
    assert status == 2 and "Traceback" not in err and len(err.splitlines()) == 1, err
    assert "--memory-budget: must be a number of GiB above 0, at most 1048576" in err


def test_read_only_cache_folder_is_named(folder):
    """PoCL offers no device when it cannot make its kernel cache (a read-only HOME; as root,
    a HOME that is a file): say that, not "no OpenCL platform"."""
    home = folder / "home-is-a-file"
    home.write_text("")
    env = {k: v for k, v in os.environ.items() if k not in ("POCL_CACHE_DIR", "XDG_CACHE_HOME")}
    env["HOME"] = str(home)
    cache = f"{home}/.cache/pocl/kcache"
    status, _, err = finish(launch("render", folder / "scene.toml", "-o", folder / "out.exr",
                                   "--width", 8, "--height", 6, env=env))
    one_line_error(status, err, f"PoCL's kernel cache folder {cache} cannot be made or "
                                "written (Not a directory)")
    assert "set POCL_CACHE_DIR to a writable folder" in err
    status, out, _ = finish(launch("devices", env=env))
    assert status == 1 and cache in out


def test_huge_unknown_key_is_a_short_line(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text("k" * 10_000_000 + " = 1\n[camera]\nposition = [0, 0, 4]\n")
    status, _, err = render(scene, tmp_path / "out.exr")
    one_line_error(status, err, "characters ...]")
    assert len(err) < 2100 and err.rstrip().endswith("kkk: unknown key (the keys here are "
                                                     "ambient, background, camera, image, "
                                                     "lights, materials, objects, sequence, "
                                                     "shadows)")


def with_stderr_closed(*args) -> subprocess.CompletedProcess:
    return subprocess.run(["sh", "-c", 'exec "$0" "$@" 2>&-', str(PHONGCAST), *map(str, args)],
                          capture_output=True, timeout=120)


def test_bad_input_with_stderr_closed_exits_2(tmp_path):
    (tmp_path / "bad.toml").write_text("[camera\n")
    process = with_stderr_closed("render", tmp_path / "bad.toml", "-o", tmp_path / "o.exr")
    assert process.returncode == 2, process.stdout


def test_render_with_stderr_closed_succeeds(folder):
    """No stderr for the warnings and the progress bar: the render still succeeds."""
    (folder / "m.obj").write_text("mtllib gone.mtl\n" + TRIANGLE_OBJ)  # a warning to give
    process = with_stderr_closed("render", folder / "scene.toml", "-o", folder / "o.exr",
                                 "--width", 8, "--height", 6, "--backend", "numpy")
    assert process.returncode == 0, process.stdout
    assert (folder / "o.exr").read_bytes()[:4] == EXR_MAGIC


@pytest.mark.parametrize("stdout", [pytest.param("full-device", marks=needs_root),
                                    "closed-pipe"])
def test_stats_to_a_failing_stdout(folder, stdout):
    """--stats onto a full device (mknod'd as /dev/full) or a pipe nobody reads: one line,
    exit 2, the outputs written."""
    if stdout == "full-device":
        os.mknod(folder / "full", stat.S_IFCHR | 0o666, os.makedev(1, 7))
        sink = open(folder / "full", "wb")  # noqa: SIM115
        writer = None
    else:
        reader, writer = os.pipe()
        os.close(reader)
        sink = writer
    try:
        process = subprocess.run([str(PHONGCAST), "render",
                                  str(folder / "scene.toml"), "-o", str(folder / "out.exr"),
                                  "--width", "8", "--height", "6", "--backend", "numpy",
                                  "--stats"], stdout=sink, stderr=subprocess.PIPE, text=True,
                                 timeout=120)
    finally:
        sink.close() if writer is None else os.close(writer)
    reason = "No space left on device" if stdout == "full-device" else "Broken pipe"
    one_line_error(process.returncode, process.stderr,
                   f"phongcast: error: standard output: cannot be written: {reason}")
    assert (folder / "out.exr").read_bytes()[:4] == EXR_MAGIC


def test_names_that_are_not_utf8(tmp_path):
    """A scene, an output and an output's folder whose names are not valid UTF-8 render, and
    are written where they were named (the EXR records the scene's name with the odd byte
    escaped)."""
    folder = os.fsencode(tmp_path)
    (tmp_path / "m.obj").write_text(TRIANGLE_OBJ)
    scene = scene_with(tmp_path, "m.obj")
    odd_scene = folder + b"/sc\xffene.toml"
    os.rename(scene, odd_scene)
    odd_out = folder + b"/out\xfe.exr"
    status, out, err = render(odd_scene, odd_out)
    assert status == 0, err
    with open(odd_out, "rb") as f:
        assert f.read(4) == EXR_MAGIC
    with OpenEXR.File(_readable(odd_out), header_only=True) as exr:
        assert exr.header()["phongcast/scene"] == f"{tmp_path}/sc\\xffene.toml"
    assert "out\\udcfe.exr" in out  # the name printed with its odd byte escaped
    odd_folder = folder + b"/folder\xfd"
    os.mkdir(odd_folder)
    status, _, err = render(odd_scene, odd_folder + b"/out.exr", "--png",
                            odd_folder + b"/out.png")
    assert status == 0, err
    with open(odd_folder + b"/out.exr", "rb") as exr, open(odd_folder + b"/out.png", "rb") as png:
        assert exr.read(4) == EXR_MAGIC and png.read(4) == PNG_MAGIC


def _readable(path: bytes) -> str:
    """A UTF-8 name for OpenEXR to open: a link to the file."""
    link = path.rsplit(b"/", 1)[0] + b"/readable.exr"
    os.symlink(path, link)
    return os.fsdecode(link)
