"""Primary hits: Embree traces one ray per pixel centre and fills a `HitBuffer`."""

from __future__ import annotations

import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from .buffers import aligned_empty, aligned_full
from .camera import CameraFrame
from .cores import cores
from .embree import packet_tracer
from .geometry import SceneGeometry


@dataclass(frozen=True)
class HitBuffer:
    """What a primary ray hit, per pixel: four arrays of width*height, row-major from the
    top-left pixel (structure of arrays, so that the kernel reads each one contiguously).

    t:    float32, distance from the eye along the unit ray; +inf where nothing was hit.
    prim: int32, index of the triangle hit in `SceneGeometry.faces`; -1 where nothing was hit.
    u, v: float32 barycentrics, Embree's convention: p = (1 - u - v) p0 + u p1 + v p2.
    """

    width: int
    height: int
    t: np.ndarray
    prim: np.ndarray
    u: np.ndarray
    v: np.ndarray

    ARRAYS: ClassVar[dict[str, type]] = {"t": np.float32, "prim": np.int32, "u": np.float32,
                                         "v": np.float32}
    BYTES_PER_PIXEL: ClassVar[int] = 16  # the four arrays' items

    @classmethod
    def empty(cls, width: int, height: int) -> HitBuffer:
        n = width * height
        return cls(width, height, aligned_full(n, np.inf, np.float32),
                   aligned_full(n, -1, np.int32), aligned_full(n, 0.0, np.float32),
                   aligned_full(n, 0.0, np.float32))

    @property
    def pixels(self) -> int:
        return self.width * self.height

    def fill(self, start: int, embree_out: dict[str, np.ndarray]) -> None:
        """Pack the result of one Embree query for the pixels from `start` on (the pixel
        order of `frame.directions`)."""
        span = slice(start, start + len(embree_out["primID"]))
        self.prim[span] = embree_out["primID"]
        hit = embree_out["primID"] >= 0
        self.t[span] = np.where(hit, embree_out["tfar"], np.inf)
        self.u[span] = embree_out["u"]
        self.v[span] = embree_out["v"]


class Tracer:
    """The scene's BVH, built once; `trace_primary` may then be called for any camera.

    Where embree.packet_tracer() is available, the BVH is Embree's over the geometry's own
    buffers (embree.NativeScene), camera rays go through it in coherent packets, and
    shadows.trace_shadows aims and traces its rays in the shim through `packets` and
    `native`; embreex's scene is then built only if asked for (`embree`). Elsewhere embreex's
    scene is built here and traces everything (`occluded` its shadow rays), as before."""

    def __init__(self, geometry: SceneGeometry) -> None:
        self._geometry = geometry
        self._embree: rtcore_scene.EmbreeScene | None = None
        self.packets = packet_tracer() if geometry.triangle_count else None
        self.native = (self.packets.scene(geometry.positions, geometry.faces)
                       if self.packets else None)
        if self.native is None and geometry.triangle_count:
            self._embree = self._embreex_scene()

    def _embreex_scene(self) -> rtcore_scene.EmbreeScene:
        scene = rtcore_scene.EmbreeScene()
        TriangleMesh(scene, self._geometry.positions, self._geometry.faces)
        # Embree builds the BVH lazily, at the first query: force it now, so that building
        # is timed as building and tracing as tracing.
        scene.run(np.zeros((1, 3), np.float32), np.array([[0, 0, 1]], np.float32))
        return scene

    @property
    def empty(self) -> bool:
        """No triangles: every ray misses."""
        return not self._geometry.triangle_count

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray
                 ) -> np.ndarray:
        """(k,) bool: whether anything lies on each ray from origins (k, 3) along unit
        directions (k, 3) up to tfar (k,), natively 16 at a time where the shim is (shadows.py
        asks it only without: the shim then aims its rays itself). Not for an empty
        tracer."""
        if self.native is not None:
            return self.packets.occluded(self.native, origins, directions, tfar)
        return self.embree.run(origins, directions, dists=tfar, query="OCCLUDED") >= 0

    @property
    def embree(self) -> rtcore_scene.EmbreeScene | None:
        """embreex's scene of the geometry (None for no triangles), built on first use."""
        if self._embree is None and self._geometry.triangle_count:
            with _EMBREEX_BUILD:
                if self._embree is None:
                    self._embree = self._embreex_scene()
        return self._embree


_EMBREEX_BUILD = threading.Lock()  # threads may ask for it at once


BAND_ROWS = 32  # rows a thread traces at a time


def trace_primary(tracer: Tracer, frame: CameraFrame, threads: int | None = None,
                  band_rows: int = BAND_ROWS) -> HitBuffer:
    """One ray per pixel centre, from the eye at the origin.

    The image is cut into bands of rows that the threads take in turn: embreex releases the GIL
    while it traces, so the bands run on all cores; each thread makes its own rays. With the
    native packet tracer, the shim makes the same rays (bit for bit) and traces them 4 x 4 at
    a time; its threads take bands of embree.BAND_ROWS rows from a shared counter.
    """
    if tracer.native is not None:
        n = frame.width * frame.height
        hits = HitBuffer(frame.width, frame.height, *(aligned_empty(n, dtype) for dtype in
                                                      HitBuffer.ARRAYS.values()))
        tracer.packets.trace(tracer.native, frame, (hits.t, hits.prim, hits.u, hits.v),
                             threads or cores())
        return hits
    hits = HitBuffer.empty(frame.width, frame.height)
    if tracer.embree is None:
        return hits
    width = frame.width
    origins = np.zeros((band_rows * width, 3), np.float32)  # shared, read-only

    def trace_band(row0: int) -> None:
        dirs = frame.directions(row0, min(row0 + band_rows, frame.height))
        hits.fill(row0 * width, tracer.embree.run(origins[: len(dirs)], dirs, output=1))

    with ThreadPoolExecutor(threads or cores()) as pool:
        list(pool.map(trace_band, range(0, frame.height, band_rows)))
    return hits


BAND_SAMPLES = 1 << 16  # sub-pixel samples a thread traces at a time


def trace_samples(tracer: Tracer, frame: CameraFrame, x: np.ndarray, y: np.ndarray,
                  threads: int | None = None) -> HitBuffer:
    """One ray through each image point (x, y) in pixel units (samples.py), in their order:
    a hit buffer of width len(x) and height 1, which either shader takes as it is."""
    hits = HitBuffer.empty(len(x), 1)
    if tracer.embree is None or not len(x):
        return hits
    origins = np.zeros((BAND_SAMPLES, 3), np.float32)  # shared, read-only

    def trace_band(start: int) -> None:
        span = slice(start, start + BAND_SAMPLES)
        dirs = frame.directions_at(x[span], y[span])
        hits.fill(start, tracer.embree.run(origins[: len(dirs)], dirs, output=1))

    with ThreadPoolExecutor(threads or cores()) as pool:
        list(pool.map(trace_band, range(0, len(x), BAND_SAMPLES)))
    return hits


def trace_pixel_samples(tracer: Tracer, frame: CameraFrame, pixels: np.ndarray, k: int,
                        seed: int, threads: int | None = None) -> HitBuffer:
    """The k x k samples of each of `pixels` (flat indices), pixel-major, at the positions of
    samples.SamplePattern(k) keyed by `seed`, made and traced by the native packet tracer
    (tracer.native must be there; elsewhere `trace_samples` traces the positions): the same
    rays bit for bit, in 16-ray packets, on every thread cores() gives. A hit buffer of width
    len(pixels) k k and height 1, as `trace_samples` gives."""
    pixels = np.ascontiguousarray(pixels, dtype=np.int64)
    n = len(pixels) * k * k
    hits = HitBuffer(n, 1, *(aligned_empty(n, dtype) for dtype in HitBuffer.ARRAYS.values()))
    tracer.packets.trace_samples(tracer.native, frame, pixels, k, seed,
                                 (hits.t, hits.prim, hits.u, hits.v),
                                 threads or cores())
    return hits
