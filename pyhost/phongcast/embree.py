"""Embree 4 called natively: the BVH over shared buffers, camera rays in coherent packets.

embreex's `TriangleMesh` copies the mesh element by element into Embree's own buffers and its
`EmbreeScene.run` traces one ray per loop iteration (rtcIntersect1). Here, through ctypes on
the very libembree4 that embreex ships (found in embreex's own package folder):

- `NativeScene`: the scene over the caller's arrays (rtcSetSharedGeometryBuffer: the faces
  shared as they are, the positions copied once into a buffer padded as Embree requires),
  robust, at low build quality;
- `PacketTracer.trace`: the camera rays made and traced by the shim `embree_packets.c`, built
  at install time (setup.py) as `_embree_packets*.so`, in coherent 16-ray packets;
  `PacketTracer.trace_samples`: the sub-pixel samples of a list of pixels (antialiasing),
  their positions made in C as samples.py makes them; `PacketTracer.trace_shadows`: shadow
  rays aimed by the shim itself from the hit buffer at the lights (the rule of shadows.py),
  on every thread; `PacketTracer.occluded`: occlusion rays given as arrays, 16 at a time
  (what the self-check compares with embreex, by the packet code shadow rays use). The
  same library holds refine.c (refine.py) and blind_spot.c (blind_spot.py). The shim gets
  rtcIntersect16 and rtcOccluded16 as function pointers, so it neither links against
  libembree4 nor cares about its hashed file name.

`packet_tracer()` finds the library, checks its version, loads the shim, probes the packet
layout and compares 1000 rays (and as many occlusion rays) against embreex's own loop and its
sample rays against CameraFrame.directions_at, once a process; on any failure it
warns once (PacketWarning) and returns None, and hits.Tracer uses embreex as before.
PHONGCAST_PACKETS=0 in the environment turns it off. docs/tracing.md has the figures.
"""

from __future__ import annotations

import ctypes
import math
import os
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass
from importlib.machinery import EXTENSION_SUFFIXES
from pathlib import Path
from typing import ClassVar

import numpy as np

from .buffers import aligned_empty
from .camera import CameraFrame

SHIM_NAME = "_embree_packets"
ABI_VERSION = 8  # PC_ABI_VERSION of embree_packets.c
PACKET_WORDS = 32  # PC_WORDS of embree_packets.c: 32-bit words a lane in its packet buffer
ENVIRONMENT = "PHONGCAST_PACKETS"  # "0": embreex's loop, no native code loaded

# Embree 4 API constants (include/embree4/rtcore_*.h)
RTC_DEVICE_PROPERTY_VERSION = 0
RTC_SCENE_FLAG_ROBUST = 1 << 2
RTC_BUILD_QUALITY_LOW = 0
RTC_GEOMETRY_TYPE_TRIANGLE = 0
RTC_BUFFER_TYPE_INDEX = 0
RTC_BUFFER_TYPE_VERTEX = 1
RTC_FORMAT_UINT3 = 0x5003
RTC_FORMAT_FLOAT3 = 0x9003
RTC_RAY_QUERY_FLAG_COHERENT = 1 << 16  # passing 1 is silently ignored (measured)
RTC_FEATURE_FLAG_ALL = 0xFFFFFFFF
INVALID_ID = 0xFFFFFFFF
VERTEX_PADDING_FLOATS = 4  # Embree's SSE loads read 16 bytes past the last vertex

# Words of a 16-lane RTCRayHit16 (each word 16 lanes of 32 bits)
W_DIR_Z, W_TFAR, W_MASK, W_ID, W_U, W_V, W_PRIM, W_GEOM = 6, 8, 9, 10, 15, 16, 17, 18

# Build quality, measured on the bunny (69,451 triangles; ms CPU, 2 threads, loaded machine):
# embreex 57.9, shared buffers at medium 20.0, at low 5.2 (high = medium: a robust scene uses
# the same builder); 1.3M triangles: embreex 1269, medium 448, low 129. Low traces 0-7%
# slower than medium at 1080p with the same hits, which a single frame's trace (~30-40 ms on
# 2 threads) never wins back from the 15-320 ms it saves: low it is.
BUILD_QUALITY = RTC_BUILD_QUALITY_LOW
TILE = (4, 4)  # packet of 4 x 4 pixels: faster than 8 x 2 and 16 x 1 (measured)
BAND_ROWS = 8  # rows a thread takes from the shared counter at a time
# Shadow rays of a packet leave neighbouring pixels towards one light: coherent enough for
# Embree's packet traversal (measured: see docs/tracing.md)
SHADOW_QUERY_FLAGS = RTC_RAY_QUERY_FLAG_COHERENT
# pixels of sub-pixel samples a thread takes at a time: a multiple of 16, so that each packet
# holds the same 16 samples whichever thread traces it, and a tile (whole blocks of 16
# pixels) starts a packet
SAMPLE_CHUNK = 64


class PacketWarning(RuntimeWarning):
    """The native packet tracer is unavailable or disagrees with embreex: embreex traces."""


class NativeUnavailable(RuntimeError):
    pass


def find_libembree() -> Path:
    """The libembree4 shared library inside the installed embreex (auditwheel puts it in
    embreex.libs beside the package, with a hashed name)."""
    import embreex

    package = Path(embreex.__file__).resolve().parent
    for folder in (package, package.parent / "embreex.libs", package / ".libs"):
        found = sorted(folder.glob("libembree4*.so*"))
        if found:
            return found[0]
    raise NativeUnavailable(f"no libembree4 in {package} or {package.parent / 'embreex.libs'}")


def find_shim() -> Path:
    """The shim built at install time, next to this module."""
    here = Path(__file__).parent
    for suffix in EXTENSION_SUFFIXES:
        if (path := here / f"{SHIM_NAME}{suffix}").is_file():
            return path
    raise NativeUnavailable(f"{SHIM_NAME} was not built at install time")


class Embree:
    """The ctypes view of libembree4 and one device for the process."""

    SIGNATURES: ClassVar[dict[str, tuple[str | None, str]]] = {  # name: (result, arguments)
        "rtcNewDevice": ("p", "s"), "rtcGetDeviceProperty": ("z", "pi"),
        "rtcGetDeviceError": ("i", "p"), "rtcNewScene": ("p", "p"),
        "rtcSetSceneFlags": (None, "pi"), "rtcSetSceneBuildQuality": (None, "pi"),
        "rtcNewGeometry": ("p", "pi"), "rtcSetGeometryBuildQuality": (None, "pi"),
        "rtcSetSharedGeometryBuffer": (None, "piuipnnn"), "rtcCommitGeometry": (None, "p"),
        "rtcAttachGeometry": ("u", "pp"), "rtcReleaseGeometry": (None, "p"),
        "rtcCommitScene": (None, "p"), "rtcReleaseScene": (None, "p"),
        "rtcIntersect16": (None, "pppp"), "rtcOccluded16": (None, "pppp"),
    }
    CTYPES: ClassVar[dict[str | None, type | None]] = {
        "p": ctypes.c_void_p, "s": ctypes.c_char_p, "i": ctypes.c_int, "u": ctypes.c_uint,
        "n": ctypes.c_size_t, "z": ctypes.c_ssize_t, None: None}

    def __init__(self, path: Path) -> None:
        self.lib = ctypes.CDLL(str(path))
        for name, (result, arguments) in self.SIGNATURES.items():
            function = getattr(self.lib, name)
            function.restype = self.CTYPES[result]
            function.argtypes = [self.CTYPES[a] for a in arguments]
        self.device = self.lib.rtcNewDevice(None)
        if not self.device:
            raise NativeUnavailable("rtcNewDevice failed")
        self.version = self.lib.rtcGetDeviceProperty(self.device, RTC_DEVICE_PROPERTY_VERSION)
        if not 40000 <= self.version < 50000:  # the packet layout below is Embree 4's
            raise NativeUnavailable(f"{path.name} is Embree {self.version}, not 4.x")
        self.intersect16 = ctypes.cast(self.lib.rtcIntersect16, ctypes.c_void_p).value
        self.occluded16 = ctypes.cast(self.lib.rtcOccluded16, ctypes.c_void_p).value

    def check(self, what: str) -> None:
        if error := self.lib.rtcGetDeviceError(self.device):
            raise NativeUnavailable(f"Embree error {error} in {what}")


class NativeScene:
    """A robust Embree scene over buffers it keeps alive: positions (V, 3) float32 copied once
    into a padded buffer, faces (F, 3) int32 shared as they are when C-contiguous. Building is
    done on return (rtcCommitScene)."""

    def __init__(self, embree: Embree, positions: np.ndarray, faces: np.ndarray) -> None:
        self.embree = embree
        count = len(positions)
        self.vertices = aligned_empty(count * 3 + VERTEX_PADDING_FLOATS, np.float32)
        self.vertices[count * 3:] = 0
        self.vertices[:count * 3].reshape(count, 3)[:] = positions
        self.indices = np.ascontiguousarray(faces, dtype=np.int32)
        lib, device = embree.lib, embree.device
        self.scene = lib.rtcNewScene(device)
        # Robust: without it, rays through the shared edges of a 2M-triangle grid missed
        lib.rtcSetSceneFlags(self.scene, RTC_SCENE_FLAG_ROBUST)
        lib.rtcSetSceneBuildQuality(self.scene, BUILD_QUALITY)
        geometry = lib.rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE)
        lib.rtcSetGeometryBuildQuality(geometry, BUILD_QUALITY)
        lib.rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                       self.vertices.ctypes.data, 0, 12, count)
        lib.rtcSetSharedGeometryBuffer(geometry, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                       self.indices.ctypes.data, 0, 12, len(self.indices))
        lib.rtcCommitGeometry(geometry)
        lib.rtcAttachGeometry(self.scene, geometry)
        lib.rtcReleaseGeometry(geometry)
        lib.rtcCommitScene(self.scene)
        embree.check("the scene's build")

    def __del__(self) -> None:
        if scene := getattr(self, "scene", None):
            self.scene = None
            self.embree.lib.rtcReleaseScene(scene)


class ShimCamera(ctypes.Structure):
    """struct pc_camera: the basis rounded to float32 as CameraFrame.directions rounds it."""

    _fields_ = [("right", ctypes.c_float * 3), ("up", ctypes.c_float * 3),
                ("forward", ctypes.c_float * 3), ("pad0", ctypes.c_float),
                ("tan_half_fov", ctypes.c_double)]

    @classmethod
    def of(cls, frame: CameraFrame) -> ShimCamera:
        def floats(axis: np.ndarray) -> ctypes.Array:
            return (ctypes.c_float * 3)(*np.asarray(axis).astype(np.float32))

        return cls(floats(frame.right), floats(frame.up), floats(frame.forward), 0.0,
                   float(frame.tan_half_fov))


class ShimShadowRule(ctypes.Structure):
    """struct pc_shadow_rule: shadows.py's constants, in float32."""

    _fields_ = [(name, ctypes.c_float) for name in
                ("origin", "float_scale", "int_scale", "triangle_scale", "keep",
                 "distance_floor")]


class ShimLight(ctypes.Structure):
    """struct pc_light: one shadow-casting light, kind its index in model.LIGHT_KINDS (the
    order of the shim's PC_LIGHT_*), its visibility bit `bit` of word `word`."""

    _fields_ = [("kind", ctypes.c_int), ("word", ctypes.c_uint), ("bit", ctypes.c_uint),
                ("position", ctypes.c_float * 3), ("direction", ctypes.c_float * 3),
                *((name, ctypes.c_float) for name in ("intensity", "inv_range", "cos_outer",
                                                       "inv_cone_width", "slack"))]


class ShimShadowScene(ctypes.Structure):
    """struct pc_shadow_scene: pointers to the geometry and the hit buffer."""

    _fields_ = [(name, ctypes.c_void_p) for name in
                ("positions", "normals", "faces", "prim", "u", "v")] + \
        [("width", ctypes.c_int), ("height", ctypes.c_int)]


def load_shim(path: Path) -> ctypes.CDLL:
    shim = ctypes.CDLL(str(path))
    p, i = ctypes.c_void_p, ctypes.c_int
    shim.pc_abi_version.restype = shim.pc_packet_words.restype = i
    shim.pc_trace_primary.restype = ctypes.c_long
    shim.pc_trace_primary.argtypes = [p, p, ctypes.POINTER(ShimCamera), i, i, p, i, i, i, i,
                                      ctypes.c_uint, p, p, ctypes.c_uint, p, p, p, p]
    shim.pc_occluded.restype = ctypes.c_long
    shim.pc_occluded.argtypes = [p, p, ctypes.c_long, p, p, p, ctypes.c_uint, p]
    shim.pc_directions.restype = None
    shim.pc_directions.argtypes = [ctypes.POINTER(ShimCamera), i, i, i, i, p, p]
    shim.pc_trace_shadows.restype = ctypes.c_long
    shim.pc_trace_shadows.argtypes = [p, p, ctypes.POINTER(ShimShadowScene), p, i,
                                      ctypes.POINTER(ShimShadowRule), p, i, ctypes.c_uint, p, p]
    shim.pc_offset_origins.restype = None
    shim.pc_offset_origins.argtypes = [ctypes.POINTER(ShimShadowRule), ctypes.c_long, p, p, p, p]
    shim.pc_trace_samples.restype = ctypes.c_long
    shim.pc_trace_samples.argtypes = [p, p, ctypes.POINTER(ShimCamera), i, i, p, i, i,
                                      ctypes.c_uint, p, i, ctypes.c_uint, p, p, p, p]
    shim.pc_sample_rays.restype = None
    shim.pc_sample_rays.argtypes = [ctypes.POINTER(ShimCamera), i, i, p, i, i, ctypes.c_uint,
                                    p, p, p]
    # refine.c, in the same library
    shim.pc_discontinuities.restype = i
    shim.pc_discontinuities.argtypes = [p, p, i, i, p, p, p]
    shim.pc_refine_scratch.restype = ctypes.c_long
    shim.pc_refine_scratch.argtypes = [i]
    shim.pc_face_normals.restype = None
    shim.pc_face_normals.argtypes = [p, p, ctypes.c_long, ctypes.c_long, p]
    # blind_spot.c, in the same library
    shim.pc_blind_spot_marks.restype = None
    shim.pc_blind_spot_marks.argtypes = [p, p, p, ctypes.c_long, ctypes.c_long, p, i, p, p]
    if (shim.pc_abi_version(), shim.pc_packet_words()) != (ABI_VERSION, PACKET_WORDS):
        raise NativeUnavailable(f"{path.name} has another interface than this module")
    return shim


@dataclass(frozen=True)
class PacketTracer:
    """Camera rays traced by the shim: the process's Embree device and the loaded shim."""

    embree: Embree
    shim: ctypes.CDLL

    def scene(self, positions: np.ndarray, faces: np.ndarray) -> NativeScene:
        return NativeScene(self.embree, positions, faces)

    def trace(self, scene: NativeScene, frame: CameraFrame,
              out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], threads: int,
              mask: tuple[np.ndarray, int] | None = None) -> None:
        """Writes t (+inf on a miss), prim (-1), u, v (0) of every pixel of `frame` into
        `out` (four C-contiguous arrays of width*height, row-major). Each of `threads`
        Python threads makes one call into the shim (ctypes releases the GIL), which takes
        bands of BAND_ROWS rows from a counter they share until the image is done.

        mask (words, bits): only the pixels whose uint32 word (C-contiguous, one a pixel) has
        one of `bits` set, in the same packets, the others' items left as they were (what
        bench/shadows.py times the primary rays of a light's shadowed pixels with)."""
        width, height = frame.width, frame.height
        camera = ShimCamera.of(frame)
        pointers = tuple(a.ctypes.data for a in out)
        if mask is not None:  # the shim reads one uint32 a pixel: anything else overruns it
            words = mask[0]
            if (words.dtype != np.uint32 or words.shape != (width * height,)
                    or not words.flags.c_contiguous):
                raise ValueError(f"mask: {width * height} C-contiguous uint32 words, got "
                                 f"{words.dtype} {words.shape}")
        words, bits = (None, 0) if mask is None else (mask[0].ctypes.data, mask[1])

        def work(counter: int) -> int:
            scratch = np.empty(4 * width, np.float32)  # the column terms, one per thread
            return self.shim.pc_trace_primary(
                self.embree.intersect16, scene.scene, ctypes.byref(camera), width, height,
                counter, height, BAND_ROWS, *TILE, RTC_RAY_QUERY_FLAG_COHERENT,
                scratch.ctypes.data, words, bits, *pointers)

        traced = on_threads(work, min(threads, -(-height // BAND_ROWS)))
        _check_traced(traced, width * height if mask is None
                      else int(np.count_nonzero(mask[0] & np.uint32(bits))))

    def trace_samples(self, scene: NativeScene, frame: CameraFrame, pixels: np.ndarray, k: int,
                      seed: int, out: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
                      threads: int) -> None:
        """Writes t, prim, u, v (as `trace`) of the k x k samples of each of `pixels` (flat
        indices, int64, C-contiguous) into `out` (arrays of len(pixels) k k), pixel-major:
        the positions of samples.SamplePattern(k) with its seed, made by the shim in C (bit
        for bit, the self-check compares their rays) and traced 16 at a time, on `threads`
        threads taking SAMPLE_CHUNK pixels at a time from a counter they share."""
        camera = ShimCamera.of(frame)
        pointers = tuple(a.ctypes.data for a in out)
        count = len(pixels)

        def work(counter: int) -> int:
            return self.shim.pc_trace_samples(
                self.embree.intersect16, scene.scene, ctypes.byref(camera), frame.width,
                frame.height, pixels.ctypes.data, count, k, seed, counter, SAMPLE_CHUNK,
                RTC_RAY_QUERY_FLAG_COHERENT, *pointers)

        traced = on_threads(work, min(threads, -(-count // SAMPLE_CHUNK)))
        _check_traced(traced, count * k * k)

    def occluded(self, scene: NativeScene, origins: np.ndarray, directions: np.ndarray,
                 tfar: np.ndarray) -> np.ndarray:
        """Whether anything lies on each ray (origins, directions (k, 3), from tnear 0 to
        tfar (k,)), as embreex's query="OCCLUDED" tells: (k,) bool. One call into the shim on
        the calling thread (the shadow bands' threads call side by side)."""
        origins = np.ascontiguousarray(origins, dtype=np.float32)
        directions = np.ascontiguousarray(directions, dtype=np.float32)
        tfar = np.ascontiguousarray(tfar, dtype=np.float32)
        blocked = np.empty(len(origins), np.bool_)
        done = self.shim.pc_occluded(self.embree.occluded16, scene.scene, len(origins),
                                     origins.ctypes.data, directions.ctypes.data,
                                     tfar.ctypes.data, 0, blocked.ctypes.data)
        if done != len(origins):
            raise RuntimeError(f"the packet tracer traced {done} of {len(origins)} rays")
        return blocked

    def trace_shadows(self, scene: NativeScene, shadow_scene: ShimShadowScene,
                      lights: ctypes.Array, rule: ShimShadowRule, bits: np.ndarray,
                      traced: np.ndarray, threads: int) -> None:
        """The shim's shadow rays (pc_trace_shadows) of `lights` (ShimLight) at the hits and
        geometry `shadow_scene` points to (the positions and faces `scene`'s own), into the
        visibility planes `bits` and `traced` (C-contiguous uint32, words x pixels). Each of
        `threads` Python threads makes one call, as in `trace`."""

        def work(counter: int) -> int:
            return self.shim.pc_trace_shadows(
                self.embree.occluded16, scene.scene, ctypes.byref(shadow_scene), lights,
                len(lights), ctypes.byref(rule), counter, BAND_ROWS, SHADOW_QUERY_FLAGS,
                bits.ctypes.data, traced.ctypes.data)

        rows = shadow_scene.height
        if min(on_threads(work, min(threads, -(-rows // BAND_ROWS)))) < 0:
            raise RuntimeError("the packet tracer refused the shadow rays' arguments")

    def offset_origins(self, rule: ShimShadowRule, p: np.ndarray, n: np.ndarray,
                       span: np.ndarray | None = None) -> np.ndarray:
        """The shim's ray origins: points p along unit normals n ((k, 3) float32), with the
        triangle term where span (k,) is given (shadows.offset_ray_origin's rule): what the
        tests check pc_trace_shadows' arithmetic with, bit for bit."""
        p, n = (np.ascontiguousarray(a, dtype=np.float32) for a in (p, n))
        span = None if span is None else np.ascontiguousarray(span, dtype=np.float32)
        out = np.empty_like(p)
        self.shim.pc_offset_origins(ctypes.byref(rule), len(p), p.ctypes.data, n.ctypes.data,
                                    None if span is None else span.ctypes.data, out.ctypes.data)
        return out

    def sample_rays(self, frame: CameraFrame, pixels: np.ndarray, k: int, seed: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The positions x, y (float64) and directions ((n, 3) float32) of the samples
        `trace_samples` traces, by the shim's arithmetic."""
        pixels = np.ascontiguousarray(pixels, dtype=np.int64)
        n = len(pixels) * k * k
        x, y, d = np.empty(n), np.empty(n), np.empty((n, 3), np.float32)
        self.shim.pc_sample_rays(ctypes.byref(ShimCamera.of(frame)), frame.width, frame.height,
                                 pixels.ctypes.data, len(pixels), k, seed, x.ctypes.data,
                                 y.ctypes.data, d.ctypes.data)
        return x, y, d

    def directions(self, frame: CameraFrame) -> np.ndarray:
        """The shim's rays of every pixel, (n, 3) float32, as CameraFrame.directions lays
        them out."""
        out = np.empty((frame.width * frame.height, 3), np.float32)
        scratch = np.empty(4 * frame.width, np.float32)
        self.shim.pc_directions(ctypes.byref(ShimCamera.of(frame)), frame.width, frame.height,
                                0, frame.height, scratch.ctypes.data, out.ctypes.data)
        return out


def run_threads(work: Callable[[int], None], threads: int) -> None:
    """work(i) for i in range(threads), each on a Python thread of its own (0 on this one),
    all at once: the shim's calls release the GIL, so they run side by side."""
    workers = [threading.Thread(target=work, args=(i,)) for i in range(1, threads)]
    for worker in workers:
        worker.start()
    work(0)
    for worker in workers:
        worker.join()


def on_threads(call: Callable[[int], int], threads: int) -> list[int]:
    """call(counter) on `threads` threads at once (at least one): `counter` is the address of
    an int32, zeroed on a cache line of its own, from which the shim's calls take their
    shares of the work (rows, pixels) until none is left. Returns each call's result."""
    counter = aligned_empty(32, np.int32)
    counter[0] = 0
    threads = max(1, threads)
    done = [0] * threads

    def work(i: int) -> None:
        done[i] = call(counter.ctypes.data)

    run_threads(work, threads)
    return done


def _check_traced(traced: list[int], rays: int) -> None:
    if min(traced) < 0 or sum(traced) != rays:
        raise RuntimeError(f"the packet tracer traced {traced} of {rays} rays")


def probe_hit_layout(embree: Embree) -> int:
    """Traces one packet through rtcIntersect16 from Python, into a buffer of 64 words a lane
    filled with a sentinel: even lanes at a triangle, odd ones away from it. Returns how many
    words Embree's hit record has (highest written + 1: 21 on Embree 4.3+); raises where the
    words the shim reads are not where it reads them or Embree writes past its buffer."""
    scene = NativeScene(embree, np.float32([[-1, -1, 5], [3, -1, 5], [-1, 3, 5]]),
                        np.int32([[0, 1, 2]]))
    words = 64
    packet = aligned_empty(words * 16, np.uint32).reshape(words, 16)
    packet[:] = 0xDEADBEEF
    floats = packet.view(np.float32)
    hit = np.arange(16) % 2 == 0
    floats[:W_DIR_Z] = 0  # origin, tnear, direction x and y
    floats[W_DIR_Z] = np.where(hit, 1.0, -1.0)
    floats[W_DIR_Z + 1] = 0  # time
    floats[W_TFAR] = np.inf
    packet[W_MASK] = INVALID_ID
    packet[W_ID] = np.arange(16)
    packet[W_ID + 1] = 0  # flags
    packet[W_GEOM] = packet[W_PRIM] = INVALID_ID
    before = packet.copy()
    valid = aligned_empty(16, np.int32)
    valid[:] = -1
    arguments = (ctypes.c_uint32 * 16)(RTC_RAY_QUERY_FLAG_COHERENT, RTC_FEATURE_FLAG_ALL)
    embree.lib.rtcIntersect16(valid.ctypes.data, scene.scene, packet.ctypes.data,
                              ctypes.addressof(arguments))
    embree.check("the layout probe")
    written = np.flatnonzero((before != packet).any(axis=1))
    top = int(written.max()) + 1 if len(written) else 0
    u, v = floats[W_U][hit], floats[W_V][hit]
    if not (np.all(packet[W_GEOM][hit] == 0) and np.all(packet[W_PRIM][hit] == 0)
            and np.all(packet[W_GEOM][~hit] == INVALID_ID)
            and np.allclose(floats[W_TFAR][hit], 5.0) and np.all(np.isinf(floats[W_TFAR][~hit]))
            and np.all((u >= 0) & (v >= 0) & (u + v <= 1))):
        raise NativeUnavailable("Embree's packet hit record is not laid out as the shim reads it")
    if top > PACKET_WORDS:
        raise NativeUnavailable(f"Embree writes {top} words a lane, the shim has {PACKET_WORDS}")
    return top


SELF_CHECK_SEED = 12345  # any: the check compares the shim's rays at its own positions


def check_frame() -> CameraFrame:
    """A 40 x 25 image (1000 rays) of the self-check's cylinder, from the origin down +z."""
    forward, up = np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, up)
    return CameraFrame(right=right, up=np.cross(right, forward), forward=forward,
                       tan_half_fov=math.tan(math.radians(25.0)), width=40, height=25)


def self_check(tracer: PacketTracer) -> None:
    """1000 rays at a cylinder filling half the image (hits, misses, silhouettes, a cap's
    edge; made with NumPy alone: trimesh's icosphere would cost every render its 0.1 s
    import, issue 12): the
    directions must equal CameraFrame.directions bit for bit and the hits embreex's: the same
    prim id on every ray but at most two exact ties (an edge or vertex shared by two
    triangles, the same t), t, u, v within 1e-6 (bit-equal on every mesh measured; the margin
    allows for another CPU's reciprocal)."""
    from embreex import rtcore_scene
    from embreex.mesh_construction import TriangleMesh

    from .shapes import cylinder

    mesh = cylinder(0.8, 1.6, sections=32)
    positions = (mesh.positions + np.array([0.1, -0.05, 2.2])).astype(np.float32)
    faces = mesh.faces.astype(np.int32)
    frame = check_frame()
    directions = frame.directions(0, frame.height)
    if not np.array_equal(tracer.directions(frame).view(np.uint32), directions.view(np.uint32)):
        raise NativeUnavailable("its rays differ from CameraFrame.directions")
    # Sub-pixel samples (3 x 3 in every 7th pixel): at the shim's positions, which must lie
    # in their pixels, the rays of CameraFrame.directions_at (tests/test_packets.py compares
    # the positions with samples.SamplePattern's, which this module is below)
    pixels = np.arange(0, frame.width * frame.height, 7)
    x, y, d = tracer.sample_rays(frame, pixels, 3, SELF_CHECK_SEED)
    px, py = np.repeat(pixels % frame.width, 9), np.repeat(pixels // frame.width, 9)
    if not (np.array_equal(d.view(np.uint32), frame.directions_at(x, y).view(np.uint32))
            and np.all((x >= px) & (x < px + 1) & (y >= py) & (y < py + 1))):
        raise NativeUnavailable("its sample rays differ from CameraFrame.directions_at")
    n = frame.width * frame.height
    ours = (np.empty(n, np.float32), np.empty(n, np.int32), np.empty(n, np.float32),
            np.empty(n, np.float32))
    scene = tracer.scene(positions, faces)
    tracer.trace(scene, frame, ours, threads=1)
    reference = rtcore_scene.EmbreeScene()
    TriangleMesh(reference, positions, faces)
    theirs = reference.run(np.zeros_like(directions), directions, output=1)
    t, prim = theirs["tfar"], theirs["primID"]
    hit = prim >= 0
    differ = np.flatnonzero(ours[1] != prim)
    ties = all(ours[0][i] == t[i] and ours[1][i] >= 0 and hit[i]
               and set(faces[ours[1][i]]) & set(faces[prim[i]]) for i in differ)
    same = hit & (ours[1] == prim)
    close = all(np.all(np.abs(a[same] - theirs[k][same]) <= 1e-6 * np.maximum(1, theirs[k][same]))
                for a, k in ((ours[0], "tfar"), (ours[2], "u"), (ours[3], "v")))
    if not (0.2 < hit.mean() < 0.9 and len(differ) <= 2 and ties and close
            and np.array_equal(np.isinf(ours[0]), ~hit)):
        raise NativeUnavailable(f"its hits differ from embreex's ({len(differ)} prim ids)")
    # The same rays as occlusion rays, ending short of their hit or past it in turn
    tfar = np.where(hit, t * np.where(np.arange(n) % 2, 1.001, 0.999), np.inf).astype(np.float32)
    origins = np.zeros_like(directions)
    blocked = tracer.occluded(scene, origins, directions, tfar)
    if not (np.array_equal(blocked, reference.run(origins, directions, dists=tfar,
                                                  query="OCCLUDED") >= 0)
            and np.array_equal(blocked, hit & (np.arange(n) % 2 == 1))):
        raise NativeUnavailable("its occlusion rays differ from embreex's")


_loaded: PacketTracer | bool | None = False  # False: not tried yet in this process
_lock = threading.Lock()


def packet_tracer() -> PacketTracer | None:
    """The native packet tracer, or None (after one PacketWarning) where it cannot be had or
    disagrees with embreex; tried once a process. PHONGCAST_PACKETS=0: None, silently."""
    global _loaded
    with _lock:
        if _loaded is False:
            _loaded = _load()
        return _loaded


def _load() -> PacketTracer | None:
    if os.environ.get(ENVIRONMENT) == "0":
        return None
    try:
        embree = Embree(find_libembree())
        tracer = PacketTracer(embree, load_shim(find_shim()))
        probe_hit_layout(embree)
        self_check(tracer)
        return tracer
    except Exception as error:  # anything at all: embreex's loop is always there
        warnings.warn(f"Embree packets unavailable, tracing with embreex's loop: {error}",
                      PacketWarning, stacklevel=3)
        return None
