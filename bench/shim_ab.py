"""The shadow rays of several builds of the C shim, timed in one process, turn about.

    .venv/bin/python bench/shim_ab.py REV [REV ...] [--classes] [--quick] [--runs N] [--zig CMD]

Each REV's pyhost/phongcast/{embree_packets,refine,blind_spot}.c (a git revision, or WORK for
the working tree; REV+PATCH: with the git diff PATCH applied, e.g. the experiments kept in
bench/results/experiments/) is compiled with setup.py's flags by `zig cc` (--zig: the command
that runs it, default `python -m ziglang` of this interpreter; ziglang is only a build
requirement, so an installed phongcast may need another interpreter's, e.g. --zig
"/tmp/zig/bin/python -m ziglang"), and loaded beside the installed one (the ABI number must be
this installation's).
On bench/shadows.py's bumpy spheres over a floor, 1280x720 (--quick: 160x120, smaller
meshes), for 1, 4 and 16 lights (the one light is the directional one) and for the first point
and spot lights alone, `trace_shadows` runs on one thread with each build in turn, `--runs`
times; each is quoted as the median CPU time of its runs, per ray and as a ratio to the first
REV's, with the pixels whose visibility differs from the first's (0 where the rays are the same
rays). --classes: each one-light case also by class of pixel, as bench/shadows.py --classes
splits them (the sphere or the floor, blocked or open, each class's pixels traced alone).
Measures the shim alone: the BVH, the hits and the lights are the same objects for every
build; only the tracer's shim (Tracer.packets) is swapped, on the same Embree device.
"""

from __future__ import annotations

import argparse
import ast
import shlex
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from phongcast.bench.shadows import FULL, QUICK, bumpy_sphere, only, pixel_classes, shadow_scene
from phongcast.bench.workloads import KIND_CYCLE, mixed_lights

from phongcast import Light, embree
from phongcast.camera import CameraFrame
from phongcast.geometry import build_geometry
from phongcast.hits import HitBuffer, Tracer, trace_primary
from phongcast.pipeline import shadow_slots_of
from phongcast.shadows import trace_shadows
from phongcast.tables import ShadingInputs, shading_inputs

REPO = Path(__file__).resolve().parent.parent  # run from the source tree, as bench/ab.py


def setup_build() -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The shim's C sources (file names) and compiler flags, as setup.py states them: read from
    its text, which runs setup() when imported (the source tree's: only a build needs it)."""
    tree = ast.parse((REPO / "setup.py").read_text())
    flags = next(ast.literal_eval(node.value) for node in ast.walk(tree)
                 if isinstance(node, ast.Assign)
                 and any(isinstance(t, ast.Name) and t.id == "CFLAGS" for t in node.targets))
    sources = next(ast.literal_eval(node.args[1]) for node in ast.walk(tree)
                   if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "Extension")
    return tuple(Path(source).name for source in sources), tuple(flags)



@dataclass(frozen=True)
class Case:
    name: str
    lights: tuple[Light, ...]


def cases(counts: tuple[int, ...]) -> list[Case]:
    """The light counts of bench/shadows.py, then the first point and spot lights alone (the
    one light is the directional one)."""
    four = mixed_lights(len(KIND_CYCLE))
    alone = [Case(f"{kind} alone", (four[KIND_CYCLE.index(kind)],)) for kind in ("point", "spot")]
    return [Case(f"{n} light{'s' * (n > 1)}", mixed_lights(n)) for n in counts] + alone


def build(spec: str, into: Path, zig: list[str]) -> Path:
    """The shim of `spec` (REV or REV+PATCH) compiled into a new folder of `into`."""
    revision, _, patch = spec.partition("+")
    folder = into / f"shim-{len(list(into.glob('shim-*')))}"
    folder.mkdir(parents=True)
    names, flags = setup_build()
    sources = []
    for name in names:
        path = folder / name
        if revision == "WORK":
            path.write_bytes((REPO / "pyhost" / "phongcast" / name).read_bytes())
        else:
            path.write_bytes(subprocess.run(
                ["git", "-C", str(REPO), "show", f"{revision}:pyhost/phongcast/{name}"],
                capture_output=True, check=True).stdout)
        sources.append(str(path))
    if patch:  # a diff of pyhost/phongcast/*.c, applied to the flat copies
        subprocess.run(["git", "apply", "-p3", str(Path(patch).resolve())], cwd=folder,
                       check=True)
    out = folder / "shim.so"
    subprocess.run([*zig, "cc", *flags, "-shared", "-nostdlib", *sources, "-o", str(out)],
                   check=True, env={"ZIG_GLOBAL_CACHE_DIR": str(into / "zig"),
                                    "ZIG_LOCAL_CACHE_DIR": str(into / "zig"),
                                    "PATH": "/usr/bin:/bin"})
    return out


def label(spec: str) -> str:
    """REV, or REV+ and the patch's file name without its folder and suffix."""
    revision, _, patch = spec.partition("+")
    return f"{revision}+{Path(patch).stem}" if patch else revision


def cpu_seconds(fn: Callable[[], object]) -> float:
    """The process's CPU time of one call (one thread: what the call itself costs)."""
    start = time.process_time()
    fn()
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("revisions", nargs="+", metavar="REV")
    parser.add_argument("--quick", action="store_true", help="small sizes: seconds")
    parser.add_argument("--runs", type=int, default=7, help="timed runs per build and case")
    parser.add_argument("--classes", action="store_true",
                        help="also each one-light case's rays by class of pixel (the sphere "
                             "or the floor, blocked or open), each class's pixels alone")
    parser.add_argument("--zig", default=f"{sys.executable} -m ziglang",
                        help="the command that runs zig")
    args = parser.parse_args()
    plan = QUICK if args.quick else FULL
    base = embree.packet_tracer()
    if base is None:
        parser.error("the native packet tracer is unavailable")
    with tempfile.TemporaryDirectory() as tmp:
        shims = [(label(r), embree.PacketTracer(base.embree, embree.load_shim(
            build(r, Path(tmp), shlex.split(args.zig))))) for r in args.revisions]
        for subdivisions in plan.subdivisions:
            mesh = bumpy_sphere(subdivisions)
            scene = shadow_scene(mesh, 1, plan.size)
            geometry = build_geometry(scene)
            tracer = Tracer(geometry)
            frame = CameraFrame.from_camera(scene.camera, *plan.size)
            hits = trace_primary(tracer, frame)
            for case in cases(plan.lights):
                inputs = shading_inputs(scene.with_lights(case.lights), geometry)
                slots = shadow_slots_of(scene, inputs)
                parts = [(case.name, hits)]
                if args.classes and len(case.lights) == 1:
                    first = trace_shadows(tracer, hits, inputs, slots, 1)
                    parts += [(f"{case.name}: {name}", only(hits, where)) for name, where in
                              pixel_classes(hits, first, len(mesh.faces))]
                for name, part in parts:
                    compare(tracer, shims, part, inputs, slots, args.runs,
                            f"{geometry.triangle_count:>9} {name:<30}")


def compare(tracer: Tracer, shims: list[tuple[str, embree.PacketTracer]], hits: HitBuffer,
            inputs: ShadingInputs, slots: tuple[int, ...], runs: int, name: str) -> None:
    """Times trace_shadows on `hits` with each shim in turn and prints each one's median."""
    times: dict[str, list[float]] = {revision: [] for revision, _ in shims}
    seen = {}
    for revision, shim in shims:  # warm-up, and each build's answer
        tracer.packets = shim
        seen[revision] = trace_shadows(tracer, hits, inputs, slots, 1)
    for _ in range(runs):
        for revision, shim in shims:
            tracer.packets = shim
            times[revision].append(cpu_seconds(
                lambda: trace_shadows(tracer, hits, inputs, slots, 1)))
    want = seen[shims[0][0]]
    first, rays = statistics.median(times[shims[0][0]]), want.rays()
    for revision, _ in shims:
        got = seen[revision]
        differ = int(np.count_nonzero(
            ((got.bits != want.bits) | (got.traced != want.traced)).any(axis=0)))
        median = statistics.median(times[revision])
        print(f"{name} {revision:>24}: {median * 1e3:8.2f} ms, "
              f"{median / max(rays, 1) * 1e9:6.1f} ns/ray, {median / first:.3f}x the first, "
              f"{differ} pixels differ", flush=True)


if __name__ == "__main__":
    main()
