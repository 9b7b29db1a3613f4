"""What marking the blind-spot triangles costs a bind (phongcast.blind_spot, blind_spot.c).

    .venv/bin/python bench/marks.py [--quick] [--repeats 15]

For each scene, the median wall time of `blind_spot_faces` as a bind calls it (every core,
LARGEST applied) and of the rule itself on one thread (`blind_spot.mark`, whatever the size:
its cost a triangle and light), with the triangles, the lights (every kind has a test), and
the share of triangles marked. Scenes: the shipped default.toml and lights.toml,
bench/workloads.py's benchmark scene (81,920-triangle sphere and a wall, 4 lights: 3 point and
spot, one directional) and bench/shadows.py's bumpy spheres (1,310,720 triangles with 4 and
16 lights). --quick: default.toml and a 20,480-triangle bumpy sphere, 3 repeats.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

import numpy as np
from phongcast.bench.run import SCENES, median_seconds
from phongcast.bench.shadows import bumpy_sphere, shadow_scene
from phongcast.bench.workloads import covering_scene

from phongcast import blind_spot, load_scene
from phongcast.embree import packet_tracer
from phongcast.geometry import build_geometry
from phongcast.model import Scene
from phongcast.tables import ShadingInputs, shading_inputs


def scenes(quick: bool) -> dict[str, Callable[[], Scene]]:
    if quick:
        return {"default.toml": lambda: load_scene(SCENES / "default.toml"),
                "bumpy sphere, 4 lights": lambda: shadow_scene(bumpy_sphere(5), 4, (64, 48))}
    return {"default.toml": lambda: load_scene(SCENES / "default.toml"),
            "lights.toml": lambda: load_scene(SCENES / "lights.toml"),
            "benchmark": lambda: covering_scene(320, 180),
            "bumpy sphere, 4 lights": lambda: shadow_scene(bumpy_sphere(8), 4, (64, 48)),
            "bumpy sphere, 16 lights": lambda: shadow_scene(bumpy_sphere(8), 16, (64, 48))}


def measure(inputs: ShadingInputs, repeats: int) -> dict:
    g = inputs.geometry
    lights = [blind_spot.rule_light(inputs, i, 1 << (i % blind_spot.BITS))
              for i in range(len(inputs.lights.rows))]
    shim = packet_tracer().shim

    def one_thread() -> np.ndarray:
        return blind_spot.mark(shim, g.positions, g.normals, g.faces, lights, 1)

    one = 1e3 * median_seconds(one_thread, repeats, settle=False)
    marks = blind_spot.mark(shim, g.positions, g.normals, g.faces, lights, 1)
    return {"triangles": len(g.faces), "lights": len(lights),
            "marked": float(np.mean(marks != 0)),
            "bind_ms": 1e3 * median_seconds(lambda: blind_spot.blind_spot_faces(inputs), repeats,
                                      settle=False),
            "one_ms": one, "ns": 1e6 * one / (len(g.faces) * len(lights))}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python bench/marks.py",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="two small scenes, 3 repeats")
    parser.add_argument("--repeats", type=int, default=15, help="timed calls a scene")
    args = parser.parse_args(argv)
    if packet_tracer() is None:
        print("the native library is unavailable: every triangle is marked, nothing to time")
        return 1
    repeats = 3 if args.quick else args.repeats
    print(f"{'scene':<24} {'triangles':>9} {'lights':>6} {'marked':>7} {'bind ms':>8} "
          f"{'1 thread ms':>11} {'ns/tri/light':>12}")
    for name, make in scenes(args.quick).items():
        scene = make()
        row = measure(shading_inputs(scene, build_geometry(scene)), repeats)
        print(f"{name:<24} {row['triangles']:>9,} {row['lights']:>6} {row['marked']:>7.1%} "
              f"{row['bind_ms']:>8.2f} {row['one_ms']:>11.2f} {row['ns']:>12.1f}")
    print(f"(medians of {repeats} calls; bind: blind_spot_faces on every core, every triangle "
          f"marked without looking above {blind_spot.LARGEST:,} triangles x point and spot "
          f"lights or {blind_spot.LARGEST_FACES:,} triangles)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
