"""The frames of a sequence as Dask tasks: on a LocalCluster of worker processes, or on the
cluster of a running `dask scheduler` (docs/cluster.md).

Each task is one frame, described by a small `FrameJob` (the scene file's path and hash, the
options, the frame and its output paths). A worker process keeps the scene it loaded, with
its Renderer (meshes, BVH, OpenCL program), in a module-level cache keyed by the scene file's
path, hash and the options: its next frames of the same sequence load nothing. The worker
writes the frame itself, atomically (phongcast.film), through the same `render_frame` as the
serial path. A worker that dies costs the scheduler a re-run of the frames it held; its
half-written temporary files are removed when the run ends.

Dask is imported here only, and only when a distributed render starts: `phongcast render`
does not pay for it.
"""

from __future__ import annotations

import copy
import logging
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

from .cores import ENVIRONMENT, cores
from .errors import SceneError
from .frames import FramePattern, render_frame, scene_digest
from .model import Scene
from .options import RenderOptions
from .renderer import Renderer
from .sequence import Sequence

RETRIES = 2  # a task that raised is tried again this often (a worker lost is re-run anyway)


class FrameFailed(Exception):
    """Bad input met on a worker, as one line: SceneError does not survive pickling."""


@dataclass(frozen=True)
class FrameJob:
    """What a worker needs for one frame: everything but the scene, which it loads from
    `scene` (the same path on every machine) and checks against `digest`."""

    scene: Path
    digest: str
    options: RenderOptions
    frame: int
    exr: Path
    png: Path | None
    exposure: float


_loaded: dict[tuple[Path, str, RenderOptions], tuple[Scene, Sequence, Renderer]] = {}


def _state(job: FrameJob) -> tuple[Scene, Sequence, Renderer]:
    """The worker's scene, sequence and renderer for this job: loaded at its first frame,
    kept for the next ones (one sequence at a time: a new one replaces it)."""
    key = (job.scene, job.digest, job.options)
    if key not in _loaded:
        from .readers import load_scene, load_sequence

        scene = load_scene(job.scene)
        if scene_digest(scene) != job.digest:
            raise SceneError(job.scene, "", "differs on this worker from the client's file "
                                            "(every worker needs the same scene files at the "
                                            "same path)")
        sequence = load_sequence(job.scene, scene.with_size(job.options.width,
                                                            job.options.height))
        if sequence is None:
            raise SceneError(job.scene, "sequence", "is required to render frames")
        _loaded.clear()
        _loaded[key] = scene, sequence, Renderer(job.options)
    return _loaded[key]


def run_job(job: FrameJob) -> int:
    """A task: render and write one frame on this worker; returns the frame number."""
    try:
        scene, sequence, renderer = _state(job)
        render_frame(renderer, scene, sequence, job.frame, job.exr, job.png, job.exposure)
    except SceneError as err:
        raise FrameFailed(str(err)) from None
    return job.frame


# Dask's settings that a LocalCluster's workers start without, each measured to cost CPU on
# the cores that render (docs/cluster.md): the worker's statistical profiler (a thread that
# samples the running task's stack every 10 ms), and glibc's MALLOC_TRIM_THRESHOLD_ of 64 KiB,
# which Dask sets to hand memory back promptly. Setting it fixes glibc's mmap threshold at 128
# KiB, so that every image-sized array of every frame was a new mapping whose pages the kernel
# faulted in and zeroed again. A worker keeps instead what its frames free for its next ones:
# arrays up to 32 MiB (glibc's largest mmap threshold) come from the heap, and up to 1 GiB
# freed at its top stays there (glibc's dynamic thresholds, with the task on a thread of
# Dask's and so an arena of its own, left it faulting 1,200-2,400 pages a frame).
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": str(2**30),
                 "distributed.nanny.pre-spawn-environ.MALLOC_MMAP_THRESHOLD_": str(2**25)}


def local_cluster(workers: int):
    """A LocalCluster of `workers` processes, one frame at a time each, without a dashboard,
    quiet. They share this machine's cores: each renders on cores() // workers threads (at
    least 1; PHONGCAST_THREADS, set in its environment before anything starts its thread
    pools), rather than every worker starting threads for every core."""
    import dask
    from distributed import LocalCluster

    share = {ENVIRONMENT: str(max(1, cores() // workers))}
    with dask.config.set(WORKER_CONFIG):
        # a copy for the nannies, which give it to every worker they start (a restarted one
        # too): their own would follow this process's config once the block has ended
        config = copy.deepcopy(dask.config.config)
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                            dashboard_address=None, silence_logs=logging.ERROR, env=share,
                            config=config)


def render_distributed(client, scene: Scene, frames: Iterable[int], exr: FramePattern,
                       png: FramePattern | None, options: RenderOptions,
                       exposure: float = 0.0, on_frame: Callable[[int], None] | None = None
                       ) -> None:
    """Render `frames` as tasks on the cluster of a distributed.Client; `on_frame(k)` as each
    frame is written (in the order they finish). The first frame that fails cancels the rest
    and raises SceneError."""
    from distributed import as_completed

    if scene.path is None:
        raise SceneError(None, "", "a distributed render needs a scene file: workers load it")
    path = scene.path.resolve()
    digest = scene_digest(scene)
    jobs = [FrameJob(path, digest, options, k, exr.path(k).resolve(),
                     png.path(k).resolve() if png else None, exposure) for k in frames]
    futures = client.map(run_job, jobs, pure=False, retries=RETRIES)  # a new key each
    try:
        for future in as_completed(futures):
            if future.status == "error":
                error = future.exception()
                if isinstance(error, FrameFailed):
                    raise SceneError(None, "", str(error))
                raise error
            if on_frame is not None:
                on_frame(future.result())
    finally:
        client.cancel(futures)
