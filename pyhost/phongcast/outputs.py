"""A render's outputs: the checks made before any work (never over an input, nor over each
other, only where they can be written) and the EXR and PNG written side by side, all or
nothing (film.py writes each file atomically)."""

from __future__ import annotations

import contextlib
import contextvars
import functools
import os
import threading
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .choices import DEFAULT_COMPRESSION, EXR_COMPRESSIONS
from .errors import SceneError
from .film import all_or_nothing, atomic_path, encode_png, output_refusal, write_exr
from .layers import Layers
from .model import Mesh, Scene
from .readers.meshes import companion_files


def check_outputs(scene: Scene, *outputs: Path | None, inputs: tuple[Path, ...] = ()) -> None:
    """Refuse, before rendering, outputs that would overwrite an input (the scene, its meshes
    and the files they name, the other `inputs`, such as lights files) or cannot be written."""
    meshes = list(dict.fromkeys(o.mesh for o in scene.objects
                                if o.mesh is not None and not isinstance(o.mesh, Mesh)))
    own = [scene.path] if scene.path is not None else []
    inputs = [*own, *meshes, *(f for m in meshes for f in companion_files(m)), *inputs]
    given = [out for out in outputs if out is not None]
    for i, out in enumerate(given):
        if any(_same_file(out, path) for path in inputs):
            raise SceneError(out, "", "is an input of this render; refusing to overwrite it")
        if any(_same_file(out, other) for other in given[:i]):
            raise SceneError(out, "", "is given as two outputs; each needs its own file")
        refused = output_refusal(out)
        if refused:
            raise SceneError(out, "", refused)
        folder = out.parent
        if folder.exists() and not folder.is_dir():
            raise SceneError(out, "", f"cannot be written: {folder} is a file, not a folder")
        if not folder.is_dir():
            raise SceneError(out, "", f"cannot be written: no folder {folder}")
        if not os.access(folder, os.W_OK):
            raise SceneError(out, "", f"cannot be written: folder {folder} is not writable")
        if out.is_dir():
            raise SceneError(out, "", "is a directory")


def _same_file(a: Path, b: Path) -> bool:
    """The same file by name or through a link (symbolic or hard)."""
    try:
        if a.resolve() == b.resolve():
            return True
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except (OSError, RuntimeError, ValueError):  # a symlink loop, a NUL in a name
        return False


def write_outputs(layers: Layers, exr: Path | None, png: Path | None, exposure: float,
                  metadata: dict[str, str], matrices: dict[str, np.ndarray],
                  compression: str = DEFAULT_COMPRESSION, half: bool = False
                  ) -> dict[str, float]:
    """The EXR of `layers` (None: none) with its metadata and camera matrices, and the PNG
    preview of the beauty (None: none), side by side on two threads; the seconds of each
    (`exr`, `png`) and of both (`write`). A failure leaves no new file and keeps the old
    ones."""
    if compression not in EXR_COMPRESSIONS:
        raise ValueError(f"compression must be one of {EXR_COMPRESSIONS}, got "
                         f"{compression!r}")
    start = time.perf_counter()
    seconds: dict[str, float] = {}
    # A failed PNG leaves the earlier EXR too. The PNG's temporary file is made here, on
    # the caller's thread, and removed here if anything fails or is interrupted: the
    # thread that encodes into it is a daemon, which a signal does not wait for.
    with all_or_nothing(), contextlib.ExitStack() as stack:
        side = None
        if png is not None:  # NumPy and zlib release the GIL, as OpenEXR does
            tmp = stack.enter_context(atomic_path(png))
            side = _Timed(seconds, "png", encode_png, tmp, layers.beauty, exposure)
            side.start()
        try:
            if exr is not None:
                _Timed(seconds, "exr", functools.partial(
                    write_exr, compression=compression, half=half), exr, layers,
                       metadata, matrices).run()
        finally:
            if side is not None:
                side.join()
    return seconds | {"write": time.perf_counter() - start}


class _Timed:
    """A call timed into seconds[name]: run() on this thread, or start()ed on a thread of its
    own (in this context, so that all_or_nothing holds back its rename too) and join()ed,
    which re-raises its error."""

    def __init__(self, seconds: dict[str, float], name: str, fn: Callable[..., object],
                 *args: object) -> None:
        self.seconds, self.name, self.fn, self.args = seconds, name, fn, args
        self.error: BaseException | None = None
        self.thread: threading.Thread | None = None

    def start(self) -> None:
        context = contextvars.copy_context()
        self.thread = threading.Thread(target=context.run, args=(self._caught,), daemon=True)
        self.thread.start()

    def run(self) -> None:
        start = time.perf_counter()
        try:
            self.fn(*self.args)
        finally:
            self.seconds[self.name] = time.perf_counter() - start

    def _caught(self) -> None:
        try:
            self.run()
        except BaseException as err:  # re-raised by join(), on the caller's thread
            self.error = err

    def join(self) -> None:
        # In short waits: a signal the kernel delivers to another thread (OpenEXR's, PoCL's)
        # interrupts no wait of this one, and Python runs its handler when this thread wakes
        while self.thread is not None and self.thread.is_alive():
            self.thread.join(0.05)
        if self.error is not None:
            raise self.error
