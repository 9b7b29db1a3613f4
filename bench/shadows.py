"""The cost of shadows against the number of lights, beside the primary trace of the same run.

    .venv/bin/python -m phongcast.bench.shadows [--quick] [--cpu] [-o DIR]
    .venv/bin/python -m phongcast.bench.shadows --classes [--kind KIND] [--quick] [-o DIR]

A bumpy sphere (a displaced icosphere: 81,920 triangles, about the Stanford bunny's 69,451, and
1,310,720, the 1M-triangle mesh) above a floor, under 1, 4 and 16 lights of mixed kinds
(workloads.mixed_lights), every one casting shadows. For each mesh and light count it times, as
medians after a warm-up, the primary trace (one ray a pixel) and trace_shadows (the occlusion
rays of every light that could light each pixel, and the surface rebuilt to aim them), and
counts the rays and the pixels that needed at least one. `per_light_vs_trace` is the shadow
time per light over the primary trace time; `per_ray_vs_trace` the shadow time per ray over
the primary trace time per pixel (the issue's measure: a ray towards a light costs no more
than a primary ray); `marginal_vs_trace` the cost of one light more (the slope from the
previous light count) over the primary trace, which leaves out what a render with shadows pays
once whatever its lights (each hit's surface rebuilt, its two offset origins).
`per_ray_vs_needed_trace`: the shadow time over the primary trace of just the pixels that
needed the rays, light by light (the issue's "the primary trace per light for the pixels that
need them"): for each light its pixels' camera rays traced again alone, in the same 4 x 4
packets with the other lanes masked off (embree.PacketTracer.trace's mask), timed as the
rest; the sum over the lights is as many primary rays as there are shadow rays, so this is
also per ray against a primary ray of those pixels (the frame's trace has misses, about 15%
of the pixels and cheap, and pixels no light needed; this has neither). `trace_cores`
and `shadows_cores`: the CPU time of the process over the wall time of the same calls, the
cores each pass kept busy (about 1 with --cpu, up to 2 on two cores). `shade_s` and
`shade_shadows_s` time the OpenCL fast kernel (every layer) on the same hits without shadows
and with the visibility (SHADOWS=1), in wall time on PoCL's threads. --quick: a small image
and meshes of 5,120 and 327,680 triangles, a few seconds. --cpu: both traces on one thread, in
CPU seconds of the process, steadier than wall time on a machine shared with other work.
--classes instead splits one light's rays by the pixels they leave (the sphere or the floor,
blocked or open) and prints each class's shadow time per ray beside its pixels' primary trace
per pixel (`classes`; it needs the native packet tracer, whose masked trace times the
primary rays); the light is the first of mixed_lights of --kind (directional by default, the
one light of the light counts above). With -o, writes the rows printed to DIR/shadows.json
(DIR/shadow_classes.json with --classes, shadow_classes_KIND.json with another --kind).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import numpy as np
import trimesh

from phongcast import Camera, Material, Mesh, Scene, SceneObject
from phongcast.camera import CameraFrame
from phongcast.geometry import build_geometry
from phongcast.hits import HitBuffer, Tracer, trace_primary
from phongcast.layers import Layers
from phongcast.pipeline import opencl_shader, shadow_slots_of
from phongcast.shadows import trace_shadows
from phongcast.tables import shading_inputs
from phongcast.visibility import Visibility

from .run import median_seconds
from .workloads import KIND_CYCLE, mixed_lights


@dataclass(frozen=True)
class ShadowPlan:
    size: tuple[int, int]
    subdivisions: tuple[int, ...]  # icosphere: 20 x 4^s triangles
    lights: tuple[int, ...]
    repeats: int


FULL = ShadowPlan(size=(1280, 720), subdivisions=(6, 8), lights=(1, 4, 16), repeats=3)
QUICK = ShadowPlan(size=(160, 120), subdivisions=(4, 7), lights=(1, 4, 16), repeats=1)


def bumpy_sphere(subdivisions: int) -> Mesh:
    """A unit icosphere displaced along its normals by a sum of sines: bumps that shadow each
    other, the way a bunny's ears and haunches do."""
    ico = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(ico.vertices, dtype=np.float64)
    bumps = np.sin(5 * v[:, 0]) * np.sin(4 * v[:, 1] + 1) * np.sin(6 * v[:, 2] + 2)
    return Mesh(v * (1 + 0.18 * bumps)[:, None], np.asarray(ico.faces))


def shadow_scene(mesh: Mesh, lights: int, size: tuple[int, int]) -> Scene:
    return Scene(path=Path("shadows-bench.toml"), width=size[0], height=size[1], shadows=True,
                 camera=Camera(position=(0.0, 1.6, 4.6), look_at=(0.0, -0.4, 0.0), fov=45.0),
                 materials={"thing": Material(diffuse=(0.7, 0.4, 0.3))},
                 objects=(SceneObject(mesh=mesh, material="thing"),
                          SceneObject(shape="plane", shape_params={"size": 40.0},
                                      translate=(0.0, -1.25, 0.0))),
                 lights=mixed_lights(lights))


def clocks(fn: Callable[[], object], repeats: int) -> tuple[float, float]:
    """The medians of the wall time and of the process's CPU time over the same `repeats`
    calls after one. On a machine shared with other work the CPU time of a call on one
    thread is what the call itself costs, steadier than its wall time."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        start, start_cpu = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


def needed_trace(tracer: Tracer, frame: CameraFrame, visibility: Visibility, threads: int,
                 repeats: int, cpu: bool) -> float | None:
    """The primary trace of the pixels each shadow-casting light traced rays at, light by
    light, summed: seconds (CPU with `cpu`, else wall), the medians of `clocks`. None without
    the native packet tracer (embreex's loop has no such mask)."""
    if tracer.native is None:
        return None
    scratch = HitBuffer.empty(frame.width, frame.height)
    out = (scratch.t, scratch.prim, scratch.u, scratch.v)
    total = 0.0
    for slot in (s for s in visibility.slots if s >= 0):
        word, bit = Visibility.word_bit(slot)
        mask = (np.ascontiguousarray(visibility.traced[word]), int(bit))
        wall, cpu_s = clocks(partial(tracer.packets.trace, tracer.native, frame, out, threads,
                                     mask), repeats)
        total += cpu_s if cpu else wall
    return total


def measure(plan: ShadowPlan, cpu: bool = False) -> list[dict]:
    """cpu: both traces on one thread, timed in CPU seconds (clocks)."""
    threads = 1 if cpu else os.cpu_count() or 1
    rows = []
    for subdivisions in plan.subdivisions:
        mesh = bumpy_sphere(subdivisions)
        scene = shadow_scene(mesh, max(plan.lights), plan.size)
        geometry = build_geometry(scene)
        tracer = Tracer(geometry)
        frame = CameraFrame.from_camera(scene.camera, *plan.size)
        trace_wall, trace_cpu = clocks(partial(trace_primary, tracer, frame, threads),
                                       plan.repeats)
        traced = trace_cpu if cpu else trace_wall
        hits = trace_primary(tracer, frame)
        previous: tuple[int, float] | None = None
        for count in plan.lights:
            inputs = shading_inputs(scene.with_lights(mixed_lights(count)), geometry)
            slots = shadow_slots_of(scene, inputs)
            wall, cpu_s = clocks(partial(trace_shadows, tracer, hits, inputs, slots, threads),
                                 plan.repeats)
            seconds = cpu_s if cpu else wall
            visibility = trace_shadows(tracer, hits, inputs, slots)
            rays = visibility.rays()
            # the cost of one light more: the slope from the previous count, which leaves out
            # what every render with shadows pays once (the surfaces rebuilt, both origins)
            marginal = None if previous is None else \
                (seconds - previous[1]) / (count - previous[0]) / traced
            previous = (count, seconds)
            needed = needed_trace(tracer, frame, visibility, threads, plan.repeats, cpu)
            shader = opencl_shader(None, "fast")
            out = Layers.touched(hits.width, hits.height)
            plain = median_seconds(partial(shader.shade, hits, inputs, out), plan.repeats)
            shaded = median_seconds(partial(shader.shade, hits, inputs, out,
                                            visibility=visibility), plan.repeats)
            rows.append({
                "triangles": geometry.triangle_count, "width": plan.size[0],
                "height": plan.size[1], "lights": count, "threads": threads,
                "clock": "cpu" if cpu else "wall",
                "trace_s": traced, "shadows_s": seconds, "rays": rays,
                "pixels_traced": visibility.pixels_traced() / hits.pixels,
                "rays_per_pixel": rays / hits.pixels,
                "per_light_vs_trace": seconds / count / traced,
                "per_ray_vs_trace": (seconds / rays) / (traced / hits.pixels) if rays else None,
                "marginal_vs_trace": marginal, "needed_trace_s": needed,
                "per_ray_vs_needed_trace": seconds / needed if rays and needed else None,
                "trace_cores": trace_cpu / trace_wall,
                "shadows_cores": cpu_s / wall, "shade_s": plain, "shade_shadows_s": shaded})
    return rows


def pixel_classes(hits: HitBuffer, visibility: Visibility, mesh_faces: int
                  ) -> list[tuple[str, np.ndarray]]:
    """The pixels of each class of one light's rays (its slot the first): (name, mask) for
    the sphere's and the floor's pixels (the mesh's faces come first), blocked or open."""
    word, bit = Visibility.word_bit(visibility.slots[0])
    traced = (visibility.traced[word] & bit) != 0
    open_ = traced & ((visibility.bits[word] & bit) != 0)
    sphere = (hits.prim >= 0) & (hits.prim < mesh_faces)
    floor = hits.prim >= mesh_faces
    return [("sphere, blocked", sphere & traced & ~open_), ("sphere, open", sphere & open_),
            ("floor, blocked", floor & traced & ~open_), ("floor, open", floor & open_)]


def only(hits: HitBuffer, where: np.ndarray) -> HitBuffer:
    """The hit buffer with the pixels outside `where` made misses."""
    return HitBuffer(hits.width, hits.height, hits.t,
                     np.where(where, hits.prim, -1).astype(np.int32), hits.u, hits.v)


def classes(plan: ShadowPlan, kind: str = "directional") -> list[dict]:
    """Where one light's rays cost what (--classes): the first light of `kind` among
    mixed_lights, the hit pixels split by what they hit (the sphere or the floor) and by
    whether their shadow ray was blocked; per class, the shadow
    rays of just those pixels (trace_shadows on the hit buffer with the other pixels made
    misses: the surfaces of those pixels rebuilt, their rays 16 to a packet among
    themselves) and their primary rays (the masked trace), on one thread in CPU seconds."""
    rows = []
    for subdivisions in plan.subdivisions:
        mesh = bumpy_sphere(subdivisions)
        light = mixed_lights(len(KIND_CYCLE))[KIND_CYCLE.index(kind)]
        scene = shadow_scene(mesh, 1, plan.size).with_lights((light,))
        geometry = build_geometry(scene)
        tracer = Tracer(geometry)
        frame = CameraFrame.from_camera(scene.camera, *plan.size)
        hits = trace_primary(tracer, frame)
        inputs = shading_inputs(scene, geometry)
        slots = shadow_slots_of(scene, inputs)
        visibility = trace_shadows(tracer, hits, inputs, slots)
        for name, where in pixel_classes(hits, visibility, len(mesh.faces)):
            count = int(np.count_nonzero(where))
            row = {"triangles": geometry.triangle_count, "light": kind, "class": name,
                   "rays": count,
                   "shadow_ns_per_ray": None, "primary_ns_per_pixel": None}
            if count and tracer.native is not None:  # the masked trace needs the shim
                alone = only(hits, where)
                _, shadow_s = clocks(partial(trace_shadows, tracer, alone, inputs, slots, 1),
                                     plan.repeats)
                mask = where.astype(np.uint32)[None]
                primary_s = needed_trace(tracer, frame, Visibility(slots, mask, mask), 1,
                                         plan.repeats, True)
                row["shadow_ns_per_ray"] = shadow_s / count * 1e9
                row["primary_ns_per_pixel"] = primary_s / count * 1e9
            rows.append(row)
    return rows


def table(rows: list[dict]) -> str:
    lines = [f"{'triangles':>10} {'lights':>6} {'trace s':>8} {'shadows s':>9} "
             f"{'px traced':>9} {'rays/px':>7} {'/light vs trace':>15} {'/ray vs trace':>13} "
             f"{'+1 light':>8} {'needed s':>8} {'vs needed':>9} {'cores':>9} {'shade ms':>8} "
             f"{'+shadows':>8}"]
    for r in rows:
        per_ray = f"{r['per_ray_vs_trace']:.2f}" if r["per_ray_vs_trace"] else "-"
        marginal = f"{r['marginal_vs_trace']:.2f}" if r["marginal_vs_trace"] else "-"
        needed = f"{r['needed_trace_s']:.3f}" if r["needed_trace_s"] else "-"
        vs_needed = f"{r['per_ray_vs_needed_trace']:.2f}" if r["per_ray_vs_needed_trace"] else "-"
        lines.append(f"{r['triangles']:>10} {r['lights']:>6} {r['trace_s']:>8.3f} "
                     f"{r['shadows_s']:>9.3f} {r['pixels_traced']:>9.1%} "
                     f"{r['rays_per_pixel']:>7.2f} {r['per_light_vs_trace']:>15.2f} "
                     f"{per_ray:>13} {marginal:>8} {needed:>8} {vs_needed:>9} "
                     f"{r['trace_cores']:>4.2f}/{r['shadows_cores']:<4.2f} "
                     f"{r['shade_s'] * 1e3:>8.1f} "
                     f"{r['shade_shadows_s'] * 1e3:>8.1f}")
    return "\n".join(lines)


def class_table(rows: list[dict]) -> str:
    lines = [f"{'triangles':>10} {'pixels':<16} {'rays':>7} {'shadow ns/ray':>13} "
             f"{'primary ns/px':>13}"]
    def ns(x: float | None) -> str:
        return "-" if x is None else f"{x:.1f}"

    lines += [f"{r['triangles']:>10} {r['class']:<16} {r['rays']:>7} "
              f"{ns(r['shadow_ns_per_ray']):>13} {ns(r['primary_ns_per_pixel']):>13}"
              for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m phongcast.bench.shadows",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes: a few seconds")
    parser.add_argument("-o", "--output", type=Path, metavar="DIR",
                        help="write DIR/shadows.json")
    parser.add_argument("--cpu", action="store_true",
                        help="one thread, CPU seconds: steadier on a shared machine")
    parser.add_argument("--classes", action="store_true",
                        help="instead: one light's rays and primary rays by the pixels' class "
                             "(sphere or floor, blocked or open), one thread, CPU time")
    parser.add_argument("--kind", choices=tuple(dict.fromkeys(KIND_CYCLE)),
                        default="directional", help="--classes: the light's kind")
    args = parser.parse_args(argv)
    plan = QUICK if args.quick else FULL
    kind = "" if args.kind == "directional" else f" --kind {args.kind}"
    flags = (" --quick" if args.quick else "") + (f" --classes{kind}" if args.classes else
                                                   " --cpu" if args.cpu else "")
    if args.classes:
        rows = classes(plan, args.kind)
        print(class_table(rows))
    else:
        rows = measure(plan, args.cpu)
        print(table(rows))
    if args.output is not None:
        args.output.mkdir(parents=True, exist_ok=True)
        name = "shadows.json" if not args.classes else "shadow_classes.json" if not kind \
            else f"shadow_classes_{args.kind}.json"
        doc = {"command": "python -m phongcast.bench.shadows" + flags, "quick": args.quick,
               "rows": rows}
        (args.output / name).write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {args.output / name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
