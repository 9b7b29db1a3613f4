"""A sequence's frames rendered where they are asked for: serially in this process (frames.py)
or as Dask tasks (cluster.py, imported only then), with --resume's skipping of complete frames."""

from __future__ import annotations

import contextlib
from collections.abc import Callable

from .errors import FieldError, SceneError
from .frames import FramePattern, frame_complete, remove_leftovers, render_serial, scene_digest
from .model import Scene
from .options import RenderOptions
from .sequence import Sequence

CONNECT_SECONDS = 30  # how long to wait for a scheduler to answer


def render_sequence(scene: Scene, sequence: Sequence, exr: FramePattern,
                    png: FramePattern | None = None, *, frames: range | None = None,
                    options: RenderOptions | None = None, exposure: float = 0.0,
                    workers: int | None = None, scheduler: str | None = None, client=None,
                    resume: bool = False, on_frame: Callable[[int], None] | None = None
                    ) -> list[int]:
    """Render the sequence's frames (or `frames`, within its range) to the EXR pattern (and
    the PNG one): serially in this process by default; as Dask tasks on a LocalCluster of
    `workers` processes, on the cluster of the scheduler at `scheduler`, or through a
    distributed.Client given as `client`. With `resume`, frames that exist complete are
    skipped. `on_frame(k)` as each frame is done: written, or found complete by `resume`.
    Returns the frames rendered, in order."""
    options = RenderOptions() if options is None else options
    if frames is None:
        frames = sequence.frames
    else:
        try:
            sequence.subrange(frames.start, frames.stop - 1)
        except FieldError as err:
            raise err.at(scene.path, "sequence") from None
    digest = scene_digest(scene)
    todo = []
    for k in frames:
        if resume and frame_complete(exr.path(k), png.path(k) if png else None, digest, k,
                                     options, scene):
            if on_frame is not None:
                on_frame(k)
        else:
            todo.append(k)
    outputs = [p for k in frames for p in (exr.path(k), png.path(k) if png else None)]
    try:
        if todo and client is None and workers is None and scheduler is None:
            render_serial(scene, sequence, todo, exr, png, options, exposure, on_frame)
        elif todo:
            _render_on_cluster(scene, todo, exr, png, options, exposure, on_frame, workers,
                               scheduler, client)
    finally:
        remove_leftovers(outputs)
    return todo


def _render_on_cluster(scene: Scene, todo: list[int], exr: FramePattern,
                       png: FramePattern | None, options: RenderOptions, exposure: float,
                       on_frame: Callable[[int], None] | None, workers: int | None,
                       scheduler: str | None, client) -> None:
    from .cluster import local_cluster, render_distributed

    if client is not None:
        render_distributed(client, scene, todo, exr, png, options, exposure, on_frame)
        return
    from distributed import Client

    with contextlib.ExitStack() as stack:
        if scheduler is None:
            cluster = stack.enter_context(local_cluster(workers or 1))
            client = stack.enter_context(Client(cluster))
        else:
            try:
                client = stack.enter_context(Client(scheduler, timeout=CONNECT_SECONDS))
            except OSError as err:  # no scheduler there, or not in time
                raise SceneError(None, "--scheduler", f"cannot reach a Dask scheduler at "
                                                      f"{scheduler}: {err}") from None
        render_distributed(client, scene, todo, exr, png, options, exposure, on_frame)
