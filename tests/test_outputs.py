"""Outputs are written atomically (film.atomic_path): whatever fails while writing, no partial
file is left and an earlier file of the same name is kept byte for byte; outputs that would
overwrite an input, or that cannot be written, are refused before rendering.
"""

from __future__ import annotations

import os
import stat
import subprocess
import warnings

import OpenEXR
import pytest

import hostile
from conftest import PHONGCAST
from phongcast import RenderOptions, cli, film, render
from phongcast.film import OutputError, write_exr, write_png

SCENE = hostile.SCENE.format(mesh="tri.obj")  # a triangle under a point light
TRIANGLE = hostile.TRIANGLE_OBJ
EARLIER_EXR, EARLIER_PNG = b"an earlier EXR", b"an earlier PNG"


@pytest.fixture
def folder(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "tri.obj").write_text(TRIANGLE)
    return tmp_path


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("scene")
    (folder / "scene.toml").write_text(SCENE)
    (folder / "tri.obj").write_text(TRIANGLE)
    return render(folder / "scene.toml", RenderOptions(width=16, height=12, backend="numpy"))


def leftovers(folder) -> list:
    return sorted(p.name for p in folder.iterdir() if p.name.endswith(".part"))


def half_then(error: BaseException):
    """A writer that puts half a file where it was told to write, then fails."""

    def write(self_or_path, *args, **kwargs):
        target = next(a for a in (self_or_path, *args) if isinstance(a, str | os.PathLike))
        with open(target, "wb") as f:
            f.write(b"half a file")
        raise error

    return write


def exr_failing(monkeypatch, error: BaseException) -> None:
    monkeypatch.setattr(OpenEXR.File, "write", lambda self, path: half_then(error)(path))


def png_failing(monkeypatch, error: BaseException) -> None:
    """The PNG encoder gives half a file's bytes, then fails."""

    def chunks(rgb8, threads=None):
        yield b"half a file"
        raise error

    monkeypatch.setattr(film, "png_chunks", chunks)


@pytest.mark.parametrize("error", [RuntimeError("encoder bug"),
                                   OSError(28, "No space left on device")])
def test_exr_failure_keeps_earlier_file(tmp_path, result, monkeypatch, error):
    exr = tmp_path / "out.exr"
    exr.write_bytes(EARLIER_EXR)
    exr_failing(monkeypatch, error)
    with pytest.raises(OutputError) as caught:
        write_exr(exr, result.layers)
    assert caught.value.file == str(exr) and "cannot be written" in caught.value.message
    assert exr.read_bytes() == EARLIER_EXR
    assert leftovers(tmp_path) == []


def test_exr_failure_leaves_no_file(tmp_path, result, monkeypatch):
    exr = tmp_path / "out.exr"
    exr_failing(monkeypatch, OSError(28, "No space left on device"))
    with pytest.raises(OutputError, match="cannot be written: No space left on device"):
        write_exr(exr, result.layers)
    assert list(tmp_path.iterdir()) == []


def test_png_failure_keeps_earlier_png_and_exr(tmp_path, result, monkeypatch):
    """write_outputs is all or nothing: the EXR written before the PNG failed is not kept."""
    exr, png = tmp_path / "out.exr", tmp_path / "out.png"
    exr.write_bytes(EARLIER_EXR)
    png.write_bytes(EARLIER_PNG)
    png_failing(monkeypatch, ValueError("encoder gave up"))
    with pytest.raises(OutputError) as caught:
        result.write(exr, png)
    assert caught.value.file == str(png)
    assert "ValueError: encoder gave up" in caught.value.message
    assert exr.read_bytes() == EARLIER_EXR and png.read_bytes() == EARLIER_PNG
    assert leftovers(tmp_path) == []


def test_interrupt_while_writing(tmp_path, result, monkeypatch):
    png = tmp_path / "out.png"
    png.write_bytes(EARLIER_PNG)
    png_failing(monkeypatch, KeyboardInterrupt())
    with pytest.raises(KeyboardInterrupt):
        write_png(png, result.layers.beauty)
    assert png.read_bytes() == EARLIER_PNG
    assert leftovers(tmp_path) == []


def test_success_replaces_and_keeps_permissions(tmp_path, result):
    exr, png = tmp_path / "out.exr", tmp_path / "new.png"
    exr.write_bytes(EARLIER_EXR)
    exr.chmod(0o640)
    result.write(exr, png)
    assert exr.read_bytes()[:4] == b"v/1\x01"  # the OpenEXR magic number
    assert stat.S_IMODE(exr.stat().st_mode) == 0o640  # the earlier file's mode
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(png.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0600
    assert leftovers(tmp_path) == []


def test_symlink_output_is_written_through(tmp_path, result):
    real = tmp_path / "real.png"
    real.write_bytes(EARLIER_PNG)
    link = tmp_path / "link.png"
    link.symlink_to(real)
    write_png(link, result.layers.beauty)
    assert link.is_symlink() and real.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_missing_folder_api(tmp_path, result):
    with pytest.raises(OutputError, match="cannot be written: No such file or directory"):
        write_png(tmp_path / "nope" / "out.png", result.layers.beauty)


# The command line: refused before rendering, one line, exit 2, every file as it was.
def cli_setup(folder, name: str) -> list[str]:
    """The output arguments of each refused case, preparing what the case needs."""
    scene, mesh = folder / "scene.toml", folder / "tri.obj"
    if name == "o-is-scene":
        return ["-o", str(scene)]
    if name == "png-is-mesh":
        return ["-o", str(folder / "out.exr"), "--png", str(mesh)]
    if name == "o-links-to-scene":
        (folder / "link.exr").symlink_to(scene)
        return ["-o", str(folder / "link.exr")]
    if name == "o-hard-links-to-mesh":
        os.link(mesh, folder / "hard.exr")
        return ["-o", str(folder / "hard.exr")]
    if name == "o-is-png":  # the PNG a link to the EXR: the same file under two names
        (folder / "same.png").symlink_to(folder / "same.exr")
        return ["-o", str(folder / "same.exr"), "--png", str(folder / "same.png")]
    if name == "no-folder":
        return ["-o", str(folder / "missing" / "out.exr")]
    if name == "folder-is-file":
        (folder / "plain").write_text("a file")
        return ["-o", str(folder / "plain" / "out.exr")]
    if name == "o-is-directory":
        (folder / "dir.exr").mkdir()
        return ["-o", str(folder / "dir.exr")]
    if name in ("png-is-mtl", "png-is-texture"):  # files the OBJ names, not the scene
        mesh.write_text("mtllib tri.mtl\n" + TRIANGLE)
        (folder / "tri.mtl").write_text("newmtl m\nKd 1 0 0\nmap_Kd -s 1 1 1 wood.png\n")
        (folder / "wood.png").write_bytes(b"a texture")
        target = "tri.mtl" if name == "png-is-mtl" else "wood.png"
        return ["-o", str(folder / "out.exr"), "--png", str(folder / target)]
    if name == "o-is-gltf-image":
        (folder / "tri.gltf").write_text('{"asset": {"version": "2.0"}, "images": '
                                         '[{"uri": "tri%20tex.png"}]}')
        (folder / "tri tex.png").write_bytes(b"an image")
        scene.write_text(SCENE.replace("tri.obj", "tri.gltf"))
        return ["-o", str(folder / "tri tex.png")]
    raise AssertionError(name)


REFUSED = [
    # an output's suffix says its format: a scene or a mesh is never one
    ("o-is-scene", "argument -o/--output: must end in .exr (every layer) or .png (the beauty "
                   "as an sRGB preview), got '.toml'"),
    ("png-is-mesh", "argument --png: must end in .png (a PNG is written), got '.obj'"),
    ("o-links-to-scene", "link.exr: is an input of this render"),
    ("o-hard-links-to-mesh", "hard.exr: is an input of this render"),
    ("o-is-png", "same.png: is given as two outputs"),
    ("no-folder", "out.exr: cannot be written: no folder"),
    ("folder-is-file", "out.exr: cannot be written: {folder}/plain is a file, not a folder"),
    ("o-is-directory", "dir.exr: is a directory"),
    ("png-is-mtl", "argument --png: must end in .png (a PNG is written), got '.mtl'"),
    ("png-is-texture", "wood.png: is an input of this render"),
    ("o-is-gltf-image", "tri tex.png: is an input of this render"),
]


def snapshot(folder) -> dict[str, bytes | None]:
    return {str(p.relative_to(folder)): p.read_bytes() if p.is_file() else None
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def refused_runs(tmp_path_factory):
    """Every refused case started at once (a process takes about a second)."""
    runs = {}
    for name, _ in REFUSED:
        folder = tmp_path_factory.mktemp(name)
        (folder / "scene.toml").write_text(SCENE)
        (folder / "tri.obj").write_text(TRIANGLE)
        args = cli_setup(folder, name)
        before = snapshot(folder)
        process = subprocess.Popen([str(PHONGCAST), "render", str(folder / "scene.toml"), *args,
                                    "--width", "8", "--height", "6"],
                                   stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        runs[name] = (process, folder, before)
    yield runs
    for process, *_ in runs.values():
        if process.poll() is None:
            process.kill()


@pytest.mark.parametrize(("name", "fragment"), REFUSED)
def test_refused_output_cli(refused_runs, name, fragment):
    process, folder, before = refused_runs[name]
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 2
    assert "Traceback" not in stderr
    assert len(stderr.splitlines()) == 1, stderr
    assert stderr.startswith("phongcast: error: ") and fragment.format(folder=folder) in stderr
    assert snapshot(folder) == before  # nothing created, nothing changed


def test_write_failure_cli_is_one_line(folder, capsys, monkeypatch):
    """In-process, so that the EXR writer can be broken: one line, exit 2, files kept."""
    monkeypatch.setattr(warnings, "showwarning", warnings.showwarning)  # main() sets its own
    exr = folder / "out.exr"
    exr.write_bytes(EARLIER_EXR)
    exr_failing(monkeypatch, OSError(28, "No space left on device"))
    status = cli.main(["render", str(folder / "scene.toml"), "-o", str(exr), "--width", "8",
                       "--height", "6", "--backend", "numpy"])
    err = capsys.readouterr().err
    assert status == 2
    assert err == f"phongcast: error: {exr}: cannot be written: No space left on device\n"
    assert exr.read_bytes() == EARLIER_EXR
    assert leftovers(folder) == []


def test_companion_files(tmp_path):
    """What a mesh file names: the OBJ's library as trimesh reads it (the rest of the first
    `mtllib` line, and each word of it) and their texture maps (options before the name), a
    GLB's external buffers and images; data URIs and unreadable files name nothing."""
    from phongcast.readers.meshes import companion_files

    (tmp_path / "a.mtl").write_text("newmtl m\nMAP_KD -o 0 0 0 tex.png\nbump b.png\n")
    (tmp_path / "m.obj").write_text("mtllib a.mtl b.mtl\nMTLLIB my mats.mtl\n" + TRIANGLE)
    names = {p.name for p in companion_files(tmp_path / "m.obj")}
    assert {"a.mtl b.mtl", "a.mtl", "b.mtl", "tex.png", "b.png"} <= names, names
    (tmp_path / "nulls.gltf").write_text('{"buffers": null, "images": [null, {"uri": 3}]}')
    assert companion_files(tmp_path / "nulls.gltf") == []
    document = (b'{"asset": {"version": "2.0"}, "buffers": [{"byteLength": 4}, '
                b'{"uri": "x.bin"}], "images": [{"uri": "data:image/png;base64,AA"}, '
                b'{"uri": "im%20g.png"}]}')
    document += b" " * (-len(document) % 4)
    glb = (b"glTF" + (2).to_bytes(4, "little") + (20 + len(document)).to_bytes(4, "little")
           + len(document).to_bytes(4, "little") + b"JSON" + document)
    (tmp_path / "s.glb").write_bytes(glb)
    assert companion_files(tmp_path / "s.glb") == [tmp_path / "x.bin", tmp_path / "im g.png"]
    (tmp_path / "bad.gltf").write_text("{not json")
    assert companion_files(tmp_path / "bad.gltf") == []
    assert companion_files(tmp_path / "missing.obj") == []


def test_companion_files_follow_an_obj_that_changes(tmp_path):
    """The OBJ's library line is read once per version of the file (its size and mtime are
    the key): the OBJ rewritten names its new library, and a removed OBJ names nothing."""
    from phongcast.readers.meshes import companion_files

    obj = tmp_path / "m.obj"
    for library in ("a.mtl", "second.mtl", "a.mtl"):
        (tmp_path / library).write_text("newmtl m\n")
        obj.write_text(f"mtllib {library}\n" + TRIANGLE)
        assert [p.name for p in companion_files(obj)] == [library]
    obj.unlink()
    assert companion_files(obj) == []
