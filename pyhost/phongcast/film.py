"""Images out: a multi-layer OpenEXR file (linear float32) and an sRGB PNG preview.

Both are written atomically: into a temporary file in the destination's folder, then renamed
over it, so a failed or interrupted render leaves no partial file and keeps an earlier one.
A temporary file is named `.NAME.phongcast-PID-RANDOM.part`: one left by a writer that was
killed (SIGKILL) is removed by the next write to the same folder, once its process is gone.
"""

from __future__ import annotations

import contextlib
import contextvars
import io
import os
import re
import secrets
import signal
import stat
import threading
import warnings
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from .choices import DEFAULT_COMPRESSION
from .cores import cores
from .errors import SceneError
from .layers import Layers
from .png import png_chunks


class OutputError(SceneError):
    """An output file that could not be written; an earlier file of that name is kept."""

    def __init__(self, file: Path | str, message: str) -> None:
        super().__init__(file, "", message)


# The renames that all_or_nothing() holds back until every output of its block is written.
_pending: contextvars.ContextVar[list[tuple[Path, Path]] | None] = contextvars.ContextVar(
    "phongcast_pending_renames", default=None)


@contextlib.contextmanager
def all_or_nothing() -> Iterator[None]:
    """Outputs written by atomic_path inside the block replace their destinations only when
    the whole block succeeds: a PNG that fails does not leave a new EXR beside an old PNG."""
    pending: list[tuple[Path, Path]] = []
    token = _pending.set(pending)
    try:
        yield
        done: list[Path] = []
        try:
            with _signals_held():  # a SIGTERM between two renames waits for the second
                for tmp, path in pending:
                    _replace(tmp, path)
                    done.append(path)
        except KeyboardInterrupt as err:  # a signal held until the renames were done
            err.outputs_written = tuple(done)
            raise
    finally:
        _pending.reset(token)
        for tmp, _ in pending:
            _remove(tmp)


@contextlib.contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside `path`, renamed onto it when the block succeeds (or, inside
    all_or_nothing, when that block does). Whatever fails, the temporary file is removed and
    an earlier file at `path` is left as it was; write errors come out as OutputError."""
    target = Path(os.path.realpath(path))  # through a symlink: the user's link stays a link
    tmp = _create_beside(path, target)
    pending = _pending.get()
    try:
        try:
            yield tmp
        except OutputError:
            raise
        except OSError as err:
            raise OutputError(path, f"cannot be written: {_reason(err)}") from err
        except Exception as err:  # an encoder's own error types: say which file failed
            raise OutputError(path, f"cannot be written ({type(err).__name__}: {err})"
                              ) from err
        if pending is None:
            _replace(tmp, target, path)
        else:
            pending.append((tmp, target))
            tmp = None  # all_or_nothing renames or removes it
    finally:
        if tmp is not None:
            _remove(tmp)


_HELD_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextlib.contextmanager
def _signals_held() -> Iterator[None]:
    """SIGINT, SIGTERM and SIGHUP arriving in the block are handled when it ends, by their own
    handlers: the renames of an all_or_nothing block are never cut in two. (A signal mask
    would not do: the signal may be delivered to another thread, OpenEXR's or PoCL's, and
    Python then runs its handler on the main thread at once.)"""
    if threading.current_thread() is not threading.main_thread():
        yield  # signals are handled on the main thread only
        return
    caught: list[int] = []
    previous = {s: signal.getsignal(s) for s in _HELD_SIGNALS}
    previous = {s: h for s, h in previous.items() if h is not None}  # None: not Python's
    for signum in previous:
        signal.signal(signum, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        for signum in caught:
            signal.raise_signal(signum)


_TEMPORARY = re.compile(r"\..*\.phongcast-([0-9]+)-[0-9a-f]{8}\.part", re.S)
NAME_IN_TEMPORARY = 100  # characters of the destination's name kept in its temporary's


def output_refusal(path: Path) -> str | None:
    """Why an output must not be written at `path`, or None: an existing file that is not a
    regular one (replacing a device node, a FIFO or a socket by a file would destroy it), or
    a symbolic link on the way to it that the kernel's protected_symlinks would not follow
    (planted in a sticky world-writable folder such as /tmp by another user)."""
    planted = _planted_link(path)
    if planted is not None:
        return (f"goes through the symbolic link {planted}, owned by another user in a sticky "
                "world-writable folder; refusing to follow it")
    try:
        mode = os.stat(path).st_mode
    except (OSError, ValueError):
        return None  # missing, or unreachable: writing it says why
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):  # a directory: the caller says so
        return None
    kind = ("a FIFO" if stat.S_ISFIFO(mode) else "a character device" if stat.S_ISCHR(mode)
            else "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "not a regular file")
    return f"is {kind}; outputs replace only regular files"


MAX_LINKS = 40  # as the kernel's path walk


def _planted_link(path: Path) -> Path | None:
    """The first symbolic link on the way to `path` in a sticky world-writable folder owned
    by neither this user nor the folder's owner (fs.protected_symlinks' rule), or None."""
    here = Path("/") if os.path.isabs(path) else Path.cwd()
    todo = [p for p in str(path).split("/") if p not in ("", ".")]
    links = 0
    while todo:
        part = todo.pop(0)
        if part == "..":
            here = here.parent
            continue
        step = here / part
        try:
            info = os.lstat(step)
        except (OSError, ValueError):
            return None  # nothing further exists to follow
        if not stat.S_ISLNK(info.st_mode):
            here = step
            continue
        links += 1
        folder = os.stat(here)
        sticky = folder.st_mode & stat.S_ISVTX and folder.st_mode & stat.S_IWOTH
        if sticky and info.st_uid not in (os.geteuid(), folder.st_uid):
            return step
        target = os.readlink(step)
        if links > MAX_LINKS:
            return None  # a loop: writing it says so
        if target.startswith("/"):
            here = Path("/")
        todo = [p for p in target.split("/") if p not in ("", ".")] + todo
    return None


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except OSError:  # EPERM: it exists, as another user's
        return True
    return True


def remove_stale_temporaries(folder: Path) -> list[Path]:
    """Remove this user's temporary files of phongcast in `folder` whose writer is gone (it
    was killed before it could remove them); returns them."""
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for entry in entries:
        match = _TEMPORARY.fullmatch(entry.name)
        if match is None or int(match.group(1)) == os.getpid() or _alive(int(match.group(1))):
            continue
        try:
            info = entry.stat(follow_symlinks=False)
            if stat.S_ISREG(info.st_mode) and info.st_uid == os.geteuid():
                os.unlink(entry.path)
                removed.append(Path(entry.path))
        except OSError:
            continue  # gone already, or not ours to remove
    return removed


def _temporary_name(target: Path) -> str:
    """`.NAME.phongcast-PID-RANDOM.part`: NAME shortened (the whole must fit the folder's
    255-byte limit) and valid UTF-8 (encoders take a UTF-8 file name; a name that is not
    keeps its other bytes as escapes)."""
    name = target.name[:NAME_IN_TEMPORARY].encode("utf-8", "backslashreplace").decode()
    return f".{name}.phongcast-{os.getpid()}-{secrets.token_hex(4)}.part"


def _create_beside(path: Path, target: Path) -> Path:
    """An empty new file in the destination's folder (a rename never crosses file systems),
    with the destination's permissions if it exists, else the umask's: mkstemp's 0600 would
    make a rendered image unreadable to the user's group. Stale temporary files of earlier
    writers that were killed are removed first."""
    refused = output_refusal(path)
    if refused:
        raise OutputError(path, refused)
    remove_stale_temporaries(target.parent)
    try:
        mode = stat.S_IMODE(target.stat().st_mode)
    except OSError:
        mode = None
    for _ in range(100):
        tmp = target.parent / _temporary_name(target)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        except OSError as err:
            raise OutputError(path, f"cannot be written: {_reason(err)}") from None
        try:
            if mode is not None:
                os.fchmod(fd, mode)
        finally:
            os.close(fd)
        return tmp
    raise OutputError(path, "cannot be written: no free temporary name beside it")


def _replace(tmp: Path, target: Path, shown: Path | None = None) -> None:
    refused = output_refusal(target)  # it may have become a device or a FIFO since
    if refused:
        raise OutputError(shown or target, refused)
    try:
        os.replace(tmp, target)
    except OSError as err:
        raise OutputError(shown or target, f"cannot be written: {_reason(err)}") from None


def _remove(tmp: Path) -> None:
    with contextlib.suppress(FileNotFoundError):
        os.unlink(tmp)


def _reason(err: OSError) -> str:
    return err.strerror or str(err)


def exr_channels(layers: Layers) -> dict[str, np.ndarray]:
    """The EXR channels of the layers there are: beauty as R, G, B, A (premultiplied); each
    term as a layer `name.R/G/B`; depth `Z`; the shading normal as `N.X/Y/Z`; the world
    position as `P.X/Y/Z`; the ids as `id.object` and `id.material`; the shadow layer as
    `shadow.Y` (a grey)."""
    planes = layers.planes
    channels = {c: planes["beauty"][i] for i, c in enumerate("RGBA")}
    for term in Layers.TERMS:
        if term in planes:
            channels |= {f"{term}.{c}": planes[term][i] for i, c in enumerate("RGB")}
    if "depth" in planes:
        channels["Z"] = planes["depth"][0]
    if "normal" in planes:
        channels |= {f"N.{c}": planes["normal"][i] for i, c in enumerate("XYZ")}
    if "position" in planes:
        channels |= {f"P.{c}": planes["position"][i] for i, c in enumerate("XYZ")}
    if "id" in planes:
        channels |= {f"id.{c}": planes["id"][i] for i, c in enumerate(ID_CHANNELS)}
    if "shadow" in planes:
        channels["shadow.Y"] = planes["shadow"][0]
    # planes are contiguous float32 already: this copies nothing for the OpenCL layers
    return {name: np.ascontiguousarray(a, dtype=np.float32) for name, a in channels.items()}


ID_CHANNELS = ("object", "material")


class OutputWarning(UserWarning):
    """A value an output cannot hold as it is, changed as documented (README: --half)."""


HALF_MAX = 65504.0  # the largest finite half float


def half_channels(channels: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The colour channels (beauty, the terms, the shadow share) as half floats; depth Z, the
    normal N.*, the position P.* and the ids kept float32 (in half a depth, a normal or a
    position loses too much, and ids above 2048 are not whole). Colours above HALF_MAX would
    become infinite: they are clamped to it, with a warning. NumPy's float16 cast takes 10-15
    ms a 1920x1080 channel, on threads no faster (measured): --half trades that for bytes."""
    out, clamped = {}, 0
    for name, a in channels.items():
        if name == "Z" or name.startswith(("N.", "P.", "id.")):
            out[name] = a
            continue
        if a.max(initial=0.0) > HALF_MAX or a.min(initial=0.0) < -HALF_MAX:
            clamped += int(np.count_nonzero(np.abs(a) > HALF_MAX))
            a = np.clip(a, -HALF_MAX, HALF_MAX)
        out[name] = a.astype(np.float16)
    if clamped:
        warnings.warn(f"--half: {clamped} colour values above {HALF_MAX:g}, half's largest, "
                      "were clamped to it", OutputWarning, stacklevel=3)
    return out


def write_exr(path: Path, layers: Layers, metadata: dict[str, str] | None = None,
              matrices: dict[str, np.ndarray] | None = None, *,
              compression: str = DEFAULT_COMPRESSION, half: bool = False) -> None:
    """The layers as one EXR; `metadata` as phongcast/* strings, `matrices` as standard 4x4
    float attributes (worldToCamera, worldToNDC: OpenEXR's Python API writes a float32 4x4
    array as an m44f). compression: one of EXR_COMPRESSIONS (README: their sizes and
    times); half: colour layers as half floats (half_channels)."""
    import OpenEXR

    # Every compression but NONE works on blocks of scanlines independently: OpenEXR's
    # thread pool (off by default) compresses them on every core, 1.6x faster on two.
    # Uncompressed, or on one thread, the pool only hands the lines over (0: the calling
    # thread writes them): 9 ms of CPU less a 1280x720 frame of every layer on two threads,
    # 24 ms on one, no slower (measured, docs/cluster.md)
    threads = cores()
    OpenEXR.set_global_thread_count(0 if compression == "none" or threads == 1 else threads)
    name = "NO" if compression == "none" else compression.upper()  # OpenEXR's NO_COMPRESSION
    header = {"compression": getattr(OpenEXR, f"{name}_COMPRESSION"),
              "type": OpenEXR.scanlineimage}
    header |= {f"phongcast/{k}": str(v) for k, v in (metadata or {}).items()}
    header |= {k: np.asarray(m, dtype=np.float32) for k, m in (matrices or {}).items()}
    channels = exr_channels(layers)
    if half:
        channels = half_channels(channels)
    with atomic_path(path) as tmp, OpenEXR.File(header, channels) as exr:
        if _utf8(tmp):
            exr.write(str(tmp))
        else:  # OpenEXR opens UTF-8 names only: a folder named otherwise gets it via memory
            encoded = io.BytesIO()
            exr.write(encoded)
            tmp.write_bytes(encoded.getbuffer())


def _utf8(path: Path) -> bool:
    try:
        str(path).encode("utf-8")
    except UnicodeEncodeError:  # a byte of the name that is not UTF-8 (a surrogate escape)
        return False
    return True


def read_exr_info(path: Path) -> tuple[tuple[int, int], dict[str, str], dict[str, list[str]]]:
    """An EXR's size, its phongcast/* metadata, and its channels grouped by layer (the beauty
    R, G, B, A under "beauty")."""
    import OpenEXR

    if not path.is_file():
        raise SceneError(path, "", "no such file" if not path.exists() else "is not a file")
    try:
        with OpenEXR.File(str(path), header_only=True) as exr:
            header = dict(exr.header())
    except Exception as err:  # OpenEXR raises its own types for files it cannot read
        raise SceneError(path, "", f"is not an OpenEXR file ({err})") from None
    lo, hi = header["dataWindow"]
    size = (int(hi[0] - lo[0] + 1), int(hi[1] - lo[1] + 1))
    metadata = {k.removeprefix("phongcast/"): str(v) for k, v in header.items()
                if k.startswith("phongcast/")}
    layers: dict[str, list[str]] = {}
    for channel in header["channels"]:
        layer, _, name = channel.name.rpartition(".")
        layers.setdefault(layer or ("beauty" if name in "RGBA" else name), []).append(name)
    order = "RGBAXYZ"  # EXR lists channels alphabetically; print them as colours and axes go
    for channels in layers.values():
        channels.sort(key=lambda c: (order.index(c) if c in order else len(order), c))
    return size, metadata, layers


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """The sRGB transfer function (IEC 61966-2-1) on [0, 1]."""
    x = np.clip(linear, 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


PREVIEW_ROWS = 256  # rows encoded at a time: the float temporaries stay a few MB


def preview_rgb8(beauty: np.ndarray, exposure: float = 0.0) -> np.ndarray:
    """The beauty image scaled by 2^exposure, clamped, sRGB-encoded, 8 bits; in bands of rows,
    so that a 4K preview does not hold five image-sized float copies at once."""
    out = np.empty((*beauty.shape[:2], 3), np.uint8)
    scale = np.float32(2.0**exposure)

    def encode(row: int) -> None:
        band = beauty[row:row + PREVIEW_ROWS, :, :3].astype(np.float32) * scale
        out[row:row + PREVIEW_ROWS] = np.round(srgb_encode(band) * 255)

    # NumPy releases the GIL in its loops: the bands are encoded on every core (1920x1080
    # under load: 0.06-0.12 s against 0.07-0.23 s on one thread, measured)
    with ThreadPoolExecutor(cores()) as pool:
        list(pool.map(encode, range(0, beauty.shape[0], PREVIEW_ROWS)))
    return out


def write_png(path: Path, beauty: np.ndarray, exposure: float = 0.0) -> None:
    with atomic_path(path) as tmp:
        encode_png(tmp, beauty, exposure)


def encode_png(tmp: Path, beauty: np.ndarray, exposure: float = 0.0) -> None:
    """The preview of `beauty` as a PNG into `tmp`, a temporary file of atomic_path's."""
    with open(tmp, "wb") as out:
        out.writelines(png_chunks(preview_rgb8(beauty, exposure)))
