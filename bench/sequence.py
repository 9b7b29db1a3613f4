"""Frames per second of a turntable: one `phongcast render --frame K` process per frame, the
serial sequence (`phongcast sequence`, one process), and a 2-worker Dask LocalCluster.

    .venv/bin/python -m phongcast.bench.sequence            # 48 frames at 1280x720
    .venv/bin/python -m phongcast.bench.sequence --quick    # 6 frames at 320x180, seconds

The scene is made in code: a bumpy sphere of about 70,000 triangles (a latitude-longitude grid
with its radius displaced, the size of the Stanford bunny) on a floor, written as a PLY file
beside a TOML scene with a [sequence]: the camera orbits it once, the point light moves and the
shininess rises. Every layer is rendered and written (EXR, no PNG). One process per frame is
timed on the first `per_process` frames only (each costs a whole start-up); the other paths
render every frame, the serial one on every core of this machine, the cluster's two workers on
their share of the same cores (cluster.local_cluster).

What is measured (docs/cluster.md, "Throughput"):
- fps: frames over the seconds of the whole run (the serial path's scene loading included; the
  cluster's own start, until its workers are connected, timed apart as `startup_seconds`);
- frame_seconds, the steady state: the slope of a least-squares line through the times at
  which the frames are written, against their count, leaving out the first `warm` frames (they
  hold the one-off start of each process: the scene read, the first BVH, the kernel built or
  loaded from PoCL's cache); `warm_seconds` is the time to those first frames;
- cpu_seconds_per_frame: the processes' CPU time (user and system, every thread; for the
  cluster this process with its scheduler and nannies, and the workers) over the steady frames;
- on the cluster, from Dask's task stream: `task_seconds`, a frame's mean time on its worker
  (render and write), `wait_seconds`, a worker's mean wait between two of its tasks (what
  scheduling and the results' way back cost it), and `worker_startup_seconds`, what a worker's
  first task takes beyond the others (one-off: not a cost per frame);
- cluster_overhead_per_frame = the cluster's frame_seconds over the serial path's, minus one
  (the issue's target: at most 0.10); negative where the cluster is the faster.
Prints one JSON document.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PHONGCAST = Path(sys.executable).parent / "phongcast"  # the CLI installed beside this Python


@dataclass(frozen=True)
class Plan:
    frames: int
    width: int
    height: int
    per_process: int  # frames rendered one process each
    grid: int  # the bumpy sphere's latitude and longitude steps: 2 grid (grid - 1) triangles
    warm: int  # the first frames, left out of the steady state: at least one a worker

    def __post_init__(self) -> None:
        if not WORKERS <= self.warm < self.frames:
            raise ValueError(f"warm must be from {WORKERS} to frames - 1")


WORKERS = 2  # the cluster's
FULL = Plan(frames=48, width=1280, height=720, per_process=8, grid=187, warm=4)
QUICK = Plan(frames=6, width=320, height=180, per_process=2, grid=60, warm=2)


def bumpy_sphere(grid: int) -> tuple[np.ndarray, np.ndarray]:
    """Vertices and faces of a closed latitude-longitude sphere of 2 grid (grid - 1)
    triangles, its radius 1 + 0.08 sin(7 theta) sin(9 phi): many small, differently lit
    facets."""
    theta = np.linspace(0, math.pi, grid + 1)[1:-1]  # the poles are single vertices
    phi = np.linspace(0, 2 * math.pi, grid, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    r = 1 + 0.08 * np.sin(7 * t) * np.sin(9 * p)
    ring = np.stack([r * np.sin(t) * np.cos(p), r * np.cos(t), r * np.sin(t) * np.sin(p)],
                    axis=-1).reshape(-1, 3)
    vertices = np.vstack([[0, 1, 0], ring, [0, -1, 0]])
    rows, south = len(theta), len(vertices) - 1
    faces = []
    for j in range(grid):
        k = (j + 1) % grid
        faces.append((0, 1 + k, 1 + j))
        faces.append((south, 1 + (rows - 1) * grid + j, 1 + (rows - 1) * grid + k))
        for i in range(rows - 1):
            a, b = 1 + i * grid + j, 1 + i * grid + k
            c, d = a + grid, b + grid
            faces += [(a, b, d), (a, d, c)]
    return vertices, np.array(faces)


SCENE = """
ambient = [0.04, 0.04, 0.05]
[image]
width = {width}
height = {height}
[camera]
position = [0, 1.2, 3.6]
look_at = [0, 0.9, 0]
[materials.shiny]
diffuse = [0.7, 0.35, 0.2]
specular = 0.6
shininess = 16
[[objects]]
shape = "plane"
size = 12
[[objects]]
mesh = "bumpy.ply"
material = "shiny"
translate = [0, 1, 0]
[[lights]]
type = "point"
position = [2, 4, 3]
intensity = 14
[[lights]]
type = "directional"
direction = [1, -1, -0.5]
intensity = 0.4
[sequence]
frames = [0, {last}]
[sequence.orbit]
degrees = 360
[[sequence.keyframes]]
frame = 0
lights.0.position = [2, 4, 3]
materials.shiny.shininess = 8
[[sequence.keyframes]]
frame = {last}
lights.0.position = [-3, 4, 1]
materials.shiny.shininess = 128
"""


def write_scene(folder: Path, plan: Plan) -> tuple[Path, int]:
    import trimesh

    vertices, faces = bumpy_sphere(plan.grid)
    trimesh.Trimesh(vertices, faces, process=False).export(folder / "bumpy.ply")
    scene = folder / "turntable.toml"
    scene.write_text(SCENE.format(width=plan.width, height=plan.height, last=plan.frames - 1))
    return scene, len(faces)


def per_process(scene: Path, out: Path, frames: int) -> float:
    """Seconds for `frames` frames, one `phongcast render --frame K` each."""
    start = time.perf_counter()
    for k in range(frames):
        subprocess.run([str(PHONGCAST), "render", str(scene), "--frame", str(k), "-o",
                        str(out / f"p-{k:04d}.exr")], check=True, capture_output=True)
    return time.perf_counter() - start


class Clock:
    """The times at which frames are written (an on_frame callback), and the CPU time of this
    process and its children (the cluster's workers) when the first `warm` are."""

    def __init__(self, warm: int) -> None:
        import psutil

        self.warm, self.process = warm, psutil.Process()
        self.start = time.perf_counter()
        self.written: list[float] = []
        self.cpu_warm = 0.0

    def cpu(self) -> float:
        import psutil

        total = 0.0
        for p in [self.process, *self.process.children(recursive=True)]:
            try:
                times = p.cpu_times()
            except psutil.Error:  # gone since it was listed
                continue
            total += times.user + times.system
        return total

    def __call__(self, k: int) -> None:
        self.written.append(time.perf_counter())
        if len(self.written) == self.warm:
            self.cpu_warm = self.cpu()

    def figures(self) -> dict[str, float]:
        """The steady state: the slope of the written times against their count, after the
        warm frames (frames are written in pairs on two workers: a line through them all, not
        the first and the last, is their rate), and the CPU seconds a frame over them."""
        steady = np.array(self.written[self.warm - 1:])
        slope = np.polyfit(np.arange(len(steady)), steady, 1)[0]
        return {"frame_seconds": round(float(slope), 4),
                "warm_seconds": round(self.written[self.warm - 1] - self.start, 3),
                "cpu_seconds_per_frame": round((self.cpu() - self.cpu_warm)
                                               / (len(steady) - 1), 4)}


def task_figures(tasks: list[dict]) -> dict[str, float]:
    """From Dask's task stream: a task's mean seconds computing on its worker and a worker's
    mean wait between the end of one of its tasks and the start of its next, each worker's
    first task left out; and that first task's mean excess over the others (the worker's
    start-up: the scene read, its BVH, the OpenCL program built or loaded)."""
    by_worker: dict[str, list[tuple[float, float]]] = {}
    for task in tasks:
        for span in task["startstops"]:
            if span["action"] == "compute":
                by_worker.setdefault(task["worker"], []).append((span["start"], span["stop"]))
    firsts, computes, waits = [], [], []
    for spans in by_worker.values():
        first, *spans = sorted(spans)
        firsts.append(first[1] - first[0])
        computes += [stop - start for start, stop in spans]
        waits += [b[0] - a[1] for a, b in itertools.pairwise(spans)]
    task = float(np.mean(computes)) if computes else 0.0
    return {"task_seconds": round(task, 4),
            "wait_seconds": round(float(np.mean(waits)) if waits else 0.0, 4),
            "worker_startup_seconds": round(float(np.mean(firsts)) - task, 3)}


def written(folder: Path, prefix: str) -> int:
    """How many frames of a path are in the folder, removed once counted: the next path must not
    pay for writing back this one's gigabytes of dirty pages (the kernel throttles writers once
    they pass its dirty limit); unwritten, they go without a disk write."""
    frames = sorted(folder.glob(f"{prefix}-*.exr"))
    for frame in frames:
        frame.unlink()
    return len(frames)


def run(plan: Plan, folder: Path) -> dict[str, object]:
    from distributed import Client, get_task_stream

    from phongcast import load_scene
    from phongcast.cluster import local_cluster
    from phongcast.cores import cores
    from phongcast.frames import FramePattern
    from phongcast.readers import load_sequence
    from phongcast.sequencer import render_sequence

    scene_file, triangles = write_scene(folder, plan)
    process_seconds = per_process(scene_file, folder, plan.per_process)
    process_frames = written(folder, "p")

    serial = Clock(plan.warm)  # the serial path as `phongcast sequence` runs it: load too
    scene = load_scene(scene_file)
    render_sequence(scene, load_sequence(scene_file, scene), FramePattern(str(folder /
                                                                              "s-####.exr")),
                    on_frame=serial)
    serial_seconds = serial.written[-1] - serial.start
    serial_figures = serial.figures()
    serial_frames = written(folder, "s")

    start = time.perf_counter()
    with local_cluster(WORKERS) as cluster, Client(cluster) as client:
        client.wait_for_workers(WORKERS)
        startup = time.perf_counter() - start
        distributed = Clock(plan.warm)
        with get_task_stream(client) as stream:
            render_sequence(scene, load_sequence(scene_file, scene),
                            FramePattern(str(folder / "d-####.exr")), client=client,
                            on_frame=distributed)
        cluster_seconds = distributed.written[-1] - distributed.start
        cluster_figures = distributed.figures()  # before the workers stop
    cluster_frames = written(folder, "d")

    def fps(frames: int, seconds: float) -> float:
        return round(frames / seconds, 3)

    return {"frames": plan.frames, "width": plan.width, "height": plan.height,
            "triangles": triangles, "layers": "all", "cores": cores(),
            "per_process": {"frames": process_frames,
                            "fps": fps(plan.per_process, process_seconds),
                            "frame_seconds": round(process_seconds / plan.per_process, 4)},
            "serial": {"frames": serial_frames, "fps": fps(plan.frames, serial_seconds),
                       **serial_figures},
            f"cluster_{WORKERS}_workers": {
                "frames": cluster_frames, "fps": fps(plan.frames, cluster_seconds),
                "startup_seconds": round(startup, 3), **cluster_figures,
                **task_figures(stream.data)},
            "serial_over_per_process": round(process_seconds / plan.per_process
                                             / (serial_seconds / plan.frames), 2),
            "cluster_overhead_per_frame": round(cluster_figures["frame_seconds"]
                                                / serial_figures["frame_seconds"] - 1, 3)}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="6 frames at 320x180")
    parser.add_argument("-o", "--output", type=Path, help="also write the JSON here")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="phongcast-sequence-bench-") as tmp:
        result = run(QUICK if args.quick else FULL, Path(tmp))
    text = json.dumps(result, indent=2)
    print(text)
    if args.output is not None:
        args.output.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
