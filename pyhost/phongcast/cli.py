"""The command line: `phongcast render`, `sequence`, `devices`, `bench`, `info` and `figure`.
Each command is a thin layer over the public Python API (phongcast/__init__.py, bench/,
figures.py): parse, call, report."""

from __future__ import annotations

import argparse
import contextlib
import difflib
import json
import math
import os
import re
import signal
import sys
import time
import traceback
import warnings
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

from .choices import (
    BACKENDS,
    DEFAULT_COMPRESSION,
    DEFAULT_LAYERS,
    DEFAULT_MEMORY_BUDGET,
    EXR_COMPRESSIONS,
    FIGURES,
    FILTERS,
    LAYER_CHANNELS,
    MAX_FRAME,
    MAX_SAMPLES,
    MAX_SIDE,
    PRECISIONS,
    SAMPLINGS,
    square_root,
)
from .errors import FieldError, OpenCLError, SceneError, printable
from .progress import Progress
from .stats import process_seconds
from .version import VERSION

if TYPE_CHECKING:
    from .pipeline import RenderOptions
    from .sequence import Sequence

# Only what the parser needs is imported above: each command imports the pipeline it runs, so
# that --help and --version start at once.
ALL_LAYERS = tuple(LAYER_CHANNELS)

EXIT_BAD_INPUT = 2
MAX_EXPOSURE = 64  # stops: 2^64 keeps every float32 pixel finite
MAX_BUDGET_GIB = 2**20  # a pebibyte: beyond any machine, and its messages stay numbers


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line like every other error (argparse would print
    the whole usage first), names the nearest option or choice to a typo, and points at the
    help of the command it concerns (`phongcast render --help`)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.commands: dict[str, _Parser] = {}

    def parse_args(self, args=None, namespace=None):  # type: ignore[override]
        # Unknown options reach the top parser; the command they were given to explains them.
        parsed, extras = self.parse_known_args(args, namespace)
        if extras:
            command = self.commands.get(getattr(parsed, "command", None) or "", self)
            command.unknown(extras[0])
        return parsed

    def unknown(self, word: str) -> NoReturn:
        options = [s for action in self._actions for s in action.option_strings]
        near = difflib.get_close_matches(word.split("=", 1)[0], options, n=1, cutoff=0.6) \
            if word.startswith("-") else []
        hint = f" (did you mean {near[0]}?)" if near else ""
        self.error(f"unrecognized argument {word!r}{hint}")

    def error(self, message: str) -> NoReturn:
        choice = re.search(r"invalid choice: '(.*?)' \(choose from (.*)\)$", message)
        if choice:
            near = difflib.get_close_matches(choice.group(1),
                                             re.findall(r"'([^']*)'", choice.group(2)), n=1)
            if near:
                message += f"; did you mean '{near[0]}'?"
        self.exit(EXIT_BAD_INPUT, f"phongcast: error: {printable(message)} "
                                  f"(see '{self.prog} --help')\n")


def _parsed(text: str, convert: type, what: str):
    """text as int or float, or the option's one-line error."""
    try:
        return convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be {what}, got {text!r}") from None


def _side(text: str) -> int:
    value = _parsed(text, int, "an integer")
    if not 1 <= value <= MAX_SIDE:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_SIDE}, got {value}")
    return value


def _exposure(text: str) -> float:
    value = _parsed(text, float, "a number of stops")
    if not -MAX_EXPOSURE <= value <= MAX_EXPOSURE:  # NaN fails too
        raise argparse.ArgumentTypeError(f"must be from -{MAX_EXPOSURE} to {MAX_EXPOSURE}, "
                                         f"got {text}")
    return value


def _gib(text: str) -> int:
    value = _parsed(text, float, "a number of GiB")
    if not 0 < value <= MAX_BUDGET_GIB:  # NaN and inf fail too
        raise argparse.ArgumentTypeError(f"must be a number of GiB above 0, at most "
                                         f"{MAX_BUDGET_GIB}, got {text}")
    return max(int(value * 2**30), 1)


def _depth(text: str) -> float:
    value = _parsed(text, float, "a number")
    if math.isnan(value):
        raise argparse.ArgumentTypeError(f"must be a number, got {text}")
    return value


OUTPUT_SUFFIXES = (".exr", ".png")


def _output(text: str) -> Path:
    """-o: an EXR or, for the beauty alone, a PNG; the suffix says which."""
    path = Path(text)
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        got = f"'{path.suffix}'" if path.suffix else "none"
        raise argparse.ArgumentTypeError(f"must end in .exr (every layer) or .png (the beauty "
                                         f"as an sRGB preview), got {got}: {text!r}")
    return path


def _png(text: str) -> Path:
    path = Path(text)
    if path.suffix.lower() != ".png":
        got = f"'{path.suffix}'" if path.suffix else "none"
        raise argparse.ArgumentTypeError(f"must end in .png (a PNG is written), got {got}: "
                                         f"{text!r}")
    return path


def _samples(text: str) -> int:
    """--samples: k*k, a perfect square."""
    value = _parsed(text, int, "a whole number of samples")
    if not (1 <= value <= MAX_SAMPLES and square_root(value)):
        raise argparse.ArgumentTypeError(f"must be a perfect square k*k from 1 to {MAX_SAMPLES} "
                                         f"(1, 4, 9, 16, 25, ...), got {value}")
    return value


def _layers(text: str) -> tuple[str, ...]:
    """--layers: 'all', or a comma-separated list of layer names (the beauty is always kept)."""
    from .layers import Layers

    names = tuple(name.strip() for name in text.split(","))
    if "all" in names:
        names = (*Layers.ALL, *(name for name in names if name != "all"))
    if not all(names):
        raise argparse.ArgumentTypeError(f"needs layer names separated by commas, such as "
                                         f"beauty or depth,normal; got {text!r}")
    try:
        return Layers.select(names)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def _frame(text: str) -> int:
    value = _parsed(text, int, "a frame number")
    if not 0 <= value <= MAX_FRAME:
        raise argparse.ArgumentTypeError(f"must be from 0 to {MAX_FRAME}, got {value}")
    return value


def _frame_range(text: str) -> tuple[int | None, int | None]:
    """--frames A:B, both included; either may be left out (the sequence's first, last)."""
    first, colon, last = text.partition(":")
    if not colon:
        raise argparse.ArgumentTypeError(f"must be FIRST:LAST, such as 0:47, 10: or :5, got "
                                         f"{text!r}")
    return (_frame(first) if first else None, _frame(last) if last else None)


def _workers(text: str) -> int:
    value = _parsed(text, int, "a number of worker processes")
    if not 1 <= value <= 256:
        raise argparse.ArgumentTypeError(f"must be from 1 to 256, got {value}")
    return value


def _add_render_options(r: argparse.ArgumentParser) -> None:
    """The options `render` and `sequence` share: how each image is rendered."""
    r.add_argument("--width", type=_side, help="image width (default: the scene's)")
    r.add_argument("--height", type=_side, help="image height (default: the scene's)")
    r.add_argument("--backend", choices=BACKENDS, default="opencl",
                   help="opencl (default) or numpy, the float64 reference")
    r.add_argument("--precision", choices=PRECISIONS,
                   help="OpenCL precision: fast (float32, the default), accurate (float64, 1e-5 "
                        "of the reference) or auto (1e-5, float32 where its bound allows: "
                        "float64 only for shininess above 6.49 and lights float32 cannot "
                        "resolve)")
    r.add_argument("--device", type=int, metavar="N",
                   help="OpenCL device index from 'phongcast devices' (default: first CPU)")
    r.add_argument("--exposure", type=_exposure, default=0.0, metavar="EV",
                   help=f"PNG preview exposure in stops, from -{MAX_EXPOSURE} to {MAX_EXPOSURE} "
                        "(default 0)")
    r.add_argument("--layers", type=_layers, default=DEFAULT_LAYERS, metavar="NAMES",
                   help="the layers to shade and write besides the beauty: a comma-separated "
                        f"list of {', '.join(ALL_LAYERS[1:])}, or all (default: "
                        f"{','.join(DEFAULT_LAYERS[1:])}); 'beauty' alone writes the beauty "
                        "only, a fifth of the bytes. position is the world position (EXR P), "
                        "id the object and material index (id.object, id.material, -1 on a "
                        "miss), shadow the share of shadow-casting lights reaching a pixel")
    r.add_argument("--transparent", action="store_true",
                   help="pixels that hit nothing are RGBA 0 even where the scene has a "
                        "background colour (default: the background, opaque)")
    r.add_argument("--depth-miss", type=_depth, default=math.inf, metavar="VALUE",
                   help="the depth (Z) of pixels that hit nothing (default: inf)")
    r.add_argument("--shadows", action="store_true",
                   help="lights cast shadows unless the scene says otherwise for one (shadows "
                        "= false): one Embree occlusion ray per pixel and light that could "
                        "light it; the shadow layer shows which lights reach each pixel")
    r.add_argument("--memory-budget", type=_gib, default=DEFAULT_MEMORY_BUDGET, metavar="GIB",
                   help="refuse renders whose pixels and geometry would need more, and input "
                        "files over an eighth of it (default "
                        f"{DEFAULT_MEMORY_BUDGET // 2**30}; docs/hostile.md); --samples works "
                        "in tiles of samples within it")
    r.add_argument("--no-cache", action="store_true",
                   help="parse every mesh file afresh and cache none (PHONGCAST_NO_CACHE=1; "
                        "docs/caches.md)")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="phongcast",
        description="Ray cast a scene with Embree and shade it with the Phong model in OpenCL.")
    parser.add_argument("--version", action="version", version=f"phongcast {VERSION}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = commands.add_parser(
        "render", help="render a scene to an EXR (and a PNG preview)",
        description="Render SCENE to a multi-layer EXR: beauty RGBA (premultiplied), the layers\n"
                    "diffuse, specular, ambient, emissive, depth Z and normal N (--layers keeps\n"
                    "fewer, or adds the world position P and the ids). SCENE is a TOML scene, a\n"
                    "glTF file, or any mesh file (.obj, .ply, .stl, .off) rendered on its own:\n"
                    "framed by a camera, under the default light rig (docs/scene-format.md).\n"
                    "-o OUT.png writes the beauty as an sRGB PNG instead of an EXR.",
        epilog="examples: phongcast render scenes/lights.toml -o lights.exr --png lights.png "
               "--stats\n          phongcast render bunny.obj -o bunny.png\n"
               "          phongcast render scenes/terms.toml -o terms.exr "
               "--lights-from scenes/lights.toml\n          phongcast render "
               "scenes/default.toml -o comp.exr --layers depth,position,id --transparent\n"
               "          phongcast render scenes/default.toml -o shadows.exr --shadows "
               "--layers all\n          phongcast render scenes/default.toml -o smooth.exr "
               "--samples 16 --stats   (antialiased)\n          phongcast render "
               "scenes/lights.toml -o small.exr --half --compression zip",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    r.add_argument("scene", type=Path,
                   help="scene file: TOML, glTF (.gltf, .glb) or a mesh (.obj, .ply, .stl, .off)")
    r.add_argument("-o", "--output", type=_output, required=True, metavar="OUT.exr|OUT.png",
                   help="the EXR to write, or a PNG of the beauty alone")
    r.add_argument("--png", type=_png, metavar="OUT.png",
                   help="also write an sRGB preview beside the EXR")
    r.add_argument("--compression", choices=EXR_COMPRESSIONS, default=DEFAULT_COMPRESSION,
                   type=str.lower, metavar="NAME",
                   help=f"EXR compression: {', '.join(EXR_COMPRESSIONS)} (default "
                        f"{DEFAULT_COMPRESSION}; README: sizes and times)")
    r.add_argument("--half", action="store_true",
                   help="colour layers as half floats (depth, normal, position and ids stay "
                        "float32); values above 65504 are clamped, with a warning")
    _add_render_options(r)
    r.add_argument("--samples", type=_samples, default=1, metavar="N",
                   help="antialiasing: N = k*k stratified, jittered samples a pixel (4, 9, 16, "
                        "...) where the image needs them (see --sampling); alpha becomes the "
                        "coverage. Default 1: the pixel centre")
    r.add_argument("--sampling", choices=SAMPLINGS, default="adaptive",
                   help="adaptive (default): one sample a pixel first, then N in the pixels at "
                        "an edge (object, material, depth, normal or colour); uniform: N in "
                        "every pixel")
    r.add_argument("--filter", choices=FILTERS, default="box",
                   help="how samples become pixels: box over the pixel (default), or gaussian "
                        "or blackman-harris of radius 1.5 pixels (docs/antialiasing.md)")
    r.add_argument("--frame", type=_frame, metavar="K",
                   help="render frame K of the scene's [sequence], the same image bit for bit "
                        "as 'phongcast sequence' makes of it")
    r.add_argument("--stats", action="store_true",
                   help="print one JSON line: the seconds of each stage of the whole process "
                        "and its wall time (README), whether the kernel was compiled or came "
                        "from PoCL's cache, device, image size")
    r.add_argument("--lights-from", type=Path, action="append", default=[], metavar="FILE",
                   help="relight: also shade the [[lights]] of FILE on the same hit buffer, "
                        "without tracing again, into OUT-<FILE stem>.exr (and .png); repeatable")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--verbose", action="store_true",
                   help="show OpenCL build logs, and the traceback of an internal error")
    r.set_defaults(run=_render, command_parser=r)
    parser.commands["render"] = r

    s = commands.add_parser(
        "sequence", help="render the frames of a scene's [sequence], here or on a Dask cluster",
        description="Render the frames of SCENE's [sequence] (docs/scene-format.md: a frame "
                    "range, a camera orbit, keyframed values) to numbered EXRs (and PNGs). "
                    "One process by default, keeping the meshes, BVH and kernel for every "
                    "frame; --workers N renders on a local Dask cluster of N processes, "
                    "--scheduler on a running one (docs/cluster.md).",
        epilog="examples: phongcast sequence scenes/turntable.toml -o 'frames/frame-####.exr' "
               "--png 'frames/frame-####.png'\n          phongcast sequence turntable.toml -o "
               "'frames/f-####.exr' --frames 0:11 --workers 2\n          phongcast sequence "
               "turntable.toml -o 'frames/f-####.exr' --scheduler tcp://render-head:8786 --resume",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    s.add_argument("scene", type=Path, help="a TOML scene file with a [sequence]")
    s.add_argument("-o", "--output", required=True, metavar="PATTERN.exr",
                   help="the EXRs: a name with a run of # for the frame number, zero-padded "
                        "(frames/frame-####.exr); its folder is made if missing")
    s.add_argument("--png", metavar="PATTERN.png", help="also write sRGB previews, named so")
    s.add_argument("--frames", type=_frame_range, metavar="A:B",
                   help="render frames A to B (both included) of the sequence's range")
    where = s.add_mutually_exclusive_group()
    where.add_argument("--workers", type=_workers, metavar="N",
                       help="render on a local Dask cluster of N worker processes, which "
                            "share this machine's cores (cores/N threads each)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="render on the Dask cluster of the scheduler at ADDRESS "
                            "(tcp://host:8786)")
    s.add_argument("--resume", action="store_true",
                   help="skip frames whose EXR (and PNG) exist complete, of this scene file "
                        "and frame; render the others")
    _add_render_options(s)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--verbose", action="store_true",
                   help="show the traceback of an internal error")
    s.set_defaults(run=_sequence, command_parser=s)
    parser.commands["sequence"] = s

    d = commands.add_parser(
        "devices", help="list OpenCL platforms and devices",
        description="List the OpenCL devices; '*' marks the one render uses by default.",
        epilog="example: phongcast devices")
    d.set_defaults(run=_devices)
    parser.commands["devices"] = d

    b = commands.add_parser(
        "bench", help="measure every shading method: speed, accuracy, the memory floor",
        description="Benchmark every shading method on the same hit buffers in one run (median "
                    "of repeated runs after a warm-up, error against the float64 reference, "
                    "time as a multiple of the memory floor), with sweeps of image size, "
                    "lights, shininess and mesh size. Writes DIR/bench.json and charts.",
        epilog="example: phongcast bench --quick -o bench-results")
    b.add_argument("-o", "--output", type=Path, default=Path("bench-results"), metavar="DIR",
                   help="folder for bench.json and the charts (default: bench-results)")
    b.add_argument("--quick", action="store_true",
                   help="small sizes and few repeats: about a minute at most")
    b.add_argument("--no-charts", action="store_true", help="write the JSON only")
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.set_defaults(run=_bench)
    parser.commands["bench"] = b

    i = commands.add_parser(
        "info", help="print an EXR's phongcast metadata and layers",
        description="Print the metadata phongcast wrote into an EXR (version, scene and its "
                    "hash, device, precision, camera) and its layers.",
        epilog="example: phongcast info lights.exr")
    i.add_argument("exr", type=Path, help="an EXR written by phongcast render")
    i.set_defaults(run=_info)
    parser.commands["info"] = i

    f = commands.add_parser(
        "figure", help="render the Phong lecture's figures from shipped scenes",
        description="Render figures of the Phong lecture into DIR as PNG: terms (the five "
                    "panels: diffuse, specular, ambient, emissive, sum), lobe (the specular "
                    "lobe for sh = 1, 2, 64), incidence (diffuse under four incident angles), "
                    "lights (point, spot and directional side by side), or all.",
        epilog="example: phongcast figure all -o docs/figures")
    f.add_argument("names", nargs="+", choices=[*FIGURES, "all"], metavar="NAME",
                   help=f"one or more of {', '.join(FIGURES)}, or all")
    f.add_argument("-o", "--output", type=Path, required=True, metavar="DIR",
                   help="the folder for the PNGs (made if missing)")
    f.set_defaults(run=_figure)
    parser.commands["figure"] = f
    return parser


def _contradiction(args: argparse.Namespace) -> str | None:
    """Why the render options given contradict each other, or None."""
    png_only = args.output.suffix.lower() == ".png"
    if args.backend == "numpy" and args.precision is not None:
        return "--precision is the OpenCL shader's; --backend numpy is the float64 reference"
    if args.backend == "numpy" and args.device is not None:
        return "--device picks an OpenCL device; --backend numpy runs on NumPy"
    if png_only and args.png is not None:
        return f"-o {args.output} writes the PNG already; --png is a preview beside an EXR"
    if png_only and args.layers != DEFAULT_LAYERS and args.layers != ("beauty",):
        return f"-o {args.output} writes the beauty alone; --layers needs an EXR output"
    if png_only and args.depth_miss != math.inf:
        return f"-o {args.output} writes no depth; --depth-miss needs an EXR output"
    if args.exposure != 0 and not png_only and args.png is None:
        return "--exposure sets the PNG preview's; no PNG is written (add --png OUT.png)"
    return None


def _figure(args: argparse.Namespace) -> int:
    from .figures import make_figures

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise SceneError(args.output, "", "figures need matplotlib: pip install "
                                          "'phongcast[bench]'") from None
    if args.output.exists() and not args.output.is_dir():
        raise SceneError(args.output, "", "is a file, not a folder for the figures")
    args.output.mkdir(parents=True, exist_ok=True)
    for path in make_figures(args.names, args.output):
        print(f"phongcast: wrote {path}")
    return 0


def _bench(args: argparse.Namespace) -> int:
    if args.output.exists() and not args.output.is_dir():
        raise SceneError(args.output, "", "is a file, not a folder for the results")
    charts = not args.no_charts
    if charts:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise SceneError(args.output, "", "charts need matplotlib: pip install "
                                              "'phongcast[bench]', or pass --no-charts") from None
    from .bench.run import main as bench_main

    return bench_main(args.output, args.quick, charts, args.quiet)


def _relit_path(out: Path | None, lights_file: Path) -> Path | None:
    return None if out is None else out.with_name(f"{out.stem}-{lights_file.stem}{out.suffix}")


def _options(args: argparse.Namespace) -> RenderOptions:
    from .pipeline import RenderOptions

    return RenderOptions(width=args.width, height=args.height, backend=args.backend,
                         precision=args.precision or "fast", device=args.device,
                         memory_budget=args.memory_budget, layers=args.layers,
                         transparent=args.transparent, depth_miss=args.depth_miss,
                         shadows=True if args.shadows else None,
                         # render's own: a sequence renders a pixel's centre
                         samples=getattr(args, "samples", 1),
                         sampling=getattr(args, "sampling", "adaptive"),
                         filter=getattr(args, "filter", "box"))


def _sequence_of(scene_file: Path, scene) -> Sequence:
    from .readers import load_sequence

    sequence = load_sequence(scene_file, scene)
    if sequence is None:
        raise SceneError(scene_file, "sequence", "is required: the scene has no [sequence]")
    return sequence


def _no_cache(args: argparse.Namespace) -> None:
    if args.no_cache:  # in the environment: a sequence's worker processes inherit it
        os.environ["PHONGCAST_NO_CACHE"] = "1"


def _render(args: argparse.Namespace) -> int:
    startup = process_seconds()  # interpreter, this module's imports, the arguments
    clock = time.perf_counter()
    from . import check_outputs, load_lights, load_scene, render

    before = {"startup": startup, "imports": time.perf_counter() - clock}
    contradiction = _contradiction(args)
    if contradiction is not None:
        args.command_parser.error(contradiction)
    png_only = args.output.suffix.lower() == ".png"
    if png_only:  # the PNG is the beauty: no layer is shaded for nothing
        args.png, args.output, args.layers = args.output, None, ("beauty",)
    _no_cache(args)
    options = _options(args)
    if args.frame is not None:
        return _render_frame(args, options)
    clock = time.perf_counter()
    budget = args.memory_budget
    scene = options.applied(load_scene(args.scene, budget))
    options.check_budget(scene)
    relit = [(f, _relit_path(args.output, f), _relit_path(args.png, f)) for f in args.lights_from]
    lights_files = tuple(args.lights_from)
    check_outputs(scene, args.output, args.png, *(p for _, exr, png in relit for p in (exr, png)),
                  inputs=lights_files)
    # every input checked before tracing
    lights = [load_lights(f, scene, budget) for f, _, _ in relit]
    before["scene"] = time.perf_counter() - clock
    # the stages of render (and shadows, when a light casts them; refine and samples when
    # supersampled) and its write; each relight, write
    shadows = any(light.casts_shadows(scene.shadows) for light in scene.lights)
    stages = 8 + shadows + 2 * options.supersampled + 2 * len(relit)
    how = {"compression": args.compression, "half": args.half}
    results = []
    try:
        with Progress(stages, "render", enabled=False if args.quiet else None,
                      delay=1.0) as bar:
            result = render(scene, options, on_stage=bar.step)
            written = result.write(args.output, args.png, args.exposure, inputs=lights_files,
                                   **how)
            bar.step("write")
            results = [(result, args.output, args.png, written)]
            for new_lights, (_, exr, png) in zip(lights, relit, strict=True):
                again = result.relight(new_lights)
                bar.step("relight")
                written = again.write(exr, png, args.exposure, inputs=lights_files, **how)
                bar.step("write")
                results.append((again, exr, png, written))
    except KeyboardInterrupt as err:  # say which outputs were written in full before it
        earlier = tuple(p for _, exr, png, _ in results for p in (exr, png) if p is not None)
        err.outputs_written = earlier + getattr(err, "outputs_written", ())
        raise
    whole = {"wall": process_seconds()}  # the process so far: what the user waited for
    for i, (done, exr, png, written) in enumerate(results):
        if args.stats:
            extra = {**before, **written, **whole} if i == 0 else written
            _print(json.dumps(done.stats() | {k: v if v is None else round(v, 6)
                                              for k, v in extra.items()} | how))
        else:
            written = " and ".join(str(p) for p in (exr, png) if p is not None)
            how = "" if done.traced else ", relit without tracing"
            if not done.traced and done.sampling is not None and done.sampling.hits is None:
                how = ", relit, its samples traced again (their hits exceeded the budget)"
            _print(printable(f"phongcast: wrote {written} ({done.scene.width}x"
                            f"{done.scene.height}, {done.device}{how})"))
    return 0


def _render_frame(args: argparse.Namespace, options: RenderOptions) -> int:
    """render --frame K: the frame as the sequence renders it (frames.render_frame)."""
    from . import check_outputs, load_scene
    from .frames import render_frame
    from .renderer import Renderer

    if args.lights_from:
        raise SceneError(args.lights_from[0], "", "--lights-from relights a scene, not a "
                                                  "frame of its [sequence] (--frame)")
    scene = load_scene(args.scene)
    sequence = _sequence_of(args.scene, scene.with_size(args.width, args.height))
    try:
        sequence.subrange(args.frame, args.frame)
    except FieldError as err:
        raise err.at(args.scene, "sequence") from None
    options.check_budget(scene.with_size(args.width, args.height))
    check_outputs(scene, args.output, args.png)
    result = render_frame(Renderer(options), scene, sequence, args.frame, args.output,
                          args.png, args.exposure)
    if args.stats:
        print(json.dumps(result.stats() | {"frame": args.frame}))
    else:
        written = f"{args.output}" + (f" and {args.png}" if args.png else "")
        print(f"phongcast: wrote {written} (frame {args.frame}, {result.scene.width}x"
              f"{result.scene.height}, {result.device})")
    return 0


def _sequence(args: argparse.Namespace) -> int:
    from . import check_outputs, load_scene
    from .frames import FramePattern
    from .sequencer import render_sequence

    _no_cache(args)
    exr = FramePattern(args.output)
    png = FramePattern(args.png) if args.png else None
    options = _options(args)
    scene = load_scene(args.scene)
    sized = scene.with_size(args.width, args.height)
    sequence = _sequence_of(args.scene, sized)
    options.check_budget(sized)
    try:
        frames = sequence.subrange(*(args.frames or (None, None)))
    except FieldError as err:
        raise err.at(args.scene, "sequence") from None
    first, last = frames.start, frames.stop - 1
    for pattern in (exr, png):
        if pattern is not None:
            folder = pattern.path(first).parent
            try:
                folder.mkdir(parents=True, exist_ok=True)
            except OSError as err:  # a file in the way, no permission
                raise SceneError(pattern.pattern, "", f"cannot make its folder {folder}: "
                                                      f"{err.strerror or err}") from None
    check_outputs(scene, *(p.path(k) for k in frames for p in (exr, png) if p is not None))
    start = time.perf_counter()
    with Progress(len(frames), "sequence", enabled=False if args.quiet else None) as bar:
        done = render_sequence(scene, sequence, exr, png, frames=frames, options=options,
                               exposure=args.exposure, workers=args.workers,
                               scheduler=args.scheduler, resume=args.resume,
                               on_frame=lambda k: bar.step(f"frame {k}"))
    seconds = time.perf_counter() - start
    skipped = len(frames) - len(done)
    rate = f", {len(done) / seconds:.2f} frames/s" if done else ""
    print(f"phongcast: wrote {len(done)} frame{'' if len(done) == 1 else 's'} of {first} to "
          f"{last} to {args.output}"
          + (f" and {args.png}" if png else "") + f" ({seconds:.1f} s{rate}"
          + (f"; {skipped} complete, skipped" if args.resume else "") + ")")
    return 0


def _info(args: argparse.Namespace) -> int:
    from .film import read_exr_info

    (width, height), metadata, layers = read_exr_info(args.exr)
    print(f"{args.exr}: {width}x{height}")
    for key, value in metadata.items():
        print(f"  {key}: {value}")
    print("  layers: " + ", ".join(f"{name} ({' '.join(channels)})"
                                   for name, channels in layers.items()))
    return 0


def _devices(args: argparse.Namespace) -> int:
    from .opencl import default_device_index, list_devices, no_device_reason

    devices = list_devices()
    if not devices:
        _print(printable(f"{no_device_reason()}; --backend numpy renders without OpenCL"))
        return 1
    chosen = default_device_index()
    for info in devices:
        mark = "*" if info.index == chosen else " "
        print(f"{mark} {info.index}: {info.platform} / {info.name} ({info.kind})")
    return 0


def _colour(text: str, code: str) -> str:
    """ANSI colour on a terminal only, and not when NO_COLOR is set (no-color.org)."""
    if sys.stderr is not None and sys.stderr.isatty() and not os.environ.get("NO_COLOR"):
        return f"\033[{code}m{text}\033[0m"
    return text


def _say(line: str) -> None:
    """One line on stderr; nothing if there is no stderr (closed: `2>&-`), so that a message
    that cannot be shown never changes the exit status."""
    if sys.stderr is None:
        return
    with contextlib.suppress(OSError, ValueError):  # ValueError: closed in Python
        print(line, file=sys.stderr, flush=True)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    _say(f"phongcast: {_colour('warning:', '33')} {printable(str(message))}")


def _error(message: str) -> None:
    _say(f"phongcast: {_colour('error:', '31')} {printable(message)}")


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP: unwinds like Ctrl-C (half-written outputs are removed on the way
    out), and exits with 128 + the signal's number, as a shell reports a process it killed."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _terminated(signum, frame) -> NoReturn:
    raise Terminated(signum)


CAUGHT_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    warnings.showwarning = _show_warning
    previous = _catch_signals()
    try:
        return _flushed(_run(args))
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)


def _catch_signals() -> dict[int, object]:
    """Make SIGTERM and SIGHUP unwind like Ctrl-C; returns the handlers to put back."""
    previous = {}
    for signum in CAUGHT_SIGNALS:
        try:
            if signal.getsignal(signum) is signal.SIG_DFL:
                previous[signum] = signal.signal(signum, _terminated)
        except ValueError:  # not the main thread: signals belong to whoever runs us
            break
    return previous


def _stdout_error(err: Exception) -> SceneError:
    return SceneError("standard output", "",
                      f"cannot be written: {getattr(err, 'strerror', None) or err}")


def _print(line: str) -> None:
    """A line on standard output; a full disk or a closed pipe behind it is bad output."""
    try:
        print(line)
    except (OSError, ValueError) as err:
        raise _stdout_error(err) from None


def _flushed(status: int) -> int:
    """Standard output written out now, so that a full disk or a closed pipe behind it is one
    line and a failing status, not a traceback when the interpreter exits."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError) as err:
        _error(str(_stdout_error(err)))
        with contextlib.suppress(OSError, ValueError):  # what it holds goes nowhere, quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_BAD_INPUT
    return status


def _run(args: argparse.Namespace) -> int:
    verbose = getattr(args, "verbose", False)
    try:
        return args.run(args)
    except SceneError as err:  # bad input, and outputs that cannot be written
        _error(str(err))
    except OpenCLError as err:
        _error(str(err))
        if verbose and err.log:
            _say(err.log)
    except KeyboardInterrupt as err:
        written = getattr(err, "outputs_written", ())
        done = (f"{' and '.join(str(p) for p in written)} written in full before it; "
                if written else "")
        _say(printable(f"phongcast: interrupted; {done}no file was left half-written"))
        return 128 + getattr(err, "signum", signal.SIGINT)
    except MemoryError:
        _error("out of memory; a smaller --width/--height needs less")
    except Exception as err:  # a bug, not bad input: still one line, the traceback on demand
        _error(f"internal error ({type(err).__name__}: {err}); --verbose shows the traceback")
        if verbose:
            traceback.print_exc()
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
