"""`phongcast render`: a scene (or one frame of its sequence) to an EXR and a PNG preview,
relit with other lights if asked; --stats prints the whole process's seconds."""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import TYPE_CHECKING

from ..choices import DEFAULT_LAYERS
from ..errors import FieldError, SceneError, printable
from ..progress import Progress
from ..stats import process_seconds
from .console import print_line
from .settings import no_cache, options_of, sequence_of

if TYPE_CHECKING:
    from ..options import RenderOptions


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



def _relit_path(out: Path | None, lights_file: Path) -> Path | None:
    return None if out is None else out.with_name(f"{out.stem}-{lights_file.stem}{out.suffix}")


def run(args: argparse.Namespace) -> int:
    startup = process_seconds()  # interpreter, this module's imports, the arguments
    clock = time.perf_counter()
    from .. import check_outputs, load_lights, load_scene, render

    before = {"startup": startup, "imports": time.perf_counter() - clock}
    contradiction = _contradiction(args)
    if contradiction is not None:
        args.command_parser.error(contradiction)
    png_only = args.output.suffix.lower() == ".png"
    if png_only:  # the PNG is the beauty: no layer is shaded for nothing
        args.png, args.output, args.layers = args.output, None, ("beauty",)
    no_cache(args)
    options = options_of(args)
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
    exr_settings = {"compression": args.compression, "half": args.half}
    results = []
    try:
        with Progress(stages, "render", enabled=False if args.quiet else None,
                      delay=1.0) as bar:
            result = render(scene, options, on_stage=bar.step)
            seconds = result.write(args.output, args.png, args.exposure, inputs=lights_files,
                                   **exr_settings)
            bar.step("write")
            results = [(result, args.output, args.png, seconds)]
            for new_lights, (_, exr, png) in zip(lights, relit, strict=True):
                again = result.relight(new_lights)
                bar.step("relight")
                seconds = again.write(exr, png, args.exposure, inputs=lights_files,
                                      **exr_settings)
                bar.step("write")
                results.append((again, exr, png, seconds))
    except KeyboardInterrupt as err:  # say which outputs were written in full before it
        earlier = tuple(p for _, exr, png, _ in results for p in (exr, png) if p is not None)
        err.outputs_written = earlier + getattr(err, "outputs_written", ())
        raise
    whole = {"wall": process_seconds()}  # the process so far: what the user waited for
    for i, (done, exr, png, seconds) in enumerate(results):
        if args.stats:
            extra = {**before, **seconds, **whole} if i == 0 else seconds
            print_line(json.dumps(done.stats() | {k: v if v is None else round(v, 6)
                                                  for k, v in extra.items()} | exr_settings))
        else:
            paths = " and ".join(str(p) for p in (exr, png) if p is not None)
            note = "" if done.traced else ", relit without tracing"
            if not done.traced and done.sampling is not None and done.sampling.hits is None:
                note = ", relit, its samples traced again (their hits exceeded the budget)"
            print_line(printable(f"phongcast: wrote {paths} ({done.scene.width}x"
                                 f"{done.scene.height}, {done.device}{note})"))
    return 0


def _render_frame(args: argparse.Namespace, options: RenderOptions) -> int:
    """render --frame K: the frame as the sequence renders it (frames.render_frame)."""
    from .. import check_outputs, load_scene
    from ..frames import render_frame
    from ..renderer import Renderer

    if args.lights_from:
        raise SceneError(args.lights_from[0], "", "--lights-from relights a scene, not a "
                                                  "frame of its [sequence] (--frame)")
    scene = load_scene(args.scene)
    sequence = sequence_of(args.scene, scene.with_size(args.width, args.height))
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

