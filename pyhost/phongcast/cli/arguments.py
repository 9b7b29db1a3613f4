"""The command line's arguments: the parser of every command, and the checks of each option's
value. Only what the parser needs is imported, so that --help, --version and a usage error
start at once; each command imports the pipeline it runs (cli/__init__.py)."""

from __future__ import annotations

import argparse
import difflib
import math
import re
from pathlib import Path
from typing import NoReturn

from ..choices import (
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
from ..errors import printable
from ..version import VERSION
from .console import EXIT_BAD_INPUT

ALL_LAYERS = tuple(LAYER_CHANNELS)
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
    from ..layers import Layers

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


def parser() -> argparse.ArgumentParser:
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
    r.set_defaults(command_parser=r)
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
    s.set_defaults(command_parser=s)
    parser.commands["sequence"] = s

    d = commands.add_parser(
        "devices", help="list OpenCL platforms and devices",
        description="List the OpenCL devices; '*' marks the one render uses by default.",
        epilog="example: phongcast devices")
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
    parser.commands["bench"] = b

    i = commands.add_parser(
        "info", help="print an EXR's phongcast metadata and layers",
        description="Print the metadata phongcast wrote into an EXR (version, scene and its "
                    "hash, device, precision, camera) and its layers.",
        epilog="example: phongcast info lights.exr")
    i.add_argument("exr", type=Path, help="an EXR written by phongcast render")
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
    parser.commands["figure"] = f
    return parser

