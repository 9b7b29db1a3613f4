"""The command line: `phongcast render`, `phongcast devices`. Each command is a thin layer over
the Python API (render.py): parse, call, report."""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import traceback
import warnings
from pathlib import Path
from typing import NoReturn

from . import __version__
from .opencl import PRECISIONS, OpenCLError
from .render import (
    BACKENDS,
    RenderOptions,
    check_outputs,
    opencl_shader,
    render,
    write_outputs,
)
from .scene import DEFAULT_MEMORY_BUDGET, MAX_SIDE, SceneError, load_scene, printable

EXIT_BAD_INPUT = 2
MAX_EXPOSURE = 64  # stops: 2^64 keeps every float32 pixel finite


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line like every other error (argparse would print
    the whole usage first)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"phongcast: error: {printable(message)} "
                                  f"(see '{self.prog} --help')\n")


def _side(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if not 1 <= value <= MAX_SIDE:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_SIDE}, got {value}")
    return value


def _exposure(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of stops, got {text!r}") from None
    if not -MAX_EXPOSURE <= value <= MAX_EXPOSURE:  # NaN fails too
        raise argparse.ArgumentTypeError(f"must be from -{MAX_EXPOSURE} to {MAX_EXPOSURE}, "
                                         f"got {text}")
    return value


def _gib(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of GiB, got {text!r}") from None
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"must be a finite number greater than 0, got {text}")
    return int(value * 2**30)


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="phongcast",
        description="Ray cast a scene with Embree and shade it with the Phong model in OpenCL.")
    parser.add_argument("--version", action="version", version=f"phongcast {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    r = commands.add_parser(
        "render", help="render a scene to an EXR (and a PNG preview)",
        description="Render SCENE to a multi-layer EXR: beauty RGBA, the layers diffuse, "
                    "specular, ambient, emissive, depth Z and normal N.",
        epilog="example: phongcast render scenes/lights.toml -o lights.exr --png lights.png "
               "--stats")
    r.add_argument("scene", type=Path, help="scene file (TOML)")
    r.add_argument("-o", "--output", type=Path, required=True, metavar="OUT.exr",
                   help="the EXR to write")
    r.add_argument("--png", type=Path, metavar="OUT.png", help="also write an sRGB preview")
    r.add_argument("--width", type=_side, help="image width (default: the scene's)")
    r.add_argument("--height", type=_side, help="image height (default: the scene's)")
    r.add_argument("--backend", choices=BACKENDS, default="opencl",
                   help="opencl (default) or numpy, the float64 reference")
    r.add_argument("--precision", choices=PRECISIONS, default="fast",
                   help="OpenCL precision: fast (float32) or accurate (1e-5 of the reference)")
    r.add_argument("--device", type=int, metavar="N",
                   help="OpenCL device index from 'phongcast devices' (default: first CPU)")
    r.add_argument("--exposure", type=_exposure, default=0.0, metavar="EV",
                   help=f"PNG preview exposure in stops, from -{MAX_EXPOSURE} to {MAX_EXPOSURE} "
                        "(default 0)")
    r.add_argument("--memory-budget", type=_gib, default=DEFAULT_MEMORY_BUDGET, metavar="GIB",
                   help=f"refuse renders needing more (default {DEFAULT_MEMORY_BUDGET // 2**30})")
    r.add_argument("--stats", action="store_true",
                   help="print one JSON line: seconds per stage, device, image size")
    r.add_argument("--verbose", action="store_true",
                   help="show OpenCL build logs, and the traceback of an internal error")
    r.set_defaults(run=_render)

    d = commands.add_parser(
        "devices", help="list OpenCL platforms and devices",
        description="List the OpenCL devices; '*' marks the one render uses by default.",
        epilog="example: phongcast devices")
    d.set_defaults(run=_devices)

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
    return parser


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


def _render(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, args.memory_budget)
    check_outputs(scene, args.output, args.png)
    options = RenderOptions(width=args.width, height=args.height, backend=args.backend,
                            precision=args.precision, device=args.device,
                            memory_budget=args.memory_budget)
    if args.backend == "opencl":
        opencl_shader(args.device, args.precision)  # a bad --device fails before any tracing
    result = render(scene, options)
    precision = args.precision if args.backend == "opencl" else "float64 reference"
    write_outputs(result, args.output, args.png, args.exposure, precision)
    if args.stats:
        print(json.dumps(result.stats()))
    else:
        written = f"{args.output}" + (f" and {args.png}" if args.png else "")
        print(f"phongcast: wrote {written} ({result.hits.width}x{result.hits.height}, "
              f"{result.device})")
    return 0


def _devices(args: argparse.Namespace) -> int:
    from .opencl import default_device_index, list_devices

    devices = list_devices()
    if not devices:
        print("no OpenCL platform found; --backend numpy renders without OpenCL")
        return 1
    chosen = default_device_index()
    for info in devices:
        mark = "*" if info.index == chosen else " "
        print(f"{mark} {info.index}: {info.platform} / {info.name} ({info.kind})")
    return 0


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"phongcast: warning: {printable(str(message))}", file=sys.stderr)


def _error(message: str) -> None:
    print(f"phongcast: error: {printable(message)}", file=sys.stderr)


def _terminated(signum, frame) -> NoReturn:
    # SIGTERM unwinds like Ctrl-C, so that half-written outputs are removed on the way out
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    warnings.showwarning = _show_warning
    previous = _catch_sigterm()
    try:
        return _run(args)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _catch_sigterm():
    """Make SIGTERM unwind like Ctrl-C; returns the handler to put back, None if unchanged."""
    try:
        if signal.getsignal(signal.SIGTERM) is signal.SIG_DFL:
            return signal.signal(signal.SIGTERM, _terminated)
    except ValueError:  # not the main thread: signals belong to whoever runs us
        pass
    return None


def _run(args: argparse.Namespace) -> int:
    verbose = getattr(args, "verbose", False)
    try:
        return args.run(args)
    except SceneError as err:  # bad input, and outputs that cannot be written
        _error(str(err))
    except OpenCLError as err:
        _error(str(err))
        if verbose and err.log:
            print(err.log, file=sys.stderr)
    except KeyboardInterrupt:
        print("phongcast: interrupted; no output was written", file=sys.stderr)
        return 130
    except MemoryError:
        _error("out of memory; a smaller --width/--height needs less")
    except Exception as err:  # a bug, not bad input: still one line, the traceback on demand
        _error(f"internal error ({type(err).__name__}: {err}); --verbose shows the traceback")
        if verbose:
            traceback.print_exc()
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
