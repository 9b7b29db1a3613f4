"""Scene files: the TOML format of docs/scene-format.md, read into small frozen dataclasses.

Every rule of the format is checked here, before anything is traced or allocated. A violation
raises `SceneError` naming the file, the key path (`lights[2].outer_angle`) and what is wrong.
"""

from __future__ import annotations

import datetime
import difflib
import math
import re
import stat
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

Vec3 = tuple[float, float, float]

LIGHT_KINDS = ("point", "spot", "directional")
GLTF_SUFFIXES = (".gltf", ".glb")
SHAPES = ("sphere", "plane", "box", "torus", "cylinder")
MAX_SIDE = 32768
DEFAULT_MEMORY_BUDGET = 8 * 2**30  # bytes; raised with --memory-budget
# What one pixel costs at the peak of a render at most: the hit buffer (16 B), the seven output
# layers (beauty RGBA, four RGB terms, Z, N: 20 floats) in float64 as the NumPy reference makes
# them (160 B), and slack (16 B). A render states its own cost (RenderOptions.bytes_per_pixel:
# 112 B for OpenCL with every layer, 48 B for the beauty alone; measured 102 B and 37 B).
BYTES_PER_PIXEL = 192
# The fast shader and the EXR are float32 (largest 3.4e38): a shininess or a pixel beyond this
# would become inf, and inf * 0 a NaN.
FLOAT32_LIMIT = 1e38
# How far from the camera geometry and lights may be: the float32 shader squares distances,
# and (1e18)^2 * 3 stays below float32's largest.
REACH_LIMIT = 1e18
# Directions are normalized in float64 by sqrt(x.x): beyond these lengths x.x under- or
# overflows and the unit vector is NaN.
MIN_LENGTH, MAX_LENGTH = 1e-100, 1e100


def _escape_char(c: str) -> str:
    code = ord(c)
    return f"\\u{code:04x}" if code <= 0xFFFF else f"\\U{code:08x}"


def printable(text: str) -> str:
    """`text` with each non-printable character (line breaks included) as an escape: a message
    stays one line whatever a file name or a key holds."""
    return "".join(c if c.isprintable() else _escape_char(c) for c in text)


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def key_name(name: str) -> str:
    """One key of a key path as TOML writes it: bare if it can be, else quoted and escaped."""
    if _BARE_KEY.fullmatch(name):
        return name
    quoted = "".join("\\" + c if c in '"\\' else c if c.isprintable() else _escape_char(c)
                     for c in name)
    return f'"{quoted}"'


class SceneError(ValueError):
    """Bad input: a file, the key path inside it, and what is wrong."""

    def __init__(self, file: Path | str, key: str, message: str) -> None:
        self.file, self.key, self.message = str(file), key, message
        where = f"{self.file}: {key}: " if key else f"{self.file}: "
        super().__init__(printable(where + message))


class UnreadableFile(Exception):
    """Why an input file (a scene, a mesh) cannot be read; the caller adds where it is named."""


def read_input(path: Path, what: str) -> bytes:
    """The bytes of a regular file, or UnreadableFile saying why not. A FIFO or a device would
    block or never end, so only regular files are read."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        raise UnreadableFile("no such file") from None
    except NotADirectoryError:
        raise UnreadableFile("no such file (a folder in its path is a file)") from None
    except (OSError, ValueError) as err:  # ValueError: a NUL byte in the name
        raise UnreadableFile(f"cannot be read: {_os_reason(err)}") from None
    if stat.S_ISDIR(mode):
        raise UnreadableFile(f"is a directory, not a {what}")
    if not stat.S_ISREG(mode):
        raise UnreadableFile(f"is not a regular file, not a {what}")
    try:
        return path.read_bytes()
    except OSError as err:
        raise UnreadableFile(f"cannot be read: {_os_reason(err)}") from None


def _os_reason(err: Exception) -> str:
    return getattr(err, "strerror", None) or str(err)


@dataclass(frozen=True)
class Camera:
    position: Vec3
    look_at: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = 40.0  # vertical, degrees


@dataclass(frozen=True)
class Material:
    """Phong reflectances: m_d, m_s, sh, m_a, m_e."""

    diffuse: Vec3 = (0.8, 0.8, 0.8)
    specular: Vec3 = (0.0, 0.0, 0.0)
    shininess: float = 32.0
    ambient: Vec3 | None = None  # None: the diffuse colour
    emissive: Vec3 = (0.0, 0.0, 0.0)

    @property
    def m_a(self) -> Vec3:
        return self.diffuse if self.ambient is None else self.ambient


@dataclass(frozen=True)
class Light:
    kind: Literal["point", "spot", "directional"]
    position: Vec3 | None = None
    direction: Vec3 | None = None  # the way the light travels
    color: Vec3 = (1.0, 1.0, 1.0)  # s_d
    specular: Vec3 | None = None  # s_s; None: the colour
    intensity: float = 1.0
    range: float | None = None  # None: pure inverse square
    inner_angle: float = 0.0  # half-angles in degrees
    outer_angle: float = 45.0

    @property
    def s_s(self) -> Vec3:
        return self.color if self.specular is None else self.specular


@dataclass(frozen=True)
class SceneObject:
    mesh: Path | None = None
    shape: str | None = None
    shape_params: dict[str, Any] = field(default_factory=dict)
    material: str | None = None
    smooth: bool = True
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec3 = (0.0, 0.0, 0.0)  # Euler degrees: about x, then y, then z
    scale: Vec3 = (1.0, 1.0, 1.0)
    key: str = ""  # its key path, for messages about its mesh file


@dataclass(frozen=True)
class Scene:
    path: Path
    camera: Camera
    width: int = 640
    height: int = 480
    materials: dict[str, Material] = field(default_factory=dict)
    objects: tuple[SceneObject, ...] = ()
    lights: tuple[Light, ...] = ()
    ambient: Vec3 = (0.0, 0.0, 0.0)  # s_a
    background: Vec3 = (0.0, 0.0, 0.0)

    def with_size(self, width: int | None, height: int | None,
                  budget: int = DEFAULT_MEMORY_BUDGET,
                  per_pixel: int = BYTES_PER_PIXEL) -> Scene:
        """The scene at another image size (the command line's --width/--height)."""
        w = self.width if width is None else width
        h = self.height if height is None else height
        check_image_size(self.path, w, h, budget, per_pixel)
        return replace(self, width=w, height=h)


SHAPE_DEFAULTS: dict[str, dict[str, Any]] = {
    "sphere": {"radius": 1.0, "subdivisions": 5},
    "plane": {"size": 10.0},
    "box": {"extents": (1.0, 1.0, 1.0)},
    "torus": {"major_radius": 1.0, "minor_radius": 0.25},
    "cylinder": {"radius": 0.5, "height": 1.0},
}
_TOP_KEYS = {"ambient", "background", "image", "camera", "materials", "objects", "lights"}
_CAMERA_KEYS = {"position", "look_at", "up", "fov"}
_MATERIAL_KEYS = {"diffuse", "specular", "shininess", "ambient", "emissive"}
_OBJECT_KEYS = {"mesh", "shape", "material", "smooth", "translate", "rotate", "scale"}
_LIGHT_KEYS = {
    "point": {"type", "position", "color", "specular", "intensity", "range"},
    "spot": {"type", "position", "direction", "color", "specular", "intensity", "range",
             "inner_angle", "outer_angle"},
    "directional": {"type", "direction", "color", "specular", "intensity"},
}
_REQUIRED = object()


def _owners(keys_of: dict[str, Iterable[str]]) -> dict[str, list[str]]:
    """For each key, the kinds (light types, shapes) that take it."""
    owners: dict[str, list[str]] = {}
    for kind, keys in keys_of.items():
        for key in keys:
            owners.setdefault(key, []).append(kind)
    return owners


_LIGHT_KEY_OWNERS = _owners(_LIGHT_KEYS)
_SHAPE_KEY_OWNERS = _owners(SHAPE_DEFAULTS)


class Table:
    """One TOML table being read: typed getters with defaults, and a check for unknown keys."""

    def __init__(self, file: Path, path: str, value: Any, allowed: Iterable[str] | None = None
                 ) -> None:
        self.file, self.path = file, path
        if not isinstance(value, dict):
            raise SceneError(file, path or "(top level)", f"must be a table, got {_kind(value)}")
        self.data = value
        if allowed is not None:
            self.only(allowed)

    def only(self, allowed: Iterable[str], elsewhere: dict[str, str] | None = None) -> None:
        """Refuse keys outside `allowed`, suggesting the nearest one: a typo must not render a
        different picture. `elsewhere` explains keys that belong to another light type or
        shape."""
        allowed = sorted(allowed)
        for key in self.data:
            if key in allowed:
                continue
            if elsewhere and key in elsewhere:
                raise self.error(key, elsewhere[key])
            near = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6)
            hint = (f"did you mean '{near[0]}'?" if near
                    else f"the keys here are {', '.join(allowed)}")
            raise self.error(key, f"unknown key ({hint})")

    def key(self, name: str) -> str:
        return f"{self.path}.{key_name(name)}" if self.path else key_name(name)

    def error(self, name: str, message: str, index: int | None = None) -> SceneError:
        """The error of key `name`, or of its element `index` (`position[1]`)."""
        key = self.key(name) if index is None else f"{self.key(name)}[{index}]"
        return SceneError(self.file, key, message)

    def _get(self, name: str, default: Any) -> Any:
        if name in self.data:
            return self.data[name]
        if default is _REQUIRED:
            raise self.error(name, "is required")
        return default

    def number(self, name: str, default: Any = _REQUIRED, *, lo: float | None = None,
               hi: float | None = None, lo_open: bool = False) -> float:
        value = self._get(name, default)
        if value is None:
            return value
        x = _finite(self, name, value)
        if lo is not None and (x <= lo if lo_open else x < lo):
            raise self.error(name, f"must be {'greater than' if lo_open else 'at least'} "
                                   f"{_fmt(lo)}, got {_fmt(x)}")
        if hi is not None and x > hi:
            raise self.error(name, f"must be at most {_fmt(hi)}, got {_fmt(x)}")
        return x

    def between(self, name: str, default: float, lo: float, hi: float, lo_name: str = ""
                ) -> float:
        """A number in [lo, hi]; `lo_name` names the key the lower bound comes from."""
        x = self.number(name, default)
        if not lo <= x <= hi:
            low = f"{lo_name} ({_fmt(lo)})" if lo_name else _fmt(lo)
            raise self.error(name, f"must be between {low} and {_fmt(hi)}, got {_fmt(x)}")
        return x

    def integer(self, name: str, default: Any, lo: int, hi: int) -> int:
        value = self._get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_kind(value)}")
        if not lo <= value <= hi:
            raise self.error(name, f"must be from {lo} to {hi}, got {_fmt_int(value)}")
        return value

    def _as_vec3(self, name: str, value: Any, *, scalar: bool = False) -> Vec3:
        if scalar and _is_number(value):
            x = _finite(self, name, value)
            return (x, x, x)
        if not isinstance(value, list) or len(value) != 3:
            wanted = "a number or a list of three numbers" if scalar else \
                "a list of three numbers"
            raise self.error(name, f"must be {wanted}, got {_kind(value)}")
        return tuple(_finite(self, name, c, i) for i, c in enumerate(value))  # type: ignore[return-value]

    def vec3(self, name: str, default: Any = _REQUIRED) -> Vec3:
        if name not in self.data:
            return self._get(name, default)
        return self._as_vec3(name, self.data[name])

    def direction(self, name: str, default: Any = _REQUIRED) -> Vec3:
        """A vector that is normalized later: its length must survive float64 squaring."""
        xyz = self.vec3(name, default)
        length = math.hypot(*xyz)
        if length == 0:
            raise self.error(name, f"must have a non-zero length, got {_fmt_value(xyz)}")
        if not MIN_LENGTH <= length <= MAX_LENGTH:
            raise self.error(name, f"must have a length from {_fmt(MIN_LENGTH)} to "
                                   f"{_fmt(MAX_LENGTH)}, got {_fmt(length)}")
        return xyz

    def color(self, name: str, default: Vec3 | None, *, grey: bool = False) -> Vec3 | None:
        if name not in self.data:
            return default
        rgb = self._as_vec3(name, self.data[name], scalar=grey)
        if min(rgb) < 0:
            raise self.error(name, f"colours must be non-negative, got {_fmt_value(rgb)}")
        return rgb

    def positive_vec3(self, name: str, default: Vec3) -> Vec3:
        """A size: one number for all three axes, or three; each greater than 0."""
        if name not in self.data:
            return default
        xyz = self._as_vec3(name, self.data[name], scalar=True)
        if min(xyz) <= 0:
            raise self.error(name, f"must be greater than 0, got {_fmt_value(self.data[name])}")
        return xyz

    def string(self, name: str, default: Any = _REQUIRED) -> str:
        value = self._get(name, default)
        if value is not None and not isinstance(value, str):
            raise self.error(name, f"must be a string, got {_kind(value)}")
        return value

    def boolean(self, name: str, default: bool) -> bool:
        value = self._get(name, default)
        if not isinstance(value, bool):
            raise self.error(name, f"must be true or false, got {_kind(value)}")
        return value


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _finite(table: Table, name: str, value: Any, index: int | None = None) -> float:
    if not _is_number(value):
        raise table.error(name, f"must be a number, got {_kind(value)}", index)
    try:
        x = float(value)
    except OverflowError:  # TOML integers have no size limit in tomllib
        raise table.error(name, f"must be finite, got {_fmt_int(value)}", index) from None
    if not math.isfinite(x):
        raise table.error(name, f"must be finite, got {x}", index)
    return x


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {_short(repr(value))}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, int):
        return f"integer {_fmt_int(value)}"
    if isinstance(value, datetime.date | datetime.time):
        return f"{type(value).__name__} {value.isoformat()}"
    return f"{type(value).__name__} {_short(repr(value))}"


def _short(text: str, limit: int = 60) -> str:
    return text if len(text) <= limit else text[:limit] + "..."


def _fmt(x: float) -> str:
    return f"{x:g}"


def _fmt_int(value: int) -> str:
    digits = len(str(abs(value)))
    return str(value) if digits <= 20 else f"an integer of {digits} digits"


def _fmt_value(value: Any) -> str:
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_fmt(c) if _is_number(c) else repr(c) for c in value) + "]"
    return _fmt(value)


def _fmt_bytes(n: float) -> str:
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.1f} MiB"


def check_image_size(file: Path | str, width: int, height: int,
                     budget: int = DEFAULT_MEMORY_BUDGET, per_pixel: int = BYTES_PER_PIXEL
                     ) -> None:
    """Refuse absurd sizes before any allocation: the side limit, then the memory budget at
    `per_pixel` bytes a pixel."""
    for name, value in (("image.width", width), ("image.height", height)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(file, name, f"must be an integer, got {_kind(value)}")
        if not 1 <= value <= MAX_SIDE:
            raise SceneError(file, name, f"must be from 1 to {MAX_SIDE}, got {_fmt_int(value)}")
    need = width * height * per_pixel
    if need > budget:
        raise SceneError(file, "image", f"{width}x{height} needs about {_fmt_bytes(need)}, "
                                        f"over the memory budget of {_fmt_bytes(budget)} "
                                        "(raise it with --memory-budget)")


def load_scene(path: Path | str, budget: int = DEFAULT_MEMORY_BUDGET,
               per_pixel: int = BYTES_PER_PIXEL) -> Scene:
    """Read and validate a scene file: TOML, or glTF (.gltf, .glb). Mesh files are checked
    later, when they are loaded."""
    path = Path(path)
    if path.suffix.lower() in GLTF_SUFFIXES:
        from .gltf import load_gltf_scene

        return load_gltf_scene(path, budget, per_pixel)
    try:
        data = read_input(path, "scene file")
    except UnreadableFile as err:
        raise SceneError(path, "", str(err)) from None
    return parse_scene(parse_toml(path, data), path, budget, per_pixel)


def parse_toml(path: Path, data: bytes) -> dict[str, Any]:
    """TOML bytes to a document; every syntax error says where, as line and column."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as err:
        line, column = _line_column(data, err.start)
        raise SceneError(path, "", f"is not UTF-8 text (TOML must be): byte 0x{data[err.start]:02x}"
                                   f" at line {line}, column {column}") from None
    text = text.removeprefix("\ufeff")  # an editor's byte-order mark is no part of the TOML
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(path, "", f"TOML syntax error: {_located(str(err), text)}") from None
    except ValueError:  # an integer longer than Python converts (4300 digits)
        where = re.search(r"[0-9_]{4300,}", text)
        at = _line_column(text, where.start()) if where else None
        place = f" (at line {at[0]}, column {at[1]})" if at else ""
        raise SceneError(path, "", f"TOML syntax error: an integer too long to read{place}"
                         ) from None
    except RecursionError:
        raise SceneError(path, "", "TOML syntax error: arrays or tables nested too deeply "
                                   "to read") from None


def _located(message: str, text: str) -> str:
    """tomllib says "at end of document" where the end is the place: say its line and column,
    as its other messages do."""
    if not message.endswith("(at end of document)"):
        return message
    line, column = _line_column(text, len(text))
    return message.removesuffix("(at end of document)") + \
        f"(at end of document, line {line}, column {column})"


def _line_column(text: str | bytes, index: int) -> tuple[int, int]:
    newline = "\n" if isinstance(text, str) else b"\n"
    line = text.count(newline, 0, index) + 1
    return line, index - (text.rfind(newline, 0, index) + 1) + 1


def load_lights(path: Path | str, scene: Scene) -> tuple[Light, ...]:
    """The [[lights]] of another file (a scene file, or one holding only lights), checked as
    the scene's own lights would be: for relighting `scene` with them."""
    path = Path(path)
    try:
        data = read_input(path, "lights file")
    except UnreadableFile as err:
        raise SceneError(path, "", str(err)) from None
    top = Table(path, "", parse_toml(path, data), _TOP_KEYS)
    lights = tuple(parse_light(path, f"lights[{i}]", value, scene.camera)
                   for i, value in enumerate(_array(top, "lights")))
    keyed = [("", Material())] + [(f"materials.{n}", m) for n, m in scene.materials.items()]
    check_brightness(path, lights, scene.ambient, keyed)
    return lights


def parse_scene(doc: dict[str, Any], path: Path, budget: int = DEFAULT_MEMORY_BUDGET,
                per_pixel: int = BYTES_PER_PIXEL) -> Scene:
    top = Table(path, "", doc, _TOP_KEYS)
    image = Table(path, "image", top._get("image", {}), {"width", "height"})
    width = image.integer("width", 640, 1, MAX_SIDE)
    height = image.integer("height", 480, 1, MAX_SIDE)
    check_image_size(path, width, height, budget, per_pixel)

    camera = parse_camera(Table(path, "camera", top._get("camera", _REQUIRED), _CAMERA_KEYS))

    mats_table = Table(path, "materials", top._get("materials", {}))
    materials = {name: _parse_material(Table(path, mats_table.key(name), value, _MATERIAL_KEYS))
                 for name, value in mats_table.data.items()}

    objects = tuple(_parse_object(path, f"objects[{i}]", value, materials)
                    for i, value in enumerate(_array(top, "objects")))
    lights = tuple(parse_light(path, f"lights[{i}]", value, camera)
                   for i, value in enumerate(_array(top, "lights")))
    ambient = top.color("ambient", (0.0, 0.0, 0.0))
    background = top.color("background", (0.0, 0.0, 0.0))
    if max(background) > FLOAT32_LIMIT:
        raise top.error("background", f"must be at most {_fmt(FLOAT32_LIMIT)} (float32 output),"
                                      f" got {_fmt_value(background)}")
    keyed = [("", Material())] + [(mats_table.key(n), m) for n, m in materials.items()]
    check_brightness(path, lights, ambient, keyed)
    return Scene(path=path, camera=camera, width=width, height=height, materials=materials,
                 objects=objects, lights=lights, ambient=ambient, background=background)


def check_brightness(file: Path | str, lights: Iterable[Light], ambient: Vec3,
                     materials: list[tuple[str, Material]]) -> None:
    """Refuse a scene whose brightest possible pixel would overflow float32, the type of the
    fast shader and of the EXR: an inf there becomes a NaN at the first multiplication by 0.

    The bound is the model's (lighting.md) with every cosine, window, cone and highlight at
    1 and each point light at DISTANCE_FLOOR; factors below 1 count as 1, so that no partial
    product in the shader exceeds it either. `materials` pairs each material with its key path.
    """
    from .shading import DISTANCE_FLOOR  # shading imports this module

    reflect = max([1.0] + [max(*m.diffuse, *m.specular, *m.m_a) for _, m in materials])
    terms: list[tuple[float, str]] = []
    for i, light in enumerate(lights):
        nearest = 1.0 if light.kind == "directional" else DISTANCE_FLOOR**2
        colour = max(1.0, *light.color, *light.s_s)
        terms.append((light.intensity / nearest * colour * reflect, f"lights[{i}].intensity"))
    terms.append((max(1.0, *ambient) * reflect, "ambient"))
    terms += [(max(m.emissive), f"{key}.emissive") for key, m in materials if key]
    total = sum(bound for bound, _ in terms)
    if not total <= FLOAT32_LIMIT:
        _, key = max(terms)
        raise SceneError(file, key, f"could make a pixel {total:.3g} bright, beyond the "
                                    f"{_fmt(FLOAT32_LIMIT)} that float32 images hold")


def _array(top: Table, name: str) -> list[Any]:
    value = top._get(name, [])
    if not isinstance(value, list):
        raise top.error(name, f"must be an array of tables ([[{name}]]), got {_kind(value)}")
    return value


def parse_camera(t: Table) -> Camera:
    position = t.vec3("position")
    look_at = t.vec3("look_at", (0.0, 0.0, 0.0))
    up = t.direction("up", (0.0, 1.0, 0.0))
    fov = t.number("fov", 40.0)
    if not 0 < fov < 180:
        raise t.error("fov", f"must be strictly between 0 and 180, got {_fmt(fov)}")
    forward = [a - b for a, b in zip(look_at, position, strict=True)]
    distance = math.hypot(*forward)
    if distance == 0:
        raise t.error("look_at", f"must differ from camera.position, both are "
                                 f"{_fmt_value(position)}")
    if not MIN_LENGTH <= distance <= MAX_LENGTH:  # the view direction is look_at - position
        raise t.error("look_at", f"must be from {_fmt(MIN_LENGTH)} to {_fmt(MAX_LENGTH)} away "
                                 f"from camera.position, got {_fmt(distance)}")
    f = [c / distance for c in forward]
    u = [c / math.hypot(*up) for c in up]
    cross = (u[1] * f[2] - u[2] * f[1], u[2] * f[0] - u[0] * f[2], u[0] * f[1] - u[1] * f[0])
    if math.hypot(*cross) < 1e-6:
        raise t.error("up", f"must not be parallel to the view direction (look_at - position "
                            f"= {_fmt_value(forward)}), got {_fmt_value(up)}")
    return Camera(position=position, look_at=look_at, up=up, fov=fov)


def _parse_material(t: Table) -> Material:
    return Material(diffuse=t.color("diffuse", (0.8, 0.8, 0.8)),
                    specular=t.color("specular", (0.0, 0.0, 0.0), grey=True),
                    shininess=t.number("shininess", 32.0, lo=0.0, hi=FLOAT32_LIMIT),
                    ambient=t.color("ambient", None),
                    emissive=t.color("emissive", (0.0, 0.0, 0.0)))


def _parse_object(file: Path, path: str, value: Any, materials: dict[str, Material]
                  ) -> SceneObject:
    t = Table(file, path, value)
    t.only(_OBJECT_KEYS | set(_SHAPE_KEY_OWNERS))  # typos first: `shap` is not "no shape"
    mesh, shape = t.string("mesh", None), t.string("shape", None)
    if mesh is not None and shape is not None:
        raise SceneError(file, path, "has both 'shape' and 'mesh'; an object has exactly one")
    if mesh is None and shape is None:
        raise SceneError(file, path, "has neither 'shape' nor 'mesh'; an object has exactly one")
    if shape is not None and shape not in SHAPES:
        raise t.error("shape", f"must be one of {', '.join(SHAPES)}, got {_kind(shape)}"
                               f"{_did_you_mean(shape, SHAPES)}")
    if mesh is not None and (not mesh or "\x00" in mesh):
        raise t.error("mesh", f"must name a mesh file, got {_kind(mesh)}")
    params = SHAPE_DEFAULTS.get(shape, {})
    t.only(_OBJECT_KEYS | set(params),
           {key: f"{'a mesh' if mesh else f'a {shape}'} has no {key} "
                 f"({', '.join(owners)} {'has' if len(owners) == 1 else 'have'} one)"
            for key, owners in _SHAPE_KEY_OWNERS.items()})
    material = t.string("material", None)
    if material is not None and material not in materials:
        known = ", ".join(key_name(name) for name in sorted(materials)) or "none are defined"
        raise t.error("material", f"names no material in [materials] ({known}), got "
                                  f"{_short(repr(material))}{_did_you_mean(material, materials)}")
    return SceneObject(mesh=None if mesh is None else (file.parent / mesh),
                       shape=shape, shape_params=_shape_params(t, params), material=material,
                       smooth=t.boolean("smooth", True),
                       translate=t.vec3("translate", (0.0, 0.0, 0.0)),
                       rotate=t.vec3("rotate", (0.0, 0.0, 0.0)),
                       scale=t.positive_vec3("scale", (1.0, 1.0, 1.0)), key=path)


def _shape_params(t: Table, defaults: dict[str, Any]) -> dict[str, Any]:
    params: dict[str, Any] = {}
    for name, default in defaults.items():
        if name == "subdivisions":
            params[name] = t.integer(name, default, 0, 8)
        elif name == "extents":
            params[name] = t.positive_vec3(name, default)
        else:
            params[name] = t.number(name, default, lo=0.0, lo_open=True)
    return params


def _did_you_mean(word: str, choices: Iterable[str]) -> str:
    near = difflib.get_close_matches(word, sorted(choices), n=1, cutoff=0.6)
    return f" (did you mean '{near[0]}'?)" if near else ""


def parse_light(file: Path, path: str, value: Any, camera: Camera) -> Light:
    t = Table(file, path, value)
    t.only(_LIGHT_KEY_OWNERS)  # typos first: `typ` is not "no type"
    kind = t._get("type", None)
    if kind is None:
        raise t.error("type", f"is required: one of {', '.join(LIGHT_KINDS)}")
    if kind not in LIGHT_KINDS:
        hint = _did_you_mean(kind, LIGHT_KINDS) if isinstance(kind, str) else ""
        raise t.error("type", f"must be one of {', '.join(LIGHT_KINDS)}, got {_kind(kind)}{hint}")
    t.only(_LIGHT_KEYS[kind], {key: f"a {kind} light has no {key} (only "
                                    f"{' and '.join(k for k in owners)} lights have one)"
                               for key, owners in _LIGHT_KEY_OWNERS.items()})
    common = {"color": t.color("color", (1.0, 1.0, 1.0)),
              "specular": t.color("specular", None),
              "intensity": t.number("intensity", 1.0, lo=0.0)}
    if kind == "directional":
        return Light(kind=kind, direction=t.direction("direction"), **common)
    position = t.vec3("position")
    reach = math.hypot(*(a - b for a, b in zip(position, camera.position, strict=True)))
    if not reach <= REACH_LIMIT:
        raise t.error("position", f"is {_fmt(reach)} from the camera; lights must be within "
                                  f"{_fmt(REACH_LIMIT)} of it (the shader is float32)")
    light_range = t.number("range", None, lo=0.0, lo_open=True)
    if kind == "point":
        return Light(kind=kind, position=position, range=light_range, **common)
    inner = t.between("inner_angle", 0.0, 0.0, 90.0)
    outer = t.between("outer_angle", 45.0, inner, 90.0, lo_name="inner_angle")
    return Light(kind=kind, position=position, direction=t.direction("direction"),
                 range=light_range, inner_angle=inner, outer_angle=outer, **common)
