"""Scene files: the TOML format of docs/scene-format.md, read into small frozen dataclasses.

Every rule of the format is checked here, before anything is traced or allocated. A violation
raises `SceneError` naming the file, the key path (`lights[2].outer_angle`) and what is wrong.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

Vec3 = tuple[float, float, float]

LIGHT_KINDS = ("point", "spot", "directional")
SHAPES = ("sphere", "plane", "box", "torus", "cylinder")
MAX_SIDE = 32768
DEFAULT_MEMORY_BUDGET = 8 * 2**30  # bytes; raised with --memory-budget
# What one pixel costs at the peak of a render: the hit buffer (16 B), the seven output layers
# (beauty RGBA, four RGB terms, Z, N: 80 B), the EXR writer's copy of them (80 B) and slack.
BYTES_PER_PIXEL = 192


class SceneError(ValueError):
    """Bad input: a file, the key path inside it, and what is wrong."""

    def __init__(self, file: Path | str, key: str, message: str) -> None:
        self.file, self.key, self.message = str(file), key, message
        where = f"{self.file}: {key}: " if key else f"{self.file}: "
        super().__init__(where + message)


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
                  budget: int = DEFAULT_MEMORY_BUDGET) -> Scene:
        """The scene at another image size (the command line's --width/--height)."""
        w = self.width if width is None else width
        h = self.height if height is None else height
        check_image_size(self.path, w, h, budget)
        return replace(self, width=w, height=h)


SHAPE_DEFAULTS: dict[str, dict[str, Any]] = {
    "sphere": {"radius": 1.0, "subdivisions": 5},
    "plane": {"size": 10.0},
    "box": {"extents": (1.0, 1.0, 1.0)},
    "torus": {"major_radius": 1.0, "minor_radius": 0.25},
    "cylinder": {"radius": 0.5, "height": 1.0},
}
_OBJECT_KEYS = {"mesh", "shape", "material", "smooth", "translate", "rotate", "scale"}
_LIGHT_KEYS = {
    "point": {"type", "position", "color", "specular", "intensity", "range"},
    "spot": {"type", "position", "direction", "color", "specular", "intensity", "range",
             "inner_angle", "outer_angle"},
    "directional": {"type", "direction", "color", "specular", "intensity"},
}
_REQUIRED = object()


class _Table:
    """One TOML table being read: typed getters with defaults, and a check for unknown keys."""

    def __init__(self, file: Path, path: str, value: Any, allowed: set[str]) -> None:
        self.file, self.path = file, path
        if not isinstance(value, dict):
            raise SceneError(file, path or "(top level)", f"must be a table, got {_kind(value)}")
        self.data = value
        for key in value:
            if key not in allowed:
                near = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.6)
                hint = f" (did you mean '{near[0]}'?)" if near else ""
                raise SceneError(file, self.key(key), f"unknown key{hint}")

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, message: str) -> SceneError:
        return SceneError(self.file, self.key(name), message)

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

    def integer(self, name: str, default: Any, lo: int, hi: int) -> int:
        value = self._get(name, default)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(name, f"must be an integer, got {_kind(value)}")
        if not lo <= value <= hi:
            raise self.error(name, f"must be from {lo} to {hi}, got {value}")
        return value

    def _as_vec3(self, name: str, value: Any, *, scalar: bool = False) -> Vec3:
        if scalar and isinstance(value, int | float) and not isinstance(value, bool):
            x = _finite(self, name, value)
            return (x, x, x)
        if not isinstance(value, list) or len(value) != 3:
            raise self.error(name, f"must be a list of three numbers, got {_kind(value)}")
        return tuple(_finite(self, f"{name}[{i}]", c) for i, c in enumerate(value))  # type: ignore[return-value]

    def vec3(self, name: str, default: Any = _REQUIRED, *, nonzero: bool = False) -> Vec3:
        if name not in self.data:
            return self._get(name, default)
        xyz = self._as_vec3(name, self.data[name])
        if nonzero and not any(xyz):
            raise self.error(name, "must have a non-zero length")
        return xyz

    def color(self, name: str, default: Vec3 | None, *, grey: bool = False) -> Vec3 | None:
        if name not in self.data:
            return default
        rgb = self._as_vec3(name, self.data[name], scalar=grey)
        if min(rgb) < 0:
            raise self.error(name, f"colours must be non-negative, got {list(rgb)}")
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


def _finite(table: _Table, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise table.error(name, f"must be a number, got {_kind(value)}")
    if not math.isfinite(value):
        raise table.error(name, f"must be finite, got {value}")
    return float(value)


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f"string {value!r}"
    if isinstance(value, list):
        return f"a list of {len(value)}"
    if isinstance(value, dict):
        return "a table"
    return f"{type(value).__name__} {value!r}"


def _fmt(x: float) -> str:
    return f"{x:g}"


def _fmt_value(value: Any) -> str:
    return str(value) if isinstance(value, list) else _fmt(value)


def check_image_size(file: Path | str, width: int, height: int,
                     budget: int = DEFAULT_MEMORY_BUDGET) -> None:
    """Refuse absurd sizes before any allocation: the side limit, then the memory budget."""
    for name, value in (("image.width", width), ("image.height", height)):
        if isinstance(value, bool) or not isinstance(value, int):
            raise SceneError(file, name, f"must be an integer, got {_kind(value)}")
        if not 1 <= value <= MAX_SIDE:
            raise SceneError(file, name, f"must be from 1 to {MAX_SIDE}, got {value}")
    need = width * height * BYTES_PER_PIXEL
    if need > budget:
        raise SceneError(file, "image", f"{width}x{height} needs about {need / 2**30:.1f} GiB, "
                                        f"over the memory budget of {budget / 2**30:.1f} GiB "
                                        "(raise it with --memory-budget)")


def load_scene(path: Path | str, budget: int = DEFAULT_MEMORY_BUDGET) -> Scene:
    """Read and validate a scene file. Mesh files are checked later, when they are loaded."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise SceneError(path, "", "no such file") from None
    except IsADirectoryError:
        raise SceneError(path, "", "is a directory, not a scene file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise SceneError(path, "", f"cannot be read: {err}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise SceneError(path, "", f"TOML syntax error: {err}") from None
    return parse_scene(doc, path, budget)


def parse_scene(doc: dict[str, Any], path: Path, budget: int = DEFAULT_MEMORY_BUDGET) -> Scene:
    top = _Table(path, "", doc, {"ambient", "background", "image", "camera", "materials",
                                 "objects", "lights"})
    image = _Table(path, "image", doc.get("image", {}), {"width", "height"})
    width = image.integer("width", 640, 1, MAX_SIDE)
    height = image.integer("height", 480, 1, MAX_SIDE)
    check_image_size(path, width, height, budget)

    camera = _parse_camera(_Table(path, "camera", top._get("camera", _REQUIRED),
                                  {"position", "look_at", "up", "fov"}))

    mats_table = _Table(path, "materials", doc.get("materials", {}), set(doc.get("materials", {})))
    materials = {name: _parse_material(_Table(path, f"materials.{name}", value,
                                              {"diffuse", "specular", "shininess", "ambient",
                                               "emissive"}))
                 for name, value in mats_table.data.items()}

    objects = tuple(_parse_object(path, f"objects[{i}]", value, materials)
                    for i, value in enumerate(_array(top, "objects")))
    lights = tuple(_parse_light(path, f"lights[{i}]", value)
                   for i, value in enumerate(_array(top, "lights")))
    return Scene(path=path, camera=camera, width=width, height=height, materials=materials,
                 objects=objects, lights=lights,
                 ambient=top.color("ambient", (0.0, 0.0, 0.0)),
                 background=top.color("background", (0.0, 0.0, 0.0)))


def _array(top: _Table, name: str) -> list[Any]:
    value = top._get(name, [])
    if not isinstance(value, list):
        raise top.error(name, f"must be an array of tables ([[{name}]]), got {_kind(value)}")
    return value


def _parse_camera(t: _Table) -> Camera:
    position = t.vec3("position")
    look_at = t.vec3("look_at", (0.0, 0.0, 0.0))
    up = t.vec3("up", (0.0, 1.0, 0.0), nonzero=True)
    fov = t.number("fov", 40.0)
    if not 0 < fov < 180:
        raise t.error("fov", f"must be strictly between 0 and 180, got {_fmt(fov)}")
    forward = [a - b for a, b in zip(look_at, position, strict=True)]
    if not any(forward):
        raise t.error("look_at", f"must differ from camera.position, both are {list(position)}")
    f = _normalized(forward)
    u = _normalized(list(up))
    cross = (u[1] * f[2] - u[2] * f[1], u[2] * f[0] - u[0] * f[2], u[0] * f[1] - u[1] * f[0])
    if math.sqrt(sum(c * c for c in cross)) < 1e-6:
        raise t.error("up", f"must not be parallel to the view direction {list(forward)}")
    return Camera(position=position, look_at=look_at, up=up, fov=fov)


def _normalized(v: list[float]) -> list[float]:
    n = math.sqrt(sum(c * c for c in v))
    return [c / n for c in v]


def _parse_material(t: _Table) -> Material:
    return Material(diffuse=t.color("diffuse", (0.8, 0.8, 0.8)),
                    specular=t.color("specular", (0.0, 0.0, 0.0), grey=True),
                    shininess=t.number("shininess", 32.0, lo=0.0),
                    ambient=t.color("ambient", None),
                    emissive=t.color("emissive", (0.0, 0.0, 0.0)))


def _parse_object(file: Path, path: str, value: Any, materials: dict[str, Material]
                  ) -> SceneObject:
    if not isinstance(value, dict):
        raise SceneError(file, path, f"must be a table, got {_kind(value)}")
    shape = value.get("shape")
    allowed = _OBJECT_KEYS | set(SHAPE_DEFAULTS.get(shape, {})) if isinstance(shape, str) \
        else _OBJECT_KEYS
    t = _Table(file, path, value, allowed)
    mesh, shape = t.string("mesh", None), t.string("shape", None)
    if (mesh is None) == (shape is None):
        raise t.error("shape", "an object needs exactly one of 'shape' and 'mesh'")
    if shape is not None and shape not in SHAPES:
        raise t.error("shape", f"must be one of {', '.join(SHAPES)}, got {shape!r}")
    params: dict[str, Any] = {}
    for name, default in SHAPE_DEFAULTS.get(shape, {}).items():
        if name == "subdivisions":
            params[name] = t.integer(name, default, 0, 8)
        elif name == "extents":
            params[name] = t.positive_vec3(name, default)
        else:
            params[name] = t.number(name, default, lo=0.0, lo_open=True)
    material = t.string("material", None)
    if material is not None and material not in materials:
        known = ", ".join(sorted(materials)) or "none are defined"
        raise t.error("material", f"names no material in [materials] ({known}), got {material!r}")
    return SceneObject(mesh=None if mesh is None else (file.parent / mesh),
                       shape=shape, shape_params=params, material=material,
                       smooth=t.boolean("smooth", True),
                       translate=t.vec3("translate", (0.0, 0.0, 0.0)),
                       rotate=t.vec3("rotate", (0.0, 0.0, 0.0)),
                       scale=t.positive_vec3("scale", (1.0, 1.0, 1.0)), key=path)


def _parse_light(file: Path, path: str, value: Any) -> Light:
    if not isinstance(value, dict):
        raise SceneError(file, path, f"must be a table, got {_kind(value)}")
    kind = value.get("type")
    if kind is None:
        raise SceneError(file, f"{path}.type", f"is required: one of {', '.join(LIGHT_KINDS)}")
    if kind not in LIGHT_KINDS:
        raise SceneError(file, f"{path}.type",
                         f"must be one of {', '.join(LIGHT_KINDS)}, got {_kind(kind)}")
    t = _Table(file, path, value, _LIGHT_KEYS[kind])
    common = {"color": t.color("color", (1.0, 1.0, 1.0)),
              "specular": t.color("specular", None),
              "intensity": t.number("intensity", 1.0, lo=0.0)}
    if kind == "directional":
        return Light(kind=kind, direction=t.vec3("direction", nonzero=True), **common)
    position = t.vec3("position")
    light_range = t.number("range", None, lo=0.0, lo_open=True)
    if kind == "point":
        return Light(kind=kind, position=position, range=light_range, **common)
    outer = t.number("outer_angle", 45.0, lo=0.0, hi=90.0)
    inner = t.number("inner_angle", 0.0, lo=0.0, hi=90.0)
    if inner > outer:
        raise t.error("outer_angle", f"must be between inner_angle ({_fmt(inner)}) and 90, "
                                     f"got {_fmt(outer)}")
    return Light(kind=kind, position=position, direction=t.vec3("direction", nonzero=True),
                 range=light_range, inner_angle=inner, outer_angle=outer, **common)
