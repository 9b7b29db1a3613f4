"""The commands around rendering: `devices`, `info`, `bench` and `figure`."""

from __future__ import annotations

import argparse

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



def figure(args: argparse.Namespace) -> int:
    from ..figures import make_figures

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


def bench(args: argparse.Namespace) -> int:
    if args.output.exists() and not args.output.is_dir():
        raise SceneError(args.output, "", "is a file, not a folder for the results")
    charts = not args.no_charts
    if charts:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            raise SceneError(args.output, "", "charts need matplotlib: pip install "
                                              "'phongcast[bench]', or pass --no-charts") from None
    from ..bench.run import main as bench_main

    return bench_main(args.output, args.quick, charts, args.quiet)

