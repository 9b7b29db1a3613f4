"""The command line: `phongcast render`, `phongcast devices`. Each command is a thin layer over
the Python API (render.py): parse, call, report."""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

from . import __version__
from .opencl import PRECISIONS, OpenCLError
from .render import BACKENDS, RenderOptions, check_outputs, render, write_outputs
from .scene import DEFAULT_MEMORY_BUDGET, SceneError, load_scene

EXIT_BAD_INPUT = 2


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _gib(text: str) -> int:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of GiB, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be greater than 0, got {text}")
    return int(value * 2**30)


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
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
    r.add_argument("--width", type=_positive_int, help="image width (default: the scene's)")
    r.add_argument("--height", type=_positive_int, help="image height (default: the scene's)")
    r.add_argument("--backend", choices=BACKENDS, default="opencl",
                   help="opencl (default) or numpy, the float64 reference")
    r.add_argument("--precision", choices=PRECISIONS, default="fast",
                   help="OpenCL precision: fast (float32) or accurate (1e-5 of the reference)")
    r.add_argument("--device", type=int, metavar="N",
                   help="OpenCL device index from 'phongcast devices' (default: first CPU)")
    r.add_argument("--exposure", type=float, default=0.0, metavar="EV",
                   help="PNG preview exposure in stops (default 0)")
    r.add_argument("--memory-budget", type=_gib, default=DEFAULT_MEMORY_BUDGET, metavar="GIB",
                   help=f"refuse renders needing more (default {DEFAULT_MEMORY_BUDGET // 2**30})")
    r.add_argument("--stats", action="store_true",
                   help="print one JSON line: seconds per stage, device, image size")
    r.add_argument("--verbose", action="store_true", help="show OpenCL build logs on failure")
    r.set_defaults(run=_render)

    d = commands.add_parser(
        "devices", help="list OpenCL platforms and devices",
        description="List the OpenCL devices; '*' marks the one render uses by default.",
        epilog="example: phongcast devices")
    d.set_defaults(run=_devices)
    return parser


def _render(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, args.memory_budget)
    check_outputs(scene, args.output, args.png)
    options = RenderOptions(width=args.width, height=args.height, backend=args.backend,
                            precision=args.precision, device=args.device,
                            memory_budget=args.memory_budget)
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
    print(f"phongcast: warning: {message}", file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    warnings.showwarning = _show_warning
    try:
        return args.run(args)
    except SceneError as err:
        print(f"phongcast: error: {err}", file=sys.stderr)
    except OpenCLError as err:
        print(f"phongcast: error: {err}", file=sys.stderr)
        if getattr(args, "verbose", False) and err.log:
            print(err.log, file=sys.stderr)
    except KeyboardInterrupt:
        print("phongcast: interrupted; no output was written", file=sys.stderr)
        return 130
    return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
