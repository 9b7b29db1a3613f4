"""`phongcast bench`: every shading method on the same hit buffers, in one run.

Each method is timed as the median of repeated runs after a warm-up (the warm-up builds the
OpenCL program, so no compilation is timed); its error is measured against the float64
reference of the same hit buffer; its time is also quoted as a multiple of the memory floor
measured in the same run. Results go to DIR/bench.json (schema.py) and DIR/*.png (charts.py).
"""

from __future__ import annotations

import json
import os
import platform
import re
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import numpy as np

from phongcast.accuracy import contract_error, contract_floor
from phongcast.camera import CameraFrame
from phongcast.film import write_exr, write_png
from phongcast.geometry import build_geometry
from phongcast.hits import BAND_ROWS, HitBuffer, Tracer, trace_primary
from phongcast.layers import Layers
from phongcast.pipeline import opencl_shader
from phongcast.progress import Progress

from . import schema
from .meshfiles import write_torus_scene
from .methods import MemoryFloor, Method, all_methods
from .workloads import KIND_CYCLE, Workload, covering_scene, trace

Size = tuple[int, int]
PER_PIXEL = {"shade", "floor", "trace", "raygen", "pack"}  # stages whose time goes with pixels
SCENES = Path(__file__).resolve().parent.parent / "scenes"  # the shipped scenes
STAGE_SCENES = ("lights.toml", "default.toml")  # and the benchmark's own 70k-triangle mesh
# a whole `phongcast render` process, stage after stage as --stats reports them; "other" is
# what the process's wall time has beyond them (the stats' own clock ticks, thread starts)
WHOLE = ("startup", "imports", "scene", "opencl", "load", "bvh", "rays", "trace", "compile",
         "touch", "shade", "write", "other")
BESIDE = ("exr", "png")  # side by side in the write stage
LOSSLESS = ("none", "rle", "zips", "zip", "piz")  # of choices.EXR_COMPRESSIONS
PHONGCAST = Path(sys.executable).parent / "phongcast"  # the CLI installed beside this Python


@dataclass(frozen=True)
class Plan:
    """What one run measures."""

    repeats: int  # timed runs per OpenCL measurement, after one warm-up
    numpy_repeats: int  # the NumPy methods take seconds a run
    methods_size: Size
    sizes: tuple[Size, ...]
    lights: tuple[int, ...]
    lights_size: Size
    shininess: tuple[float, ...]
    shininess_size: Size
    subdivisions: tuple[int, ...]  # icosphere: 20 x 4^s triangles
    mesh_size: Size
    stages_sizes: tuple[Size, ...]
    stages_repeats: int  # warm processes per scene and size, after a cold one


FULL = Plan(repeats=11, numpy_repeats=3, methods_size=(1920, 1080),
            sizes=((320, 240), (640, 480), (1280, 720), (1920, 1080), (3840, 2160)),
            lights=(1, 4, 16, 64), lights_size=(640, 480),
            shininess=(1, 10, 32, 100, 1000, 10000), shininess_size=(640, 480),
            subdivisions=(3, 5, 7, 8), mesh_size=(1920, 1080),
            stages_sizes=((1280, 720), (1920, 1080), (3840, 2160)), stages_repeats=3)
QUICK = Plan(repeats=3, numpy_repeats=1, methods_size=(320, 240),
             sizes=((160, 120), (320, 240)), lights=(1, 4), lights_size=(160, 120),
             shininess=(1, 32, 1000, 10000), shininess_size=(160, 120), subdivisions=(3, 5),
             mesh_size=(320, 240), stages_sizes=((160, 120),), stages_repeats=1)


SETTLE_S = 0.25  # Embree's TBB and NumPy's OpenBLAS workers spin a while after their work


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int = 1,
                   settle: bool = True) -> float:
    """The median of `repeats` timed calls after `warmup` untimed ones. It first waits for
    the thread pools of the previous measurement to go idle (unless not `settle`: for calls
    of about a millisecond, which the pause would time on an idling core): spinning, they
    slowed the next method by up to 2x (measured)."""
    if settle:
        time.sleep(SETTLE_S)
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def kinds_label(count: int) -> str:
    kinds = [KIND_CYCLE[i % len(KIND_CYCLE)] for i in range(count)]
    return " ".join(f"{kinds.count(k)} {k}" for k in ("directional", "point", "spot")
                    if kinds.count(k))


def row(sweep: str, method: str, stage: str, seconds: float, repeats: int, *,
        work: Workload | None = None, width: int | None = None, height: int | None = None,
        triangles: int | None = None, threads: int | None = None,
        errors: tuple[float, float] | None = None, floor: float | None = None,
        layers: str | None = None, scene: str | None = None, size: int | None = None
        ) -> dict:
    if work is not None:
        width, height = work.hits.width, work.hits.height
        triangles = work.geometry.triangle_count
        scene = work.scene.path.name
    pixels = width * height if width and height else None
    lights = len(work.scene.lights) if work is not None else None
    shininess = None
    if work is not None and len(work.inputs.materials) > 1:
        shininess = float(work.scene.materials["sphere"].shininess)
    return {"sweep": sweep, "method": method, "stage": stage, "width": width, "height": height,
            "pixels": pixels, "lights": lights,
            "light_kinds": kinds_label(lights) if lights else None, "shininess": shininess,
            "scene": scene, "triangles": triangles, "threads": threads, "layers": layers,
            "repeats": repeats,
            "median_s": seconds,
            "mpix_s": pixels / seconds / 1e6 if pixels and seconds > 0 and stage in PER_PIXEL
            else None,
            "max_rel_error": errors[0] if errors else None,
            "rms_error": errors[1] if errors else None,
            "floor_ratio": seconds / floor if floor else None, "bytes": size}


def errors(layers: Layers, ref: Layers, floor: float) -> tuple[float, float]:
    got = layers.beauty[..., :3].astype(np.float64)
    want = ref.beauty[..., :3]
    m = max(float(np.abs(want).max()), floor)
    rms = float(np.sqrt(np.mean((got - want) ** 2)) / m) if m > 0 else 0.0
    return contract_error(got, want, floor), rms


BEAUTY = ("beauty",)


class Bench:
    def __init__(self, plan: Plan, progress: Progress) -> None:
        self.plan, self.progress = plan, progress
        self.methods = all_methods()
        self.floor = MemoryFloor()
        self.rows: list[dict] = []
        self.raw: list[dict] = []  # the stats line of each process of the stages sweep

    def shading(self, sweep: str, work: Workload, methods: list[Method] | None = None,
                floor: MemoryFloor | None = None, layers: str = "all") -> None:
        """Every method (the float64 reference first) and the floor on one workload; `floor`
        and `layers` (a label) for methods that write fewer layers than all."""
        methods = methods or self.methods
        floor = floor or self.floor
        plan = self.plan
        floor_s = median_seconds(lambda: floor(work), plan.repeats)
        self.rows.append(row(sweep, "copy-floor", "floor", floor_s, plan.repeats, work=work,
                             floor=floor_s, layers=layers))
        ref_runs: list[Layers] = []
        scale = contract_floor(work.inputs)
        for method in methods:
            result: list[Layers] = []
            repeats = plan.repeats if method.opencl else plan.numpy_repeats

            def call(method=method, result=result):
                result[:] = [method.shade(work)]

            seconds = median_seconds(call, repeats, warmup=1)
            if not ref_runs:
                ref_runs.append(result[0])
            self.rows.append(row(sweep, method.name, "shade", seconds, repeats, work=work,
                                 errors=errors(result[0], ref_runs[0], scale), floor=floor_s,
                                 layers=layers))
            self.progress.step(f"{sweep}: {method.name} {work.hits.width}x{work.hits.height}")

    def run(self) -> list[dict]:
        plan = self.plan
        work = trace(covering_scene(*plan.methods_size))
        self.shading("methods", work)
        # the same, written for a render that keeps the beauty alone (--layers beauty)
        self.shading("beauty", work, all_methods(BEAUTY), MemoryFloor(BEAUTY), "beauty")
        del work
        for size in plan.sizes:
            self.shading("size", trace(covering_scene(*size)))
        for count in plan.lights:
            self.shading("lights", trace(covering_scene(*plan.lights_size, lights=count)))
        opencl = [m for m in self.methods if m.opencl]
        for sh in plan.shininess:
            work = trace(covering_scene(*plan.shininess_size, shininess=sh))
            self.shading("shininess", work, [self.methods[0], *opencl])
        for subdivisions in plan.subdivisions:
            self.mesh(subdivisions)
        self.threads()
        self.outputs()
        self.stages()
        return self.rows

    def outputs(self) -> None:
        """Writing one render's every layer as an EXR with each lossless compression that
        every OpenEXR 3.1+ reader opens, in float32 and with half-float colours (--half),
        and its PNG preview: the median time and the bytes of each."""
        plan = self.plan
        work = trace(covering_scene(*plan.methods_size))
        layers = opencl_shader(None, "fast").shade(work.hits, work.inputs)
        common = {"width": work.hits.width, "height": work.hits.height,
                  "triangles": work.geometry.triangle_count, "layers": "all"}
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / "out.exr"
            for compression in LOSSLESS:
                for half in (False, True):
                    seconds = median_seconds(
                        lambda c=compression, h=half: write_exr(path, layers, compression=c,
                                                                half=h),
                        plan.repeats)
                    name = compression + ("-half" if half else "")
                    self.rows.append(row("outputs", name, "exr", seconds, plan.repeats,
                                         size=path.stat().st_size, **common))
            png = Path(tmp) / "out.png"
            seconds = median_seconds(lambda: write_png(png, layers.beauty), plan.repeats)
            self.rows.append(row("outputs", "png", "png", seconds, plan.repeats,
                                 size=png.stat().st_size, **common))
        self.progress.step("outputs")

    def mesh(self, subdivisions: int) -> None:
        """BVH build and trace time against the triangle count."""
        plan = self.plan
        scene = covering_scene(*plan.mesh_size, subdivisions=subdivisions)
        geometry = build_geometry(scene)
        frame = CameraFrame.from_camera(scene.camera, scene.width, scene.height)
        count = geometry.triangle_count
        repeats = max(1, plan.repeats // 2) if count > 1e6 else plan.repeats
        bvh = median_seconds(lambda: Tracer(geometry), repeats, warmup=0)
        tracer = Tracer(geometry)
        traced = median_seconds(lambda: trace_primary(tracer, frame), repeats)
        common = {"width": scene.width, "height": scene.height, "triangles": count}
        self.rows += [row("mesh", "embree", "bvh", bvh, repeats, **common),
                      row("mesh", "embree", "trace", traced, repeats, threads=os.cpu_count(),
                          **common)]
        self.progress.step(f"mesh: {count} triangles")

    def threads(self) -> None:
        """Tracing on one thread and on every core, and on one thread the two parts of it
        that are not Embree's: ray generation, and packing Embree's results into the hit
        buffer (an Embree result of one band, packed into every band)."""
        plan = self.plan
        scene = covering_scene(*plan.methods_size)
        geometry = build_geometry(scene)
        tracer = Tracer(geometry)
        frame = CameraFrame.from_camera(scene.camera, scene.width, scene.height)
        common = {"width": scene.width, "height": scene.height,
                  "triangles": geometry.triangle_count}
        for threads in sorted({1, os.cpu_count() or 1}):
            seconds = median_seconds(lambda t=threads: trace_primary(tracer, frame, t),
                                     plan.repeats)
            self.rows.append(row("threads", "embree", "trace", seconds, plan.repeats,
                                 threads=threads, **common))
        raygen = median_seconds(lambda: frame.directions(0, frame.height), plan.repeats)
        self.rows.append(row("threads", "numpy", "raygen", raygen, plan.repeats, threads=1,
                             **common))
        band = BAND_ROWS * frame.width
        dirs = frame.directions(0, BAND_ROWS)
        result = tracer.embree.run(np.zeros_like(dirs), dirs, output=1)
        hits = HitBuffer.empty(frame.width, frame.height)

        def pack() -> None:
            for start in range(0, hits.pixels, band):
                hits.fill(start, {k: a[: hits.pixels - start] for k, a in result.items()})

        self.rows.append(row("threads", "numpy", "pack", median_seconds(pack, plan.repeats),
                             plan.repeats, threads=1, **common))
        self.progress.step("threads")

    def stages(self) -> None:
        """Whole `phongcast render --stats` processes, as a user runs them, of two shipped
        scenes and a 70,080-triangle OBJ the benchmark writes, at each size: one cold (PoCL's
        kernel cache and the mesh cache empty: new folders in POCL_CACHE_DIR, XDG_CACHE_HOME
        and PHONGCAST_CACHE_DIR), then warm ones (the same caches). Every process's stats line
        is kept in `self.raw`."""
        plan = self.plan
        with tempfile.TemporaryDirectory() as tmp:
            folder = Path(tmp)
            scenes = [SCENES / name for name in STAGE_SCENES]
            scenes.append(write_torus_scene(folder, *plan.stages_sizes[0]))
            for scene in scenes:
                for width, height in plan.stages_sizes:
                    caches = folder / f"caches-{scene.stem}-{width}"
                    env = {**os.environ, "POCL_CACHE_DIR": str(caches / "pocl"),
                           "XDG_CACHE_HOME": str(caches / "xdg"),
                           "PHONGCAST_CACHE_DIR": str(caches / "phongcast")}
                    command = [str(PHONGCAST), "render", str(scene), "-o",
                               str(folder / "out.exr"), "--png", str(folder / "out.png"),
                               "--width", str(width), "--height", str(height), "--stats",
                               "--quiet"]
                    runs = [_stats(command, env) for _ in range(1 + plan.stages_repeats)]
                    for caching, chosen in (("cold", runs[:1]), ("warm", runs[1:])):
                        self._whole(scene.name, caching, chosen)
                    self.progress.step(f"stages: {scene.name} {width}x{height}")

    def _whole(self, scene: str, caching: str, runs: list[dict]) -> None:
        for r in runs:
            r["other"] = max(0.0, r["wall"] - sum(r[s] for s in WHOLE if s != "other"))
            self.raw.append({"file": scene, "caches": caching, **r})
        common = {"width": runs[0]["width"], "height": runs[0]["height"], "scene": scene,
                  "triangles": runs[0]["triangles"]}
        for stage in (*WHOLE, *BESIDE, "wall"):
            seconds = statistics.median(r[stage] for r in runs)
            self.rows.append(row("stages", caching, stage, seconds, len(runs), **common))


def _stats(command: list[str], env: dict[str, str]) -> dict:
    """The --stats line of one `phongcast render` process."""
    done = subprocess.run(command, capture_output=True, text=True, check=False, env=env)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {done.stderr.strip()}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def header(plan: Plan, quick: bool, command: str) -> dict:
    import pyopencl

    device = opencl_shader(None, "fast").device
    version = device.platform.version
    pocl = re.search(r"PoCL ([\w.\-]+)", version)
    llvm = re.search(r"LLVM ([\w.\-]+)", version)
    cpu = platform.processor() or "unknown"
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info
                       if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"created": datetime.now(UTC).isoformat(timespec="seconds"), "command": command,
            "quick": quick, "cpu": cpu, "cores": os.cpu_count() or 1,
            "python": platform.python_version(), "numpy": np.__version__,
            "pyopencl": pyopencl.VERSION_TEXT, "pocl": pocl.group(1) if pocl else version,
            "llvm": llvm.group(1) if llvm else "unknown",
            "device": f"{device.platform.name} / {device.name}", "repeats": plan.repeats}


def steps(plan: Plan) -> int:
    shading = 2 + len(plan.sizes) + len(plan.lights)
    methods = len(all_methods())  # the shininess sweep: the reference and the OpenCL ones
    opencl = sum(m.opencl for m in all_methods())
    stages = (len(STAGE_SCENES) + 1) * len(plan.stages_sizes)
    return (shading * methods + len(plan.shininess) * (1 + opencl) + len(plan.subdivisions)
            + 3 + stages)


def summary(rows: list[dict]) -> str:
    lines = [f"{'method':<16} {'layers':<7} {'Mpix/s':>9} {'x ref':>7} {'x floor':>8} "
             f"{'max rel err':>12} {'rms':>10}"]
    for sweep in ("methods", "beauty"):
        chosen = [r for r in rows if r["sweep"] == sweep]
        ref = next((r["median_s"] for r in chosen if r["method"] == "numpy-float64"), None)
        for r in chosen:
            speedup = f"{ref / r['median_s']:.1f}" if ref else "-"
            ratio = f"{r['floor_ratio']:.2f}" if r["floor_ratio"] else "-"
            err = f"{r['max_rel_error']:.2e}" if r["max_rel_error"] is not None else "-"
            rms = f"{r['rms_error']:.2e}" if r["rms_error"] is not None else "-"
            lines.append(f"{r['method']:<16} {r['layers']:<7} {r['mpix_s']:>9.2f} "
                         f"{speedup:>7} {ratio:>8} {err:>12} {rms:>10}")
    whole: dict[tuple, dict[str, float]] = {}
    for r in rows:
        if r["sweep"] == "stages":
            key = (r["scene"], f"{r['width']}x{r['height']}", r["method"])
            whole.setdefault(key, {})[r["stage"]] = r["median_s"]
    if whole:
        lines.append(f"{'whole process':<34} {'wall s':>7} {'trace+shade s':>14} {'ratio':>6}")
    for (scene, size, caching), by in whole.items():
        own = by["rays"] + by["trace"] + by["shade"]
        lines.append(f"{scene + ' ' + size + ' ' + caching:<34} {by['wall']:>7.3f} "
                     f"{own:>14.3f} {by['wall'] / own:>6.1f}")
    return "\n".join(lines)


def run_bench(out: Path, quick: bool = False, charts: bool = True,
              progress: bool | None = None, command: str = "phongcast bench") -> dict:
    plan = QUICK if quick else FULL
    out.mkdir(parents=True, exist_ok=True)
    with Progress(steps(plan), "bench", enabled=progress) as bar:
        bench = Bench(plan, bar)
        rows = bench.run()
    doc = {"schema": schema.SCHEMA, "header": header(plan, quick, command), "rows": rows}
    schema.validate(doc)
    (out / "bench.json").write_text(json.dumps(doc, indent=1) + "\n")
    (out / "stages.jsonl").write_text("".join(json.dumps(r) + "\n" for r in bench.raw))
    if charts:
        from .charts import draw_all

        draw_all(doc, out)
    return doc


def main(out: Path, quick: bool, charts: bool, quiet: bool) -> int:
    command = "phongcast bench" + (" --quick" if quick else "") + f" -o {out}"
    doc = run_bench(out, quick, charts, progress=False if quiet else None, command=command)
    print(summary(doc["rows"]))
    print(f"phongcast: wrote {out / 'bench.json'}" + (" and charts" if charts else ""),
          file=sys.stderr)
    return 0
