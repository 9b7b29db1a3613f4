"""Supersampled renders: which pixels get k x k samples, traced and shaded in tiles, and the
film that filters them (docs/antialiasing.md).

    adaptive: the one-sample render first (the pixel centres, exactly as without --samples),
              then k x k samples in the pixels refine.py finds at a discontinuity;
    uniform:  k x k samples in every pixel, no first pass.

The samples of a tile are a hit buffer of width `samples` and height 1, shaded by the same
shaders as an image (OpenCL or the reference: the accuracy contract holds sample by sample, so
pixel by pixel), then filtered on the host (reconstruct.py). Tiles are runs of refined pixels,
in image order, small enough for the memory budget; the samples' hit buffers are kept for
relighting when they fit in it too, and traced again otherwise (sample positions are a function
of (pixel, sample) alone: the same hits, bit for bit).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .buffers import ALIGNMENT, aligned_full
from .camera import CameraFrame
from .geometry import SceneGeometry
from .hits import HitBuffer, Tracer, trace_pixel_samples, trace_samples
from .layers import Layers
from .opencl import VECTOR_WIDTH
from .reconstruct import Film, ShadedSamples
from .refine import discontinuities
from .samples import SEED, SamplePattern

# Samples traced and shaded at a time, whatever the budget: a tile's temporaries (about 160
# bytes a sample with every layer) stay some 40 MB, and the shaded layers of every tile are
# one buffer (TileLayers), its pages written once: fresh memory a tile cost more in page
# faults than shading it (0.9 s of the 1.7 million samples at 1920x1080, measured).
MAX_TILE_SAMPLES = 1 << 18
BASE_SAMPLE_BYTES = 80  # hit 16, position 16, index and jitter temporaries 48
KEPT_SAMPLE_BYTES = HitBuffer.BYTES_PER_PIXEL  # a sample's hit, kept for relighting

# shade(hits, layers to make, layers to write into or None) -> the shaded layers
Shade = Callable[[HitBuffer, tuple[str, ...], Layers | None], Layers]


def sample_bytes(names: tuple[str, ...], real: int, filter: str) -> int:
    """What one sample of a tile costs at its peak: its hit, position and temporaries, its
    shaded layers, and a wide filter's weighted copies."""
    return BASE_SAMPLE_BYTES + Layers.floats(names) * real + (0 if filter == "box" else 32)


@dataclass
class Sampling:
    """What a supersampled render traced: enough to shade it again (relight) without deciding
    anything anew. The refined pixels stay those of the first render's lights."""

    pattern: SamplePattern
    filter: str
    first: HitBuffer | None  # adaptive: the one-sample first pass; uniform: None
    refined: np.ndarray  # flat indices of the pixels with k*k samples, ascending
    tiles: list[slice]  # runs of `refined` traced and shaded at a time
    hits: list[HitBuffer] | None  # each tile's samples' hits; None: traced again on relight
    tracer: Tracer
    frame: CameraFrame

    @property
    def tile_samples(self) -> int:
        """The samples of the largest tile, the first (only the last may be shorter)."""
        pixels = len(self.refined[self.tiles[0]]) if self.tiles else 0
        return pixels * self.pattern.per_pixel

    @property
    def samples_traced(self) -> int:
        first = self.first.pixels if self.first is not None else 0
        return first + len(self.refined) * self.pattern.per_pixel

    def stats(self) -> dict[str, object]:
        pixels = self.frame.width * self.frame.height
        return {"samples": self.pattern.per_pixel, "filter": self.filter,
                "sampling": "uniform" if self.first is None else "adaptive",
                "refined": round(len(self.refined) / pixels, 6),
                "samples_traced": self.samples_traced, "tiles": len(self.tiles),
                "kept_hits": self.hits is not None}


def tile_pixels(room: int, sample_cost: int, per_pixel: int) -> int:
    """The pixels of a tile whose samples fit in `room` bytes (and MAX_TILE_SAMPLES): whole
    blocks of VECTOR_WIDTH pixels, so that every tile starts the kernel's blocks of 16
    samples where one tile would, and what the kernel decides a block at a time (the
    highlight skip) is the same whatever the tiling: the same image bit for bit."""
    size = min(MAX_TILE_SAMPLES, room // sample_cost) // per_pixel
    return max(VECTOR_WIDTH, size - size % VECTOR_WIDTH)


def plan(tracer: Tracer, frame: CameraFrame, geometry: SceneGeometry, pattern: SamplePattern,
         filter: str, first: HitBuffer | None, first_beauty: np.ndarray | None,
         budget: int, sample_cost: int) -> Sampling:
    """The pixels to refine and their tiles. first_beauty: the first pass's beauty planes,
    (4, H, W); budget: the bytes left for samples once the image's own arrays are counted."""
    if first is None:
        refined = np.arange(frame.width * frame.height, dtype=np.int64)
    else:
        refined = discontinuities(first, first_beauty, geometry, tracer.packets)
    n = pattern.per_pixel
    total = len(refined) * n
    keep = total * KEPT_SAMPLE_BYTES + min(total, MAX_TILE_SAMPLES) * sample_cost <= budget
    room = budget - (total * KEPT_SAMPLE_BYTES if keep else 0)
    size = tile_pixels(room, sample_cost, n)
    tiles = [slice(i, i + size) for i in range(0, len(refined), size)]
    return Sampling(pattern, filter, first, refined, tiles, [] if keep else None, tracer, frame)


class TileLayers:
    """float32 layers for the OpenCL shader to write a tile's samples into, allocated and
    their pages written once (buffers.aligned_full), then carved to each tile's size: every
    plane contiguous and starting on an aligned boundary, as the kernel wants them."""

    def __init__(self, names: tuple[str, ...], capacity: int) -> None:
        self.names, self.capacity = Layers.select(names), capacity
        self.buffer = aligned_full(sum(_aligned(Layers.CHANNELS[name] * capacity)
                                       for name in self.names), 0.0, np.float32)

    def carve(self, samples: int) -> Layers:
        if samples > self.capacity:
            raise ValueError(f"a tile of {samples} samples, over {self.capacity}")
        planes, start = {}, 0
        for name in self.names:
            channels = Layers.CHANNELS[name]
            planes[name] = self.buffer[start:start + channels * samples].reshape(
                channels, 1, samples)
            start += _aligned(channels * self.capacity)
        return Layers(planes)


def _aligned(floats: int) -> int:
    """floats rounded up to whole ALIGNMENT-byte lines."""
    line = ALIGNMENT // 4
    return -(-floats // line) * line


def trace_tile(sampling: Sampling, pixels: np.ndarray, x: np.ndarray | None,
               y: np.ndarray | None) -> HitBuffer:
    """The samples of `pixels`: made and traced by the native packet tracer where the render
    has it (the positions in C, bit for bit those of `x`, `y`, which it does not need),
    otherwise at the positions (x, y) through embreex."""
    if sampling.tracer.native is not None:
        return trace_pixel_samples(sampling.tracer, sampling.frame, pixels, sampling.pattern.k,
                                   SEED)
    return trace_samples(sampling.tracer, sampling.frame, x, y)


def develop(sampling: Sampling, shade: Shade, names: tuple[str, ...], dtype: type,
            first_layers: Layers | None, out: Layers | None,
            seconds: dict[str, float], tile_layers: TileLayers | None = None) -> Layers:
    """Trace (or take the kept hits of), shade and filter every tile into the image's layers.
    first_layers: the first pass shaded (adaptive); out: layers to write into (uniform, box);
    tile_layers: where the OpenCL shader writes each tile (None: layers of its own).
    seconds: the stages' times are added to it."""
    frame, pattern, n = sampling.frame, sampling.pattern, sampling.pattern.per_pixel
    box = sampling.filter == "box"
    film = Film(frame.width, frame.height, names, sampling.filter, dtype,
                first_layers if box and first_layers is not None else out)
    clock = time.perf_counter()

    def lap(stage: str) -> None:
        nonlocal clock
        now = time.perf_counter()
        seconds[stage] = seconds.get(stage, 0.0) + now - clock
        clock = now

    if first_layers is not None and not box:  # the unrefined pixels' centre samples, filtered
        keep = np.ones(sampling.first.pixels, bool)
        keep[sampling.refined] = False
        film.add_centres(first_layers, sampling.first.t, keep)
        lap("reconstruct")
    tracing = sampling.hits is None or not sampling.hits  # kept hits are not traced again
    # the positions in NumPy only where something needs them: a wide filter, or embreex
    positions = not box or (tracing and sampling.tracer.native is None)
    for i, tile in enumerate(sampling.tiles):
        pixels = sampling.refined[tile]
        x, y = pattern.positions(pixels, frame.width) if positions else (None, None)
        if tracing:
            hits = trace_tile(sampling, pixels, x, y)
            if sampling.hits is not None:
                sampling.hits.append(hits)
        else:
            hits = sampling.hits[i]
        lap("sample_trace")
        into = tile_layers.carve(hits.pixels) if tile_layers is not None else None
        layers = shade(hits, names, into)  # the render's layers: the same kernel
        lap("sample_shade")
        film.add(ShadedSamples(pixels, n, x, y, hits.t, layers))
        lap("reconstruct")
    layers = film.finish()
    lap("reconstruct")
    return layers
