"""What a `phongcast render` process cannot do without, beside what it renders: the end-to-end
floor of issue 12's target (the whole process within 4x its own trace + shade).

The imports are timed as fresh interpreters, each doing what the one before did and one thing
more (the interpreter alone; importing NumPy; OpenEXR; pyopencl and PoCL's context), so that
a part's cost is the difference of two medians (pyopencl and OpenEXR import NumPy
themselves); the output as the one call that writes the EXR's bytes (numpy.tofile: no
encoding at all), and renaming such a file over an EXR that OpenEXR wrote, as a render that
replaces its earlier output does (not in the floor: a render to a new name does not pay it).
Rounds are taken turn about with warm `phongcast render --stats` processes of the torus
scene. The floor, the last interpreter plus the write, is the least any render process of
this design takes; it is printed beside the render's own trace + shade and its wall time, as
multiples of trace + shade.

    .venv/bin/python -m phongcast.bench.floor [--size 1920x1080] [--rounds 5]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .meshfiles import write_torus_scene

CONTEXT = "cl.Context([cl.get_platforms()[0].get_devices()[0]])"
STEPS = {
    "interpreter": "pass",
    "+ numpy": "import numpy",
    "+ OpenEXR": "import numpy, OpenEXR",
    "+ pyopencl, context": f"import numpy, OpenEXR, pyopencl as cl; {CONTEXT}",
}
EXR_BYTES_A_PIXEL = 80  # 20 float32 channels: every default layer (README, "Outputs")


def process_seconds(code: str) -> float:
    start = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], check=True)
    return time.perf_counter() - start


def write_seconds(folder: Path, width: int, height: int) -> tuple[float, float]:
    """Writing the bytes of an EXR of every layer to a new file; then renaming such a file
    over an earlier EXR that OpenEXR wrote, as a render's atomic write replaces its earlier
    output of the same name (the kernel frees the old file's pages and blocks then)."""
    import OpenEXR

    data = np.ones(width * height * EXR_BYTES_A_PIXEL // 4, np.float32)
    path, newer = folder / "bytes.bin", folder / "newer.bin"
    start = time.perf_counter()
    data.tofile(path)
    written = time.perf_counter() - start
    plane = np.ones((height, width), np.float32)
    channels = {f"c{i:02d}": plane for i in range(EXR_BYTES_A_PIXEL // 4)}
    header = {"compression": OpenEXR.NO_COMPRESSION, "type": OpenEXR.scanlineimage}
    with OpenEXR.File(header, channels) as earlier:
        earlier.write(str(path))
    data.tofile(newer)
    start = time.perf_counter()
    os.replace(newer, path)
    replaced = time.perf_counter() - start
    path.unlink()
    return written, replaced


def render_stats(scene: Path, folder: Path) -> dict:
    phongcast = Path(sys.executable).with_name("phongcast")
    done = subprocess.run([str(phongcast), "render", str(scene), "-o", str(folder / "t.exr"),
                           "--png", str(folder / "t.png"), "--stats", "--quiet"],
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", default="1920x1080")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args(argv)
    width, height = (int(x) for x in args.size.split("x"))
    seen: dict[str, list[float]] = {name: [] for name in [*STEPS, "write", "replace"]}
    renders = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scene = write_torus_scene(folder, width, height)
        render_stats(scene, folder)  # fills PoCL's and the mesh cache: the rounds are warm
        for _ in range(args.rounds):
            for name, code in STEPS.items():
                seen[name].append(process_seconds(code))
            written, replaced = write_seconds(folder, width, height)
            seen["write"].append(written)
            seen["replace"].append(replaced)
            renders.append(render_stats(scene, folder))
    median = {name: statistics.median(values) for name, values in seen.items()}
    floor = median[list(STEPS)[-1]] + median["write"]
    work = statistics.median(r["trace"] + r["rays"] + r["shade"] for r in renders)
    wall = statistics.median(r["wall"] for r in renders)
    print(f"{args.size}, medians of {args.rounds} rounds, load {os.getloadavg()[0]:.1f}")
    before = 0.0
    for name in STEPS:
        print(f"  {name:<24} {(median[name] - before) * 1000:7.1f} ms")
        before = median[name]
    print(f"  {'EXR bytes, no encoding':<24} {median['write'] * 1000:7.1f} ms")
    print(f"  {'(over an earlier EXR:':<24} {median['replace'] * 1000:7.1f} ms more, "
          "not in the floor)")
    for name, seconds in (("floor (their sum)", floor), ("render: trace + shade", work),
                          ("render: whole process", wall)):
        print(f"  {name:<24} {seconds * 1000:7.1f} ms = {seconds / work:4.1f}x trace + shade")
    return 0


if __name__ == "__main__":
    sys.exit(main())
