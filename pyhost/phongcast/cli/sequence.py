"""`phongcast sequence`: the frames of a scene's [sequence], serially or on a Dask cluster."""

from __future__ import annotations

import argparse
import time

from ..errors import FieldError, SceneError
from ..progress import Progress
from .settings import no_cache, options_of, sequence_of


def run(args: argparse.Namespace) -> int:
    from .. import check_outputs, load_scene
    from ..frames import FramePattern
    from ..sequencer import render_sequence

    no_cache(args)
    exr = FramePattern(args.output)
    png = FramePattern(args.png) if args.png else None
    options = options_of(args)
    scene = load_scene(args.scene)
    sized = scene.with_size(args.width, args.height)
    sequence = sequence_of(args.scene, sized)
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

