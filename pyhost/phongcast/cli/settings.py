"""What the parsed arguments of `render` and `sequence` mean to the API: their RenderOptions,
the scene's [sequence], the mesh cache switched off."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import SceneError

if TYPE_CHECKING:
    from ..model import Scene
    from ..options import RenderOptions
    from ..sequence import Sequence


def options_of(args: argparse.Namespace) -> RenderOptions:
    """The RenderOptions the arguments of `render` or `sequence` ask for."""
    from ..options import RenderOptions

    return RenderOptions(width=args.width, height=args.height, backend=args.backend,
                         precision=args.precision or "fast", device=args.device,
                         memory_budget=args.memory_budget, layers=args.layers,
                         transparent=args.transparent, depth_miss=args.depth_miss,
                         shadows=True if args.shadows else None,
                         # render's own: a sequence renders a pixel's centre
                         samples=getattr(args, "samples", 1),
                         sampling=getattr(args, "sampling", "adaptive"),
                         filter=getattr(args, "filter", "box"))


def sequence_of(scene_file: Path, scene: Scene) -> Sequence:
    """The scene file's [sequence], which `sequence` and `render --frame` need."""
    from ..readers import load_sequence

    sequence = load_sequence(scene_file, scene)
    if sequence is None:
        raise SceneError(scene_file, "sequence", "is required: the scene has no [sequence]")
    return sequence


def no_cache(args: argparse.Namespace) -> None:
    """--no-cache, in the environment: a sequence's worker processes inherit it."""
    if args.no_cache:
        from ..readers.cache import NO_CACHE

        os.environ[NO_CACHE] = "1"
