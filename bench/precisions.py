"""The shading kernel in several precisions, timed in one process, turn about.

    .venv/bin/python bench/precisions.py [fast auto accurate] [--shininess 32] [--runs 25]

Each precision's program shades the benchmark's 1920x1080, 4-light hit buffer (the scene of
bench/workloads.py at the given shininess, every layer). Only the kernel is timed (OpenCL
profiling events, after two untimed launches: no build, no host work); each round launches
every program in a rotating order, so the machine's drift falls on all of them alike. The
first precision runs twice (its second program is the noise: the same code measured against
itself). Each is quoted as a median, and as the median over the rounds of its ratio to the
first with that median's 5th-95th percentile over resamplings of the rounds (bench/
blind_spot.py), with its contract error against the float64 reference (--no-error skips
the reference, a few seconds of NumPy).
"""

from __future__ import annotations

import argparse
import statistics

from phongcast.bench.blind_spot import TimedShader, median_interval
from phongcast.bench.workloads import covering_scene, trace

import phongcast.opencl as ocl
from phongcast.accuracy import contract_error, contract_floor
from phongcast.layers import Layers
from phongcast.reference import shade_reference


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("precisions", nargs="*", choices=ocl.PRECISIONS,
                        default=["fast", "auto", "accurate"])
    parser.add_argument("--shininess", type=float, default=32.0)
    parser.add_argument("--size", default="1920x1080", help="WxH")
    parser.add_argument("--runs", type=int, default=25, help="timed runs per precision")
    parser.add_argument("--no-error", action="store_true", help="skip the float64 reference")
    args = parser.parse_args()
    width, height = (int(x) for x in args.size.split("x"))
    work = trace(covering_scene(width, height, shininess=args.shininess))
    ref = None if args.no_error else shade_reference(work.hits, work.inputs)
    names = [*args.precisions, f"{args.precisions[0]} (again)"]
    shaders = []
    for name in names:
        shader = TimedShader(name.split()[0])
        out = Layers.touched(width, height, Layers.ALL)
        for _ in range(2):  # build, first launch
            shader.kernel_seconds(work, out)
        error = None if ref is None else max(
            contract_error(getattr(out, layer), getattr(ref, layer), contract_floor(work.inputs))
            for layer in ("beauty", *Layers.TERMS))
        shaders.append((name, shader, out, error))
    times: dict[str, list[float]] = {name: [] for name in names}
    for i in range(args.runs):
        turn = i % len(shaders)
        for name, shader, out, _ in shaders[turn:] + shaders[:turn]:
            times[name].append(shader.kernel_seconds(work, out))
    for name, _, _, error in shaders:
        ratios = [t / a for t, a in zip(times[name], times[names[0]], strict=True)]
        low, high = median_interval(ratios)
        err = "" if error is None else f", contract error {error:.2e}"
        print(f"{name:>12} sh={args.shininess:g} {width}x{height}: median "
              f"{statistics.median(times[name]) * 1e3:7.2f} ms, "
              f"{statistics.median(ratios):.3f}x the first ({low:.3f}-{high:.3f}){err}")

if __name__ == "__main__":
    main()
