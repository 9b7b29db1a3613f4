"""The commands around rendering: `devices`, `info`, `bench` and `figure`."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..errors import SceneError, printable
from .console import print_line


def info(args: argparse.Namespace) -> int:
    from ..film import read_exr_info

    (width, height), metadata, layers = read_exr_info(args.exr)
    print(f"{args.exr}: {width}x{height}")
    for key, value in metadata.items():
        print(f"  {key}: {value}")
    print("  layers: " + ", ".join(f"{name} ({' '.join(channels)})"
                                   for name, channels in layers.items()))
    return 0


def devices(args: argparse.Namespace) -> int:
    from ..opencl import default_device_index, list_devices, no_device_reason

    devices = list_devices()
    if not devices:
        print_line(printable(f"{no_device_reason()}; --backend numpy renders without OpenCL"))
        return 1
    chosen = default_device_index()
    for info in devices:
        mark = "*" if info.index == chosen else " "
        print(f"{mark} {info.index}: {info.platform} / {info.name} ({info.kind})")
    return 0



def _need_matplotlib(output: Path, what: str, otherwise: str = "") -> None:
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise SceneError(output, "", f"{what} need matplotlib: pip install "
                                     f"'phongcast[bench]'{otherwise}") from None


def _folder(output: Path, what: str) -> None:
    if output.exists() and not output.is_dir():
        raise SceneError(output, "", f"is a file, not a folder for the {what}")


def figure(args: argparse.Namespace) -> int:
    from ..figures import make_figures

    _need_matplotlib(args.output, "figures")
    _folder(args.output, "figures")
    args.output.mkdir(parents=True, exist_ok=True)
    for path in make_figures(args.names, args.output):
        print(f"phongcast: wrote {path}")
    return 0


def bench(args: argparse.Namespace) -> int:
    _folder(args.output, "results")
    charts = not args.no_charts
    if charts:
        _need_matplotlib(args.output, "charts", ", or pass --no-charts")
    from ..bench.run import main as bench_main

    return bench_main(args.output, args.quick, charts, args.quiet)
