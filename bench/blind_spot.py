"""What fast mode's blind-spot test costs: the shade kernel alone, A/B against A/A.

    .venv/bin/python bench/blind_spot.py [--runs 41] [--size 1920x1080] [--layers all|beauty]
                                         [--scenes benchmark,wall,hidden,...] [--quick]
                                         [--precision fast|auto]

For each scene, five shaders of the same traced hit buffer: A and A2, the fast program
built without the test (PC_BLIND_SPOT 0, no large triangles marked: a second instance of the
same program), B, the fast program as it ships (the test, and float64 light geometry in the
lanes that need it), P, B without the directional lights' test (their rows unmarked: the
program before directional lights had one), and L, B without the large triangles' marks
(p from the float32 blend everywhere, as before large triangles had their float64 p).
Only the kernel is timed (OpenCL profiling events: no compilation, no host work),
after two untimed launches; each round launches the five in a rotating order, so the
machine's drift falls on all alike. A2 / A is the noise: what the same program measures
against itself; B / A is the test's cost, B / P the directional lights' share of it, and
B / L what the large triangles' float64 p costs. Each ratio is the
median over the rounds of the round's ratio, with the 5th-95th percentile of the rounds'
ratios (the spread of one measurement) and the 5th-95th percentile of that median over 2,000
resamplings of the rounds (bootstrap: how far the median itself moves by chance). B / A is
within the noise when its median lies in A2 / A's bootstrap interval. --precision auto: the
same with auto's programs. Scenes:
  benchmark  bench/workloads.py's covering scene (4 lights: directional, 2 point, spot);
  wall       the same wall and lights without the sphere: flat and clear of every light,
             so the program is built without the blind-spot test (B is A's program but
             for the wall's two large triangles' float64 p);
  hidden     the benchmark with its sphere behind the camera: the test compiled in (the
             sphere's triangles along the terminators are marked) and never run (no
             triangle in view is: what the test costs a block that does not need it);
  sun        the hidden scene under its directional light alone: only the directional
             light's test compiled in, never run;
  above      a plane seen from straight above, a point light 1e-6 over it: every lane takes
             the float64 path;
  on         the same, the light exactly in the plane;
  grazing    the plane under a directional light 1e-5 rad above its horizon alone: every
             lane takes n.l in float64.
"""

from __future__ import annotations

import argparse
import math
import random
import statistics
from dataclasses import replace
from pathlib import Path

import numpy as np
from phongcast.bench.workloads import covering_scene, trace

import phongcast.opencl as ocl
from phongcast import Camera, Light, Material, Scene, SceneObject
from phongcast.blind_spot import BITS, LARGE_BIT, BlindSpot, blind_spot_faces
from phongcast.layers import Layers


class TimedShader(ocl.OpenCLShader):
    """A shader (fast by default) with its KernelConfig's `overrides`, its launches timed by
    OpenCL's profiling events (the kernel's own execution: no build, no host work).
    untested: light kinds whose rows get no blind-spot test (their marks cleared); large:
    whether large triangles are marked (None: as the precision ships)."""

    def __init__(self, precision: str = "fast", untested: tuple[str, ...] = (),
                 large: bool | None = None, **overrides) -> None:
        super().__init__(None, precision)
        cl = ocl._cl()
        self.queue = cl.CommandQueue(
            self.context, properties=cl.command_queue_properties.PROFILING_ENABLE)
        self.overrides = overrides
        self.untested = untested
        self.large = large
        self.events: list = []

    def _bind(self, inputs) -> None:
        fresh = self._inputs is not inputs
        super()._bind(inputs)
        if fresh and (self.untested or self.large is not None):
            large = ocl.marks_large(self.precision) if self.large is None else self.large
            blind = blind_spot_faces(inputs, large=large, band=ocl.marks_band(self.precision))
            kinds = inputs.lights.kinds
            rows = tuple(r for r in blind.rows if kinds[r] not in self.untested)
            keep = sum({1 << (r % BITS) for r in rows}) | LARGE_BIT  # (r, r + BITS: one bit)
            blind = BlindSpot(rows, blind.faces & np.uint32(keep), blind.large)
            self._tables["face_lights"] = blind.faces
            self._table_buffers["face_lights"] = self._wrap(blind.faces)
            self._config = ocl.KernelConfig.for_inputs(inputs, self.precision, blind=blind)
        if fresh:
            self._config = replace(self._config, **self.overrides)

    def _kernel_for(self, layers, visibility):
        kernel, names = super()._kernel_for(layers, visibility)

        def launch(*args):
            event = kernel(*args)
            self.events.append(event)
            return event
        return launch, names

    def kernel_seconds(self, work, out) -> float:
        self.shade(work.hits, work.inputs, out)
        event = self.events.pop()
        return (event.profile.end - event.profile.start) * 1e-9


def wall_scene(width: int, height: int) -> Scene:
    """covering_scene's wall and lights without the sphere: every light 3.5 or more above
    the wall, and the wall flat: no test is compiled in (phongcast.blind_spot)."""
    bench = covering_scene(width, height)
    return replace(bench, objects=bench.objects[1:])


def hidden_scene(width: int, height: int) -> Scene:
    """covering_scene with its sphere behind the camera: the test is compiled in for every
    point and spot light (the sphere's triangles along their terminators are marked), and no
    triangle in view is marked."""
    bench = covering_scene(width, height)
    sphere = replace(bench.objects[0], translate=(0.0, 0.0, 10.0))
    return replace(bench, objects=(sphere, *bench.objects[1:]))


def sun_scene(width: int, height: int) -> Scene:
    """hidden_scene under its directional light alone: the sphere's triangles along its
    terminator are marked, none in view."""
    hidden = hidden_scene(width, height)
    return replace(hidden, lights=tuple(light for light in hidden.lights
                                        if light.kind == "directional"))


def overhead_scene(width: int, height: int, light_height: float) -> Scene:
    """A plane seen from straight above (the eye 5 units up), one point light at the given
    height over it, near the centre."""
    return Scene(
        path=Path("overhead.toml"), width=width, height=height,
        camera=Camera(position=(0.0, 5.0, 0.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0),
                      fov=40.0),
        materials={"floor": Material(diffuse=(0.8, 0.8, 0.8), specular=(0.5, 0.5, 0.5),
                                     shininess=8.0)},
        objects=(SceneObject(shape="plane", material="floor", shape_params={"size": 20.0}),),
        lights=(Light(kind="point", position=(0.31, light_height, -0.17), intensity=1.0),),
        ambient=(0.0, 0.0, 0.0))


def grazing_scene(width: int, height: int) -> Scene:
    """overhead_scene's plane under a directional light 1e-5 rad above its horizon alone."""
    angle = 1e-5
    sun = Light(kind="directional", direction=(math.cos(angle), -math.sin(angle), 0.0))
    return replace(overhead_scene(width, height, 1.0), lights=(sun,))


SCENES = {"benchmark": covering_scene, "wall": wall_scene, "hidden": hidden_scene,
          "sun": sun_scene, "above": lambda w, h: overhead_scene(w, h, 1e-6),
          "on": lambda w, h: overhead_scene(w, h, 0.0), "grazing": grazing_scene}


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, round(q * (len(ordered) - 1))))]


def median_interval(values: list[float], resamples: int = 2000) -> tuple[float, float]:
    """The 5th and 95th percentiles of the median of `values` resampled with replacement."""
    rng = random.Random(0)
    medians = [statistics.median(rng.choices(values, k=len(values))) for _ in range(resamples)]
    return percentile(medians, 0.05), percentile(medians, 0.95)


def compare(name: str, width: int, height: int, layers: tuple[str, ...], runs: int,
            precision: str = "fast") -> None:
    work = trace(SCENES[name](width, height))
    shaders = {"A": TimedShader(precision, blind_spot=False, large=False),
               "A2": TimedShader(precision, blind_spot=False, large=False),
               "B": TimedShader(precision), "P": TimedShader(precision, untested=("directional",)),
               "L": TimedShader(precision, large=False)}
    outs = {key: Layers.touched(width, height, layers) for key in shaders}
    for key, shader in shaders.items():
        for _ in range(2):  # build, first launch
            shader.kernel_seconds(work, outs[key])
    times: dict[str, list[float]] = {key: [] for key in shaders}
    keys = list(shaders)
    for i in range(runs):
        turn = i % len(keys)
        for key in keys[turn:] + keys[:turn]:
            times[key].append(shaders[key].kernel_seconds(work, outs[key]))
    test = shaders["B"]._config.blind_spot
    print(f"{name} {width}x{height} {','.join(layers)} {precision} ({runs} rounds; B "
          f"{'with' if test else 'WITHOUT'} the test):")
    for key in keys:
        print(f"  {key:>2}: median {statistics.median(times[key]) * 1e3:7.2f} ms, "
              f"min {min(times[key]) * 1e3:7.2f} ms")
    large = ("B", "L")  # with the large triangles' p, without
    ratios = {f"{key}/{base}": [t / a for t, a in zip(times[key], times[base], strict=True)]
              for key, base in (("A2", "A"), ("B", "A"), ("P", "A"), ("B", "P"), large)}
    for key, label in (("A2/A", "noise A2/A"), ("B/A", "cost   B/A"), ("P/A", "points P/A"),
                       ("B/P", "sun    B/P"), ("/".join(large), f"large  {'/'.join(large)}")):
        r = ratios[key]
        low, high = median_interval(r)
        print(f"  {label}: {statistics.median(r):.3f}x, median's 5-95% {low:.3f}-{high:.3f}, "
              f"rounds' 5-95% {percentile(r, 0.05):.3f}-{percentile(r, 0.95):.3f}")
    low, high = median_interval(ratios["A2/A"])
    within = low <= statistics.median(ratios["B/A"]) <= high
    print(f"  B/A {'within' if within else 'OUTSIDE'} the noise ({low:.3f}-{high:.3f})")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=41, help="rounds (A, A2, B each)")
    parser.add_argument("--size", default="1920x1080", help="WxH")
    parser.add_argument("--layers", choices=["all", "beauty"], default="all")
    parser.add_argument("--scenes", default=",".join(SCENES),
                        help=f"comma-separated, of {', '.join(SCENES)}")
    parser.add_argument("--quick", action="store_true", help="320x180, 5 rounds")
    parser.add_argument("--precision", choices=["fast", "auto"], default="fast")
    args = parser.parse_args(argv)
    width, height = (320, 180) if args.quick else (int(x) for x in args.size.split("x"))
    runs = 5 if args.quick else args.runs
    layers = Layers.DEFAULT if args.layers == "all" else ("beauty",)
    for name in args.scenes.split(","):
        if name not in SCENES:
            parser.error(f"unknown scene {name!r}: choose from {', '.join(SCENES)}")
        compare(name, width, height, layers, runs, args.precision)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
