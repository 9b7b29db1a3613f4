"""Antialiasing's error against its cost: uniform k x k and adaptive sampling at k = 1, 2, 4,
8, each against a 256-sample uniform render of the same scene, on three scenes made in code.

    .venv/bin/python bench/antialias.py --quick -o bench-results     # 192x108: 15-20 s
    .venv/bin/python bench/antialias.py -o bench/results             # 1920x1080: ~5 min
    .venv/bin/python bench/antialias.py --target 6                   # the issue's 2x target

writes DIR/antialias.json and DIR/antialias.png (error against seconds, one panel a scene).
Each time is the median wall time of whole `render()` calls with every layer (the scene in
memory: geometry, BVH, tracing, shading, sampling; no file written), each method in a process
of its own after one untimed render that builds the OpenCL program and whose image the errors
are measured on (about 5 minutes at 1920x1080 on 2 quiet cores, estimated from a 960x540
run; bench/README.md). Errors are root mean
square differences of the beauty RGBA from the reference's, over three sets of pixels: `rms`
every pixel; `edge_rms` the edge pixels, those whose 16 uniform samples hit more than one
surface (object and material; a miss counts as one): silhouettes and boundaries, found from
samples, not from the adaptive test; `changed_rms` the pixels antialiasing changes, where the
reference differs from the one-sample render by more than CHANGED in a channel (edges, and
highlights smaller than a pixel).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from phongcast import Camera, Light, Material, Mesh, RenderOptions, Scene, SceneObject, render
from phongcast.layers import Layers
from phongcast.shapes import torus

KS = (1, 2, 4, 8)
REFERENCE_SAMPLES = 256
CHANGED = 0.01  # a pixel whose reference is this far from its one-sample value
FULL_SIZE, QUICK_SIZE = (1920, 1080), (192, 108)


def bumpy_torus(sections: int = 264) -> Mesh:
    """A torus of sections^2 triangles (69,696 at 264) with bumps along its normals: a mesh
    with self-occlusion, silhouettes that turn, and smooth shading between them."""
    base = torus(1.0, 0.42, sections)
    a = np.arctan2(-base.positions[:, 2], base.positions[:, 0])
    b = np.arcsin(np.clip(base.normals[:, 1], -1, 1))
    bump = 0.07 * np.sin(11 * a) * np.cos(5 * b + 2 * a)
    return Mesh(positions=base.positions + base.normals * bump[:, None], faces=base.faces,
                name="bumpy torus")


LIGHTS = (Light(kind="point", position=(2.0, 3.0, 3.0), intensity=14.0),
          Light(kind="directional", direction=(-1.0, -0.5, -1.0), intensity=0.3,
                color=(0.8, 0.9, 1.0)))
MATERIALS = {"glossy": Material(diffuse=(0.75, 0.3, 0.2), specular=(0.6, 0.6, 0.6),
                                shininess=40.0),
             "matte": Material(diffuse=(0.45, 0.45, 0.5)),
             "thin": Material(diffuse=(0.9, 0.85, 0.7), specular=(0.3, 0.3, 0.3))}


def mesh_scene(width: int, height: int) -> Scene:
    return Scene(camera=Camera(position=(0.0, 1.6, 3.0), look_at=(0.0, -0.1, 0.0), fov=45.0),
                 width=width, height=height, materials=MATERIALS, lights=LIGHTS,
                 objects=(SceneObject(mesh=bumpy_torus(), material="glossy",
                                      rotate=(20.0, 0.0, 10.0)),
                          SceneObject(shape="plane", material="matte",
                                      shape_params={"size": 5.0}, translate=(0.0, -0.8, 0.0))),
                 ambient=(0.04, 0.04, 0.05), background=(0.1, 0.12, 0.15))


def sphere_scene(width: int, height: int) -> Scene:
    return Scene(camera=Camera(position=(0.0, 0.0, 3.2), fov=50.0), width=width, height=height,
                 materials=MATERIALS, lights=LIGHTS,
                 objects=(SceneObject(shape="sphere", material="glossy",
                                      shape_params={"radius": 1.0, "subdivisions": 5}),),
                 ambient=(0.04, 0.04, 0.05), background=(0.1, 0.12, 0.15))


def thin_scene(width: int, height: int, count: int = 40) -> Scene:
    """count thin boxes, 0.002 to 0.02 wide (0.8 to 8 pixels at 1920x1080), at many angles,
    before a wall."""
    rng = np.random.default_rng(7)
    boxes = tuple(
        SceneObject(shape="box", material="thin",
                    shape_params={"extents": (float(w), 2.4, float(w))},
                    translate=(float(x), 0.0, float(z)), rotate=(0.0, 0.0, float(angle)))
        for w, x, z, angle in zip(rng.uniform(0.002, 0.02, count), rng.uniform(-1.6, 1.6, count),
                                  rng.uniform(-0.5, 0.5, count), rng.uniform(-40, 40, count),
                                  strict=True))
    wall = SceneObject(shape="plane", material="matte", shape_params={"size": 8.0},
                       rotate=(90.0, 0.0, 0.0), translate=(0.0, 0.0, -1.0))
    return Scene(camera=Camera(position=(0.0, 0.0, 3.2), fov=50.0), width=width, height=height,
                 materials=MATERIALS, lights=LIGHTS, objects=(*boxes, wall),
                 ambient=(0.04, 0.04, 0.05), background=(0.1, 0.12, 0.15))


SCENES = {"mesh": mesh_scene, "sphere": sphere_scene, "thin": thin_scene}


def timed(name: str, size: tuple[int, int], options: RenderOptions, repeats: int
          ) -> tuple[float, np.ndarray, dict]:
    """The median seconds of `repeats` whole renders of one method, in a process of its own
    after one untimed render: in a process that has just freed another method's gigabytes,
    this virtual machine hands pages back one at a time, and whichever method came next paid
    for it (adaptive after uniform took 2.5 s instead of 0.9, measured). With them the
    untimed render's beauty and stats, which that process hands back in files: each render of
    a method is the same, and the largest methods are rendered no more than they are timed."""
    with tempfile.TemporaryDirectory(prefix="phongcast-antialias-") as folder:
        done = subprocess.run([sys.executable, __file__, "--time-one", name,
                               f"{size[0]}x{size[1]}", str(options.samples), options.sampling,
                               str(repeats), folder], capture_output=True, text=True,
                              check=False)
        if done.returncode != 0:
            raise RuntimeError(f"timing {name} {options} failed: {done.stderr.strip()}")
        beauty = np.load(Path(folder) / "beauty.npy")
        stats = json.loads((Path(folder) / "stats.json").read_text())
    return float(done.stdout.strip().splitlines()[-1]), beauty, stats


def time_one(name: str, size: tuple[int, int], samples: int, sampling: str,
             repeats: int, folder: Path) -> float:
    scene = SCENES[name](*size)
    options = RenderOptions(samples=samples, sampling=sampling)  # every layer
    result = render(scene, options)  # the warm-up: the OpenCL program built, untimed
    np.save(folder / "beauty.npy", result.layers.beauty)
    (folder / "stats.json").write_text(json.dumps(result.stats()))
    del result
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        render(scene, options)
        seconds.append(time.perf_counter() - start)
    return statistics.median(seconds)


def target(pairs: int, size: tuple[int, int] = FULL_SIZE) -> dict:
    """The issue's target: the one-sample render and adaptive 16 samples of the mesh, taken
    alternately in one process (`pairs` of each after one untimed of each), so that load that
    comes and goes on a shared machine weighs on both alike; their medians and ratio."""
    scene = mesh_scene(*size)
    methods = (RenderOptions(), RenderOptions(samples=16))
    for options in methods:
        render(scene, options)
    seconds: list[list[float]] = [[], []]
    for _ in range(pairs):
        for i, options in enumerate(methods):
            start = time.perf_counter()
            result = render(scene, options)
            seconds[i].append(time.perf_counter() - start)
    one, adaptive = (statistics.median(s) for s in seconds)
    return {"size": list(size), "pairs": pairs, "one_sample_s": seconds[0],
            "adaptive16_s": seconds[1], "median_one_sample_s": one,
            "median_adaptive16_s": adaptive, "ratio": adaptive / one,
            "adaptive16_stages": {k: v for k, v in result.stats().items()
                                  if isinstance(v, float)}}


def rms(a: np.ndarray, b: np.ndarray, where: np.ndarray | None = None) -> float:
    d = (a.astype(np.float64) - b)[where if where is not None else ...]
    return math.sqrt(float(np.mean(d * d))) if d.size else 0.0


def edge_pixels(scene: Scene) -> np.ndarray:
    """(H, W) True where a pixel's 16 uniform samples hit more than one surface."""
    result = render(scene, samples=16, sampling="uniform", layers=("beauty",),
                    memory_budget=2**62)  # the samples' hits kept, whatever their size
    g = result.geometry
    prim = np.concatenate([h.prim for h in result.sampling.hits]).reshape(-1, 16)
    surface = np.where(prim >= 0, g.face_object[np.maximum(prim, 0)].astype(np.int64)
                       * len(g.materials) + g.face_material[np.maximum(prim, 0)], -1)
    return (surface.min(axis=1) != surface.max(axis=1)).reshape(scene.height, scene.width)


def measure(name: str, size: tuple[int, int], ks: tuple[int, ...], reference_samples: int,
            repeats: int, log=print) -> list[dict]:
    scene = SCENES[name](*size)
    beauty = ("beauty",)
    reference = render(scene, samples=reference_samples, sampling="uniform",
                       layers=beauty).layers.beauty.astype(np.float64)
    edges, changed = edge_pixels(scene), None
    methods = [RenderOptions(samples=k * k, sampling=sampling)  # every layer
               for k in ks for sampling in ("uniform", "adaptive")
               if k > 1 or sampling == "uniform"]  # one sample a pixel: nothing to refine
    rows = []
    for options in methods:
        k, sampling = math.isqrt(options.samples), options.sampling
        seconds, got, stats = timed(name, size, options, repeats)
        if changed is None:  # the first method is the one-sample render
            changed = (np.abs(reference - got) > CHANGED).any(axis=-1)
        rows.append({"scene": name, "width": size[0], "height": size[1],
                     "triangles": stats["triangles"], "sampling": sampling, "k": k,
                     "samples": k * k, "seconds": seconds,
                     "refined": stats.get("refined", 0.0),
                     "samples_traced": stats.get("samples_traced", size[0] * size[1]),
                     "rms": rms(got, reference), "edge_rms": rms(got, reference, edges),
                     "changed_rms": rms(got, reference, changed),
                     "edge_pixels": float(edges.mean()),
                     "changed_pixels": float(changed.mean())})
        r = rows[-1]
        log(f"{name} {sampling:8} k={k}: {seconds:.3f} s, refined {r['refined']:.3f}, "
            f"rms {r['rms']:.4g}, edge rms {r['edge_rms']:.4g}, changed rms "
            f"{r['changed_rms']:.4g}")
    return rows


def chart(rows: list[dict], path: Path, title: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.ticker import NullFormatter

    names = list(dict.fromkeys(r["scene"] for r in rows))
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 4.0), squeeze=False)
    for ax, name in zip(axes[0], names, strict=True):
        one = [r for r in rows if r["scene"] == name and r["k"] == 1]
        for sampling, color in (("uniform", "C0"), ("adaptive", "C3")):
            line = one + [r for r in rows if r["scene"] == name and r["sampling"] == sampling
                          and r["k"] > 1]
            x = [r["seconds"] for r in line]
            ax.plot(x, [max(r["edge_rms"], 1e-6) for r in line], "o-", color=color,
                    label=f"{sampling}, edge pixels")
            ax.plot(x, [max(r["rms"], 1e-6) for r in line], "s:", color=color, alpha=0.6,
                    label=f"{sampling}, every pixel")
            for r in line:
                ax.annotate(f"{r['samples']}", (r["seconds"], max(r["edge_rms"], 1e-6)),
                            fontsize=7, xytext=(3, 3), textcoords="offset points")
        r0 = one[0] if one else line[0]
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())  # crowded labels within a decade
        ax.set_xlabel("seconds a render")
        ax.set_ylabel(f"RMS error vs {REFERENCE_SAMPLES}-sample uniform")
        ax.set_title(f"{name}: {r0['triangles']:,} triangles, {r0['width']}x{r0['height']}",
                     fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("-o", "--output", type=Path, default=Path("bench-results"))
    parser.add_argument("--quick", action="store_true",
                        help=f"{QUICK_SIZE[0]}x{QUICK_SIZE[1]}, one run a point")
    parser.add_argument("--scenes", default=",".join(SCENES), help="comma-separated")
    parser.add_argument("--size", help="WxH (default 1920x1080; quick: 192x108)")
    parser.add_argument("--ks", default=",".join(map(str, KS)), help="k of k x k, commas")
    parser.add_argument("--reference-samples", type=int, default=REFERENCE_SAMPLES)
    parser.add_argument("--repeats", type=int, help="timed renders a point (default 3, quick 1)")
    parser.add_argument("--no-chart", action="store_true")
    parser.add_argument("--target", type=int, metavar="PAIRS",
                        help="only the issue's target: PAIRS alternate one-sample and adaptive "
                             "16 renders of the mesh (at --size, default 1920x1080)")
    parser.add_argument("--time-one", nargs=6,
                        metavar=("SCENE", "WxH", "N", "SAMPLING", "R", "FOLDER"),
                        help=argparse.SUPPRESS)  # the timing process of one method
    args = parser.parse_args(argv)
    if args.time_one:
        name, wxh, samples, sampling, repeats, folder = args.time_one
        size = tuple(int(v) for v in wxh.split("x"))
        print(time_one(name, size, int(samples), sampling, int(repeats), Path(folder)))
        return 0
    size = tuple(int(v) for v in args.size.split("x")) if args.size else (
        QUICK_SIZE if args.quick else FULL_SIZE)
    if args.target:
        print(json.dumps(target(args.target, size)))
        return 0
    repeats = args.repeats or (1 if args.quick else 3)
    ks = tuple(int(k) for k in args.ks.split(","))
    rows = []
    for name in args.scenes.split(","):
        rows += measure(name, size, ks, args.reference_samples, repeats,
                        log=lambda line: print(line, file=sys.stderr))
    from phongcast.bench.run import header

    command = "bench/antialias.py " + " ".join(argv if argv is not None else sys.argv[1:])
    doc = {"header": header(SimpleNamespace(repeats=repeats), args.quick, command)
           | {"reference_samples": args.reference_samples, "changed_threshold": CHANGED,
              "layers": list(Layers.select(("beauty",)))},
           "rows": rows}
    args.output.mkdir(parents=True, exist_ok=True)
    (args.output / "antialias.json").write_text(json.dumps(doc, indent=1))
    if not args.no_chart:
        h = doc["header"]
        chart(rows, args.output / "antialias.png",
              f"Antialiasing: error against time, {h['cpu']}, {h['cores']} cores")
    print(json.dumps({"wrote": str(args.output / "antialias.json"), "points": len(rows)}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
