"""Pixels from shaded samples: the reconstruction filter and the film that sums them.

Every layer is filtered with the same weights, so that the terms still add up to the beauty:
beauty RGB = emissive + ambient + diffuse + specular + (1 - alpha) background, alpha the
coverage (the filtered fraction of samples that hit). depth is the nearest of the pixel's own
samples (the smallest t; +inf if none hit), whatever the filter: a blended depth would be a
distance where nothing is. normal is the filtered sum of the samples' shading normals,
renormalized (a miss adds 0; a pixel with no hit keeps 0).

box (the default): the mean of the pixel's own samples. gaussian and blackman-harris, of radius
R = 1.5 pixels, weight a sample at offset (dx, dy) from a pixel's centre by w(dx) w(dy):
    gaussian:        w(x) = exp(-x^2 / (2 s^2)) - exp(-R^2 / (2 s^2)), s = 0.5, for |x| < R
    blackman-harris: w(x) = a0 + a1 cos(pi x / R) + a2 cos(2 pi x / R) + a3 cos(3 pi x / R),
                     a = (0.35875, 0.48829, 0.14128, 0.01168), for |x| < R
(0 beyond R). Samples lie in their own pixel, so they reach the 3x3 pixels around it. Each
sample's weight is divided by its pixel's sample count: a refined pixel's k*k samples weigh in
a neighbour's sum as much as an unrefined pixel's one does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .choices import FILTERS
from .layers import Layers

RADIUS = 1.5  # pixels, the wide filters'
GAUSSIAN_SIGMA = 0.5
BLACKMAN_HARRIS = (0.35875, 0.48829, 0.14128, 0.01168)
SPLAT_SAMPLES = 1 << 15  # samples a wide filter sums at a time
SPLAT_ROWS = 32  # rows of pixel-centre samples a wide filter convolves at a time


def filter_weight(name: str, x: np.ndarray) -> np.ndarray:
    """The 1-D weight w(x) of a wide filter at offsets x (pixels) from a pixel's centre."""
    x = np.abs(x)
    if name == "gaussian":
        w = np.exp(-x * x / (2 * GAUSSIAN_SIGMA**2)) - np.exp(-RADIUS**2 / (2 * GAUSSIAN_SIGMA**2))
    elif name == "blackman-harris":
        a0, a1, a2, a3 = BLACKMAN_HARRIS
        phase = np.pi * x / RADIUS
        w = a0 + a1 * np.cos(phase) + a2 * np.cos(2 * phase) + a3 * np.cos(3 * phase)
    else:
        raise ValueError(f"filter must be one of {', '.join(FILTERS[1:])} here, got {name!r}")
    return np.where(x < RADIUS, w, 0.0)


@dataclass
class ShadedSamples:
    """Some pixels' samples, shaded: `per_pixel` consecutive samples of each of `pixels` (flat
    indices, ascending), at (x, y) in pixel units (None for the box filter, which needs no
    positions); `t` their hit distances and `layers` their shaded values, (C, 1, samples)
    each."""

    pixels: np.ndarray
    per_pixel: int
    x: np.ndarray | None
    y: np.ndarray | None
    t: np.ndarray
    layers: Layers


class Film:
    """Sums shaded samples into pixels; `finish` returns the layers. The box filter writes each
    pixel once, from its own samples; a wide filter sums weighted values and weights first
    (a sample reaches its neighbours, which other chunks also reach).
    `out`: layers to write into (the box filter's; any pixel no sample reaches keeps its
    value)."""

    def __init__(self, width: int, height: int, names: tuple[str, ...], filter: str,
                 dtype: type, out: Layers | None = None) -> None:
        if filter not in FILTERS:
            raise ValueError(f"filter must be one of {', '.join(FILTERS)}, got {filter!r}")
        self.width, self.height, self.filter = width, height, filter
        if out is None:
            out = Layers.empty(width, height, dtype, names)
            if "depth" in out.names:  # a pixel without samples of its own: nothing hit
                out.planes["depth"][:] = np.inf
        self.out = out
        self.filtered = [n for n in self.out.names if n != "depth"]
        if filter != "box":
            # planes of the sums of w v, channel after channel of the layers, then of w alone,
            # in the layers' precision: float32 for OpenCL, whose rounding of a sum of some
            # 9 x 16 terms is far below the contract, and half the pages of float64
            channels = sum(Layers.CHANNELS[n] for n in self.filtered) + 1
            self.sums = np.zeros((channels, width * height), dtype)

    def add(self, samples: ShadedSamples) -> None:
        if "depth" in self.out.names:  # the nearest sample of the pixel's own
            nearest = samples.t.reshape(-1, samples.per_pixel).min(axis=1)
            self.out.flat("depth")[0, samples.pixels] = nearest
        if self.filter == "box":
            self._add_box(samples)
        else:
            self._splat(samples)

    def _add_box(self, samples: ShadedSamples) -> None:
        n = samples.per_pixel
        for name in self.filtered:
            planes = samples.layers.flat(name)
            # the sums of n consecutive samples by einsum: 4x faster than mean over the short
            # last axis, 25x than a matrix-vector product (measured, 16 samples a pixel)
            mean = np.einsum("ij->i", planes.reshape(-1, n)).reshape(len(planes), -1)
            mean /= np.float32(n)
            if name == "normal":
                mean = _unit_columns(mean)
            for plane, value in zip(self.out.flat(name), mean, strict=True):
                plane[samples.pixels] = value

    def add_centres(self, layers: Layers, t: np.ndarray, keep: np.ndarray) -> None:
        """For a wide filter, the first pass's samples, at the pixel centres, of the pixels
        where `keep` (flat bools): their layers and hit distances, an image each (the box
        filter writes into the first pass's layers instead). A centre's offset to each of the
        3x3 centres around it is whole, its weight w(dx) w(dy) the same for every such sample,
        so a wide filter is a separable convolution of the image of samples (0 where `keep`
        is not), three shifted adds across and three down, in bands of rows (with the rows
        above and below them). The general splat of the 2 million first-pass samples at
        1920x1080 took 14 s (measured)."""
        if "depth" in self.out.names:
            np.copyto(self.out.flat("depth")[0], t, where=keep)
        planes = [layers.planes[name] for name in self.filtered]
        dtype = planes[0].dtype
        w = filter_weight(self.filter, np.array([1.0, 0.0, 1.0])).astype(dtype)  # dx -1, 0, 1
        keep = keep.reshape(self.height, self.width)
        for r0 in range(0, self.height, SPLAT_ROWS):
            r1 = min(r0 + SPLAT_ROWS, self.height)
            s0, s1 = max(r0 - 1, 0), min(r1 + 1, self.height)  # the rows reaching them
            mask = keep[s0:s1].astype(dtype)
            # padded by a zero row above and below and a zero column either side
            image = np.zeros((len(self.sums), s1 - s0 + 2, self.width + 2), dtype)
            inner = image[:, 1:-1, 1:-1]
            np.concatenate([p[:, s0:s1] for p in planes], out=inner[:-1])
            inner[:-1] *= mask
            inner[-1] = mask  # the weights' channel: 1 a sample
            across = w[1] * image[:, :, 1:-1]
            across += w[0] * image[:, :, 2:]
            across += w[2] * image[:, :, :-2]
            t0, rows = r0 - s0 + 1, r1 - r0  # the first output row among the padded ones
            down = w[1] * across[:, t0:t0 + rows]
            down += w[0] * across[:, t0 + 1:t0 + 1 + rows]
            down += w[2] * across[:, t0 - 1:t0 - 1 + rows]
            self.sums[:, r0 * self.width:r1 * self.width] += down.reshape(len(down), -1)

    def _splat(self, samples: ShadedSamples) -> None:
        """Every sample into the 3x3 pixels around its own, SPLAT_SAMPLES at a time (the
        temporaries stay in the cache). A chunk's pixels are distinct, so for each of the 9
        offsets their targets are too: each offset is one indexed add of the per-pixel sums
        (over the pixel's samples of w v), no scatter with collisions. The sums are
        pixel-major, (pixels, C): an indexed add of whole rows."""
        n = samples.per_pixel
        # a last channel of ones sums the weights with the very arithmetic of the values
        # (add_centres' too): a pixel all of whose samples hit has an alpha of exactly 1
        planes = [samples.layers.flat(name) for name in self.filtered]
        ones = np.ones((1, len(samples.x)), planes[0].dtype)
        step = max(1, SPLAT_SAMPLES // n)
        for start in range(0, len(samples.pixels), step):
            pixels = samples.pixels[start:start + step]
            span = slice(start * n, (start + len(pixels)) * n)
            values = np.concatenate([p[:, span] for p in planes] + [ones[:, span]])
            self._splat_chunk(pixels, n, samples.x[span], samples.y[span], values)

    def _splat_chunk(self, pixels: np.ndarray, n: int, x: np.ndarray, y: np.ndarray,
                     values: np.ndarray) -> None:
        count = len(pixels)
        px, py = pixels % self.width, pixels // self.width
        x = x.reshape(count, n) - (px + 0.5)[:, None]  # from the own pixel's centre
        y = y.reshape(count, n) - (py + 0.5)[:, None]
        values = values.reshape(len(values), count, n)
        for dy in (-1, 0, 1):
            wy = filter_weight(self.filter, y - dy)
            for dx in (-1, 0, 1):
                # in the samples' precision (float32 from OpenCL: a sum of n products, its
                # rounding far below the contract): mixed precision took 2.6x as long
                w = (wy * filter_weight(self.filter, x - dx) / n).astype(values.dtype)
                qx, qy = px + dx, py + dy
                inside = (qx >= 0) & (qx < self.width) & (qy >= 0) & (qy < self.height)
                target = (qy * self.width + qx)[inside]
                sums = np.einsum("cps,ps->cp", values, w)[:, inside]
                for plane, value in zip(self.sums, sums, strict=True):
                    plane[target] += value  # a plane at a time: 1-D indexing, the fast kind

    def finish(self) -> Layers:
        if self.filter != "box":
            weights = self.sums[-1]
            weights[weights == 0] = np.inf  # no sample reached it: 0, not 0/0
            start = 0
            for name in self.filtered:
                value = self.sums[start:start + Layers.CHANNELS[name]] / weights
                start += len(value)
                self.out.flat(name)[:] = _unit_columns(value) if name == "normal" else value
        return self.out


def _unit_columns(v: np.ndarray) -> np.ndarray:
    """(3, n) vectors made unit; a zero vector (no sample hit) stays 0."""
    length = np.sqrt((v * v).sum(axis=0))
    return np.divide(v, length, out=np.zeros_like(v), where=length > 0)
