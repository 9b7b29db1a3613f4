"""The OpenCL shader: kernels/shade.cl on PoCL's CPU device (or any OpenCL device).

Programs are built once per process for each configuration (device, light counts by kind,
precision, the layers written). Mesh and table buffers are made once per `ShadingInputs` and
kept; the hit buffer and the output layers are wrapped in place (CL_MEM_USE_HOST_PTR), which
PoCL's CPU device uses without a copy.
"""

from __future__ import annotations

import errno
import functools
import os
import threading
import warnings
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .accuracy import (
    BLIND_SPOT_SLOPE,
    DIRECTIONAL_GRAZING_FLOOR,
    DIRECTIONAL_GRAZING_SLOPE,
    FLOAT32_EPS,
    GRAZING_SLOPE,
    N_DOT_L_ERROR_FLOOR,
    N_DOT_L_ERROR_SLOPE,
    NARROW_CONE,
    WIDE_SHININESS,
    highlight_cutoff,
    max_shininess,
)
from .blind_spot import BITS, LARGE_BIT, BlindSpot, blind_spot_faces
from .choices import PRECISIONS
from .cores import cores, limited
from .errors import OpenCLError
from .hits import HitBuffer
from .layers import Layers
from .model import LIGHT_KINDS
from .tables import (
    L_COS_OUTER,
    L_COS_OUTER_LO,
    L_DIRECTION,
    L_DIRECTION_LO,
    L_INV_CONE_WIDTH,
    L_POSITION,
    L_POSITION_LO,
    M_HIGHLIGHT_CUTOFF,
    M_SHININESS,
    ShadingInputs,
    kernel_defines,
)
from .visibility import Visibility, fill_shadow_layer

KERNEL_DIR = Path(__file__).parent / "kernels"
# Pixels per work-item, in both precisions: 16 float32 lanes are one AVX-512 register; the
# float64 kernel with 16 lanes (two registers) ran 11% faster than with 8 (measured).
VECTOR_WIDTH = 16
# Work-items per work-group, set explicitly: left to PoCL, large images got work-groups whose
# private data overflowed a thread's stack in the float64 kernel (a segmentation fault).
WORK_GROUP = 16


NUMPY_HINT = "--backend numpy renders without OpenCL"


def _cl():
    # pyopencl is imported only when OpenCL is used: --backend numpy renders without it.
    try:
        import pyopencl
    except ImportError as err:  # no OpenCL ICD loader (libOpenCL.so) on this machine
        raise OpenCLError(f"pyopencl cannot be loaded ({err}); {NUMPY_HINT}") from None
    return pyopencl


@dataclass(frozen=True)
class DeviceInfo:
    index: int
    platform: str
    name: str
    kind: str  # "CPU", "GPU", ...


def _all_devices() -> list:
    cl = _cl()
    if limited():  # PoCL's CPU device reads it once, when its platform starts
        os.environ.setdefault("POCL_MAX_PTHREAD_COUNT", str(cores()))
    try:
        platforms = cl.get_platforms()
    except cl.Error:  # no ICD loader or no platform
        return []
    devices = []
    for platform in platforms:
        try:
            devices += platform.get_devices()
        except cl.Error:  # a platform without devices
            continue
    return devices


def pocl_cache_folder() -> Path:
    """Where PoCL keeps compiled kernels (its pocl_cache_init_topdir): POCL_CACHE_DIR, else
    the XDG cache folder's pocl/kcache."""
    if os.environ.get("POCL_CACHE_DIR"):
        return Path(os.environ["POCL_CACHE_DIR"])
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.environ.get("HOME", ""),
                                                             ".cache")
    return Path(cache) / "pocl" / "kcache"


def no_device_reason() -> str:
    """Why no OpenCL device was found. PoCL offers no device when it cannot make its kernel
    cache folder (a read-only HOME): that is said, not "no platform"."""
    folder = pocl_cache_folder()
    try:
        folder.mkdir(parents=True, exist_ok=True)  # what PoCL does first
        if not os.access(folder, os.W_OK):  # a read-only file system refuses even root
            raise PermissionError(errno.EACCES, "not writable")
    except OSError as err:
        return (f"PoCL's kernel cache folder {folder} cannot be made or written "
                f"({err.strerror or err}), so PoCL offers no OpenCL device; set POCL_CACHE_DIR "
                "to a writable folder")
    return "no OpenCL platform found (pocl-binary-distribution provides PoCL's CPU device)"


def list_devices() -> list[DeviceInfo]:
    """Every OpenCL device of every platform, numbered as --device takes them."""
    cl = _cl()
    return [DeviceInfo(i, d.platform.name, d.name, cl.device_type.to_string(d.type))
            for i, d in enumerate(_all_devices())]


def default_device_index() -> int:
    """The first CPU device (PoCL's), else device 0."""
    return next((info.index for info in list_devices() if "CPU" in info.kind), 0)


@functools.cache
def _context(index: int):
    cl = _cl()
    devices = _all_devices()
    if not devices:
        raise OpenCLError(f"{no_device_reason()}; {NUMPY_HINT}")
    if not 0 <= index < len(devices):
        there = "; ".join(f"{i}: {d.platform.name} / {d.name}" for i, d in enumerate(devices))
        count = f"{len(devices)} device{'s' if len(devices) > 1 else ''}"
        raise OpenCLError(f"no OpenCL device {index}: there {'are' if len(devices) > 1 else 'is'}"
                          f" {count} ({there}); {NUMPY_HINT}")
    device = devices[index]
    try:
        context = cl.Context([device])
        return context, cl.CommandQueue(context), device
    except cl.Error as err:
        raise OpenCLError(f"OpenCL device {index} ({_device_name(device)}) cannot be used: "
                          f"{err}; {NUMPY_HINT}") from None


def _device_name(device) -> str:
    return f"{device.platform.name} / {device.name}"


@dataclass(frozen=True)
class KernelConfig:
    """What a shading program is compiled for: model no more than the scene holds (the
    light counts by kind, in LIGHT_KINDS order; the shadow slot of each light-table row, ()
    without shadows) and write no more than the render keeps (the layers)."""

    light_counts: tuple[int, ...]
    precision: str
    layers: tuple[str, ...] = Layers.DEFAULT
    shadow_slots: tuple[int, ...] = ()
    # the float64 parts of a float32 kernel (kernels/wide.h), each only where the scene asks:
    blind_spot: bool = False  # float64 light geometry where float32 cannot resolve a light
    narrow_cone: bool = False  # float64 penumbra of spot cones narrower than 1 / NARROW_CONE
    wide_specular: bool = False  # float64 specular path above WIDE_SHININESS
    blind_rows: tuple[int, ...] = ()  # the light-table rows whose blind-spot test can fire
    large_triangles: bool = False  # p from its float64 blend on large triangles
    positional_band: bool = False  # n.l's band for point and spot lights too (auto)

    @classmethod
    def for_inputs(cls, inputs: ShadingInputs, precision: str,
                   layers: tuple[str, ...] = Layers.DEFAULT,
                   blind: BlindSpot | None = None) -> KernelConfig:
        """The program these inputs need: in float32 kernels, the blind-spot test for the
        lights it can fire for (blind_spot.py; `blind`, if given, is its result for these
        inputs) and the float64 cone of narrow spots; the float64 specular
        path in `auto` for a scene using a shininess above WIDE_SHININESS, and p from its
        float64 blend on large triangles in `auto` (blind_spot.py)."""
        counts = tuple(inputs.lights.counts[kind] for kind in LIGHT_KINDS)
        if precision == "accurate":
            blind = BlindSpot((), np.zeros(1, np.uint32))
        else:
            blind = blind or blind_spot_faces(inputs, large=marks_large(precision),
                                              band=marks_band(precision))
        rows = blind.rows
        narrow = precision != "accurate" and any(
            kind == "spot" and row[L_INV_CONE_WIDTH] > NARROW_CONE
            for kind, row in zip(inputs.lights.kinds, inputs.lights.rows, strict=True))
        return cls(counts, precision, layers, blind_spot=bool(rows), narrow_cone=narrow,
                   wide_specular=precision == "auto" and max_shininess(inputs) > WIDE_SHININESS,
                   blind_rows=rows, large_triangles=blind.large,
                   positional_band=marks_band(precision) and any(
                       inputs.lights.kinds[row] != "directional" for row in rows))

    def options(self) -> list[str]:
        counts = [f"-DN_{kind.upper()}={count}"
                  for kind, count in zip(LIGHT_KINDS, self.light_counts, strict=True)]
        writes = [f"-DWRITE_{name.upper()}={int(name in self.layers)}"
                  for name in Layers.ALL if name != "beauty"]
        tested = "||".join(f"(i)=={row}" for row in self.blind_rows) or "0"
        wide = [f"-DPC_BLIND_SPOT={int(self.blind_spot)}", f"-DPC_BLIND_SPOT_ROW(i)=({tested})",
                f"-DBLIND_SPOT_BITS={BITS}", f"-DLARGE_TRIANGLE_BIT={LARGE_BIT}u",
                f"-DPC_LARGE_TRIANGLES={int(self.large_triangles)}",
                f"-DPC_POSITIONAL_BAND={int(self.positional_band)}",
                f"-DPC_NARROW_CONE={int(self.narrow_cone)}",
                f"-DPC_WIDE_SPECULAR={int(self.wide_specular)}",
                f"-DUNIT_ROUNDOFF={FLOAT32_EPS!r}", f"-DBLIND_SPOT_SLOPE={BLIND_SPOT_SLOPE!r}",
                f"-DGRAZING_SLOPE={GRAZING_SLOPE!r}",
                f"-DDIRECTIONAL_GRAZING_SLOPE={DIRECTIONAL_GRAZING_SLOPE!r}",
                f"-DDIRECTIONAL_GRAZING_FLOOR={DIRECTIONAL_GRAZING_FLOOR!r}",
                f"-DN_DOT_L_ERROR_SLOPE={N_DOT_L_ERROR_SLOPE!r}",
                f"-DN_DOT_L_ERROR_FLOOR={N_DOT_L_ERROR_FLOOR!r}",
                f"-DNARROW_CONE={NARROW_CONE!r}",
                f"-DWIDE_SHININESS={WIDE_SHININESS!r}"]
        return [*counts, *writes, *shadow_options(self.shadow_slots), *wide,
                *common_options(self.precision)]


def marks_large(precision: str) -> bool:
    """Whether large triangles are marked (blind_spot.py): in auto, whose 1e-5 needs p
    rounded by u |p| there; fast keeps the float32 blend and states its grown bound (the
    float64 p cost it 1.075x on the benchmark scene, whose wall is large: docs/lighting.md)."""
    return precision == "auto"


def marks_band(precision: str) -> bool:
    """Whether point and spot lights have n.l's band besides D's test (blind_spot.py,
    kernels/lights_at.h): in auto, whose 1e-5 needs it near a far light's terminator; fast
    states its bound there instead (docs/lighting.md)."""
    return precision == "auto"


def shadow_options(slots: tuple[int, ...]) -> list[str]:
    """SHADOWS, and PC_SHADOW_SLOT(i): the slot of table row i as one constant expression
    (kernels/shadows.h). No shadow-casting light: SHADOWS=0, no code."""
    if not any(slot >= 0 for slot in slots):
        return ["-DSHADOWS=0"]
    cases = "".join(f"(i)=={row}?{slot}:" for row, slot in enumerate(slots) if slot >= 0)
    return ["-DSHADOWS=1", f"-DPC_SHADOW_SLOT(i)=({cases}-1)"]


def common_options(precision: str) -> list[str]:
    """The build options every program of kernels/ takes: precision, vector width, include
    path, the table layouts, and the argument names kept for binding by name."""
    return [f"-DPHONG_ACCURATE={int(precision == 'accurate')}", f"-DVW={VECTOR_WIDTH}",
            f"-I{KERNEL_DIR}", "-cl-kernel-arg-info", *kernel_defines()]


def argument_names(kernel) -> tuple[str, ...]:
    """A built kernel's parameter names, in its signature's order: the host binds arguments
    by name, so the kernel source is the one statement of their order."""
    info = _cl().kernel_arg_info.NAME
    return tuple(kernel.get_arg_info(i, info) for i in range(kernel.num_args))


@functools.cache
def build_program(device_index: int, source_name: str, options: tuple[str, ...]):
    """Build a program of kernels/ once per process; PoCL caches the binary across processes."""
    cl = _cl()
    context, _, device = _context(device_index)
    try:
        source = (KERNEL_DIR / source_name).read_text()
    except OSError as err:  # a broken installation: the kernels are package data
        raise OpenCLError(f"kernel source {KERNEL_DIR / source_name} cannot be read "
                          f"({err.strerror}); reinstall phongcast, or {NUMPY_HINT}") from None
    program = cl.Program(context, source)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # pyopencl warns on any non-empty build log
            return program.build(options=list(options))
    except cl.Error as err:
        raise OpenCLError(f"building kernels/{source_name} failed on {_device_name(device)} "
                          f"(--verbose shows the build log); {NUMPY_HINT}",
                          log=_build_log(cl, program, device, err)) from None


def _build_log(cl, program, device, err: Exception) -> str:
    """The compiler's log for `device`; pyopencl's error message as a fallback (it carries the
    log of every device, with its own prefix)."""
    try:
        log = program.get_build_info(device, cl.program_build_info.LOG)
    except cl.Error:
        log = ""
    return log.strip() or str(err)


def _check_hits(hits: HitBuffer) -> None:
    """The kernel reads the arrays as raw memory: their types and sizes must be right."""
    for name, dtype in HitBuffer.ARRAYS.items():
        a = getattr(hits, name)
        if a.dtype != dtype or a.shape != (hits.pixels,) or not a.flags.c_contiguous:
            raise ValueError(f"HitBuffer.{name} must be a contiguous {np.dtype(dtype).name} "
                             f"array of {hits.pixels}, got {a.dtype} {a.shape}")


def _check_visibility(visibility: Visibility | None, hits: HitBuffer,
                      inputs: ShadingInputs) -> None:
    """The kernel reads the bits as raw memory, a slot per shadow-casting row of the table."""
    if visibility is None:
        return
    bits = visibility.bits
    if len(visibility.slots) != len(inputs.lights.rows):
        raise ValueError(f"visibility has slots for {len(visibility.slots)} lights, the light "
                         f"table {len(inputs.lights.rows)}")
    if (bits.dtype != np.uint32 or bits.ndim != 2 or bits.shape[1] != hits.pixels
            or bits.shape[0] * 32 < visibility.count or not bits.flags.c_contiguous):
        raise ValueError(f"visibility.bits must be contiguous uint32 (words, {hits.pixels}), "
                         f"got {bits.dtype} {bits.shape}")


def _kernel_layers(names: tuple[str, ...]) -> tuple[str, ...]:
    """The layers the kernel writes (the host fills the optional ones)."""
    return tuple(name for name in names if name not in Layers.HOST_MADE)


def _check_layers(layers: Layers, hits: HitBuffer) -> None:
    if layers.names != Layers.select(layers.names):
        raise ValueError(f"out must hold the beauty and layers in Layers.ALL's order, got "
                         f"{layers.names}")
    for name in layers.names:
        channels, a = Layers.CHANNELS[name], layers.planes[name]
        if (a.dtype != np.float32 or a.shape != (channels, hits.height, hits.width)
                or not a.flags.c_contiguous):
            raise ValueError(f"out.planes[{name!r}] must be contiguous float32 "
                             f"({channels}, {hits.height}, {hits.width}), got {a.dtype} "
                             f"{a.shape}")


class OpenCLShader:
    """Shades hit buffers on one device. Keep one per device: it keeps its programs and the
    buffers of the last `ShadingInputs`."""

    def __init__(self, device_index: int | None = None, precision: str = "fast") -> None:
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
        self.device_index = default_device_index() if device_index is None else device_index
        self.context, self.queue, self.device = _context(self.device_index)
        self.precision = precision
        self._inputs: ShadingInputs | None = None
        self._geometry = None
        self._kernels: dict[KernelConfig, tuple[object, tuple[str, ...]]] = {}
        # the argument of each output layer a kernel is built not to write
        self._placeholder = np.zeros(4, np.float32)  # never written (tests/test_layers.py)
        self._unused = self._wrap(self._placeholder, writable=True)
        # the visibility argument of a kernel built without shadows, never read
        self._no_visibility = self._wrap(np.zeros(1, np.uint32))
        # One launch at a time: a kernel's arguments are set, then it is enqueued, and a
        # caller's threads may share this shader.
        self._lock = threading.Lock()

    @property
    def device_name(self) -> str:
        return _device_name(self.device)

    @property
    def real(self) -> type:
        return np.float64 if self.precision == "accurate" else np.float32  # auto: float32

    def _wrap(self, array: np.ndarray, writable: bool = False):
        cl = _cl()
        flags = (cl.mem_flags.READ_WRITE if writable else cl.mem_flags.READ_ONLY)
        if array.nbytes == 0:  # OpenCL has no empty buffers
            array = np.zeros(4, array.dtype)
        return cl.Buffer(self.context, flags | cl.mem_flags.USE_HOST_PTR, hostbuf=array)

    def _bind(self, inputs: ShadingInputs) -> None:
        """Make the mesh buffers once per geometry, the table buffers once per inputs (new
        lights on the same geometry rebuild only the tables)."""
        if self._inputs is inputs:
            return
        g = inputs.geometry
        if self._geometry is not g:
            # int4 triangle records: three vertex indices and the material, one load a lane
            triangles = np.ascontiguousarray(np.column_stack([g.faces, g.face_material]),
                                             dtype=np.int32)
            self._mesh = {"positions": g.positions, "normals": g.normals,  # kept referenced
                          "triangles": triangles, "face_object": g.face_object}
            self._mesh_buffers = {name: self._wrap(a) for name, a in self._mesh.items()}
            self._geometry = g
        environment = inputs.environment()
        materials = inputs.materials.copy()
        sh = materials[:, M_SHININESS]
        tiny = np.finfo(self.real).tiny
        materials[:, M_HIGHLIGHT_CUTOFF] = highlight_cutoff(sh, inputs, self.real)
        # A positive shininess stays positive in the kernel's precision: 0^sh = 0 for every
        # sh > 0 but 0^0 = 1, and a shininess of 1e-190 rounded to float32's 0 would light
        # every r.v <= 0 (found by tests/test_auto_precision.py).
        materials[:, M_SHININESS] = np.where((sh > 0) & (sh < tiny), tiny, sh)
        with np.errstate(over="ignore", invalid="ignore"):
            # a huge 1/range becomes inf in float32: w = 0
            lights = inputs.lights.rows.copy()
            # A direction's component below the real's range keeps its sign: n.l of a light
            # travelling 1e-283 below the horizon is positive, and the gate n.l > 0 turns the
            # highlight on (x^0 = 1 at sh = 0); rounded to 0 it would be off (found by
            # tests/test_properties.py).
            d = lights[:, L_DIRECTION:L_DIRECTION + 3]
            tiny = np.finfo(self.real).tiny
            lights[:, L_DIRECTION:L_DIRECTION + 3] = np.where((d != 0) & (np.abs(d) < tiny),
                                                              np.sign(d) * tiny, d)
            for hi, lo, count in ((L_POSITION, L_POSITION_LO, 3), (L_DIRECTION, L_DIRECTION_LO, 3),
                                  (L_COS_OUTER, L_COS_OUTER_LO, 1)):
                x = lights[:, hi:hi + count]  # what the kernel's real loses of it
                lights[:, lo:lo + count] = x - x.astype(self.real).astype(np.float64)
            self._tables = {name: np.ascontiguousarray(a, dtype=self.real) for name, a in (
                ("materials", materials), ("lights", lights), ("environment", environment))}
        # the triangles' blind-spot marks (blind_spot.py): lights-dependent, with the tables
        blind = (blind_spot_faces(inputs, large=marks_large(self.precision),
                                  band=marks_band(self.precision))
                 if self.precision != "accurate" else None)
        self._tables["face_lights"] = (blind.faces if blind is not None
                                       else np.zeros(1, np.uint32))
        self._table_buffers = {name: self._wrap(a) for name, a in self._tables.items()}
        # the program these inputs need, but for the layers: once, not per launch
        self._config = KernelConfig.for_inputs(inputs, self.precision, blind=blind)
        self._inputs = inputs

    def _kernel_for(self, layers: tuple[str, ...], visibility: Visibility | None):
        """The shade kernel for the bound inputs, these layers and these shadows, with its
        argument names."""
        slots = () if visibility is None else visibility.slots
        config = replace(self._config, layers=_kernel_layers(layers), shadow_slots=slots)
        if config not in self._kernels:
            program = build_program(self.device_index, "shade.cl", tuple(config.options()))
            kernel = _cl().Kernel(program, "shade")
            self._kernels[config] = kernel, argument_names(kernel)
        return self._kernels[config]

    def prepare(self, inputs: ShadingInputs, pixels: int = 1,
                layers: tuple[str, ...] = Layers.DEFAULT, shadow_slots: tuple[int, ...] = ()
                ) -> None:
        """Build the program for `inputs` and launch it once, over the grid of an image of
        `pixels` but on a single pixel's hit buffer (the work-items past it return at once).
        PoCL compiles a kernel's work-group function at its first launch, specialized for the
        grid's size class (a small grid's would not serve a large one: 0.2 to 0.8 s again,
        measured), so that a render times compiling as compiling (its `compile` stage) and
        shading as shading. shadow_slots: those the render's visibility will have."""
        visibility = Visibility.unblocked(shadow_slots, 1) if shadow_slots else None
        self.shade(HitBuffer.empty(1, 1), inputs, grid_pixels=pixels, layers=layers,
                   visibility=visibility)

    def shade(self, hits: HitBuffer, inputs: ShadingInputs, out: Layers | None = None,
              grid_pixels: int | None = None, layers: tuple[str, ...] | None = None,
              visibility: Visibility | None = None) -> Layers:
        """Shade every pixel of `hits` into `layers` (default: Layers.DEFAULT; the beauty is
        always written). `out`, float32 layers of the same size, is reused: its own layers are the
        ones written, and `layers`, if given too, must name the same.
        grid_pixels: launch as for an image of that many pixels (see prepare).
        visibility: which shadow-casting lights reach each pixel (shadows.trace_shadows);
        None: nothing is blocked, and the kernel is built without shadows."""
        if layers is None:
            layers = out.names if out is not None else Layers.DEFAULT
        elif out is not None and Layers.select(layers) != out.names:
            raise ValueError(f"layers {Layers.select(layers)} differ from out's {out.names}")
        if visibility is not None and not visibility.count:
            visibility = None  # no light casts shadows: the kernel without them
        _check_visibility(visibility, hits, inputs)
        with self._lock:
            return self._shade(hits, inputs, out, grid_pixels, layers, visibility)

    def _shade(self, hits: HitBuffer, inputs: ShadingInputs, out: Layers | None,
               grid_pixels: int | None, names: tuple[str, ...],
               visibility: Visibility | None) -> Layers:
        cl = _cl()
        _check_hits(hits)
        if out is None:
            out = Layers.touched(hits.width, hits.height, names)
        _check_layers(out, hits)
        self._bind(inputs)
        kernel, names = self._kernel_for(out.names, visibility)
        written = {name: self._wrap(planes, writable=True) for name, planes in out.planes.items()
                   if name not in Layers.HOST_MADE}
        args = {"n": np.int32(hits.pixels),
                **{f"hit_{name}": self._wrap(getattr(hits, name)) for name in HitBuffer.ARRAYS},
                **self._mesh_buffers, **self._table_buffers,
                **{f"out_{name}": written.get(name, self._unused) for name in Layers.ALL},
                "visibility": self._no_visibility if visibility is None
                else self._wrap(visibility.bits)}
        blocks = -(-(grid_pixels or hits.pixels) // VECTOR_WIDTH)  # a work-item a block
        groups = -(-blocks // WORK_GROUP)  # the kernel skips the blocks past the image
        try:
            kernel(self.queue, (groups * WORK_GROUP,), (WORK_GROUP,),
                   *(args[name] for name in names))
            # Mapping hands the results back to the host: with USE_HOST_PTR on a CPU device
            # it is the host array itself, no copy.
            for name, buf in written.items():
                mapped, _ = cl.enqueue_map_buffer(self.queue, buf, cl.map_flags.READ, 0,
                                                  out.planes[name].shape, np.float32)
                mapped.base.release()
            self.queue.finish()
        except cl.Error as err:
            raise OpenCLError(f"shading failed on {self.device_name}: {err}; "
                              f"{NUMPY_HINT}") from None
        if "shadow" in out.planes:  # the host's layer: visibility.py makes it for both shaders
            fill_shadow_layer(out.planes["shadow"].reshape(-1), hits.prim, visibility)
        return out
