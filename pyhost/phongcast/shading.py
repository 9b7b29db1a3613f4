"""What both shaders read besides the hit buffer: lights and materials packed into tables.

The tables are float64 and camera-relative; the OpenCL shader casts them to its precision, the
reference reads them as they are. Their layouts are defined here only: the kernels get them as
build options (layout_defines).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .buffers import aligned_full
from .geometry import SceneGeometry
from .scene import Light, Material, Scene

# One row per light, directional lights first, then point, then spot.
LIGHT_FIELDS = 16
L_POSITION, L_DIRECTION, L_COLOR, L_SPECULAR = 0, 3, 6, 9  # xyz or RGB each
L_INTENSITY, L_INV_RANGE, L_COS_OUTER, L_INV_CONE_WIDTH = 12, 13, 14, 15

# One row per material. M_HIGHLIGHT_CUTOFF is the OpenCL shader's own (opencl.py): the
# reference leaves it 0.
MATERIAL_FIELDS = 16
M_DIFFUSE, M_SPECULAR, M_AMBIENT, M_EMISSIVE, M_SHININESS = 0, 3, 6, 9, 12
M_HIGHLIGHT_CUTOFF = 13

DISTANCE_FLOOR = 1e-4  # d = max(|L|, 1e-4): no division by zero at a point light
CONE_WIDTH_FLOOR = 1e-4  # max(cos(inner) - cos(outer), 1e-4): inner = outer stays finite
KIND_ORDER = ("directional", "point", "spot")


def layout_defines() -> list[str]:
    """The table layouts and the distance floor as OpenCL build options (-DNAME=value)."""
    names = ("LIGHT_FIELDS", "L_POSITION", "L_DIRECTION", "L_COLOR", "L_SPECULAR",
             "L_INTENSITY", "L_INV_RANGE", "L_COS_OUTER", "L_INV_CONE_WIDTH", "MATERIAL_FIELDS",
             "M_DIFFUSE", "M_SPECULAR", "M_AMBIENT", "M_EMISSIVE", "M_SHININESS",
             "M_HIGHLIGHT_CUTOFF", "DISTANCE_FLOOR")
    return [f"-D{name}={globals()[name]!r}" for name in names]


@dataclass(frozen=True)
class LightTable:
    """The lights as rows of LIGHT_FIELDS float64, grouped by kind in KIND_ORDER."""

    rows: np.ndarray  # (L, LIGHT_FIELDS) float64
    directional: int
    point: int
    spot: int


@dataclass(frozen=True)
class ShadingInputs:
    geometry: SceneGeometry
    lights: LightTable
    materials: np.ndarray  # (M, MATERIAL_FIELDS) float64
    ambient: np.ndarray  # s_a, (3,) float64
    background: np.ndarray  # (3,) float64


def light_row(light: Light, eye: np.ndarray) -> np.ndarray:
    row = np.zeros(LIGHT_FIELDS)
    if light.position is not None:
        row[L_POSITION:L_POSITION + 3] = np.asarray(light.position) - eye
    if light.direction is not None:
        d = np.asarray(light.direction, dtype=np.float64)
        row[L_DIRECTION:L_DIRECTION + 3] = d / np.linalg.norm(d)
    row[L_COLOR:L_COLOR + 3] = light.color
    row[L_SPECULAR:L_SPECULAR + 3] = light.s_s
    row[L_INTENSITY] = light.intensity
    row[L_INV_RANGE] = 0.0 if light.range is None else 1.0 / light.range  # 0: no window
    cos_outer = math.cos(math.radians(light.outer_angle))
    cos_inner = math.cos(math.radians(light.inner_angle))
    row[L_COS_OUTER] = cos_outer
    row[L_INV_CONE_WIDTH] = 1.0 / max(cos_inner - cos_outer, CONE_WIDTH_FLOOR)
    return row


def pack_lights(lights: tuple[Light, ...] | list[Light], eye: np.ndarray) -> LightTable:
    ordered = sorted(lights, key=lambda light: KIND_ORDER.index(light.kind))
    rows = np.array([light_row(light, eye) for light in ordered]).reshape(-1, LIGHT_FIELDS)
    count = {kind: sum(light.kind == kind for light in lights) for kind in KIND_ORDER}
    return LightTable(rows, count["directional"], count["point"], count["spot"])


def pack_materials(materials: tuple[Material, ...]) -> np.ndarray:
    table = np.zeros((len(materials), MATERIAL_FIELDS))
    for row, m in zip(table, materials, strict=True):
        row[M_DIFFUSE:M_DIFFUSE + 3] = m.diffuse
        row[M_SPECULAR:M_SPECULAR + 3] = m.specular
        row[M_AMBIENT:M_AMBIENT + 3] = m.m_a
        row[M_EMISSIVE:M_EMISSIVE + 3] = m.emissive
        row[M_SHININESS] = m.shininess
    return table


def shading_inputs(scene: Scene, geometry: SceneGeometry,
                   lights: tuple[Light, ...] | None = None) -> ShadingInputs:
    """Everything but the hits; `lights` replaces the scene's own (relighting)."""
    eye = np.asarray(geometry.eye)
    return ShadingInputs(geometry=geometry,
                         lights=pack_lights(scene.lights if lights is None else lights, eye),
                         materials=pack_materials(geometry.materials),
                         ambient=np.asarray(scene.ambient, dtype=np.float64),
                         background=np.asarray(scene.background, dtype=np.float64))


class _PixelView:
    """A layer as (H, W, C) (depth: (H, W)): a view of its planes, no copy."""

    def __set_name__(self, owner: type, name: str) -> None:
        self.name = name

    def __get__(self, layers: Layers, owner: type) -> np.ndarray:
        if self.name not in layers.planes:
            raise AttributeError(f"these layers have no {self.name!r} (rendered with "
                                 f"layers={layers.names})")
        planes = layers.planes[self.name]
        return planes[0] if self.name == "depth" else np.moveaxis(planes, 0, -1)


@dataclass
class Layers:
    """A shaded image: the beauty and, unless fewer were asked for, its four terms, depth and
    normal.

    beauty = emissive + ambient + diffuse + specular where a ray hit, the background (alpha 0)
    where it missed. depth is the ray distance (+inf on a miss), normal the shading normal.
    The beauty is always there; the other layers only when asked for (`names`): a render
    that needs the beauty alone writes a fifth of the bytes.

    Each layer is stored planar, `planes[name]` of shape (C, H, W): one contiguous plane per
    channel, as the kernel writes it and as the EXR stores it. The attributes `beauty`,
    `diffuse`, ... are (H, W, C) views of the planes, for pixel-major indexing.
    """

    planes: dict[str, np.ndarray]

    CHANNELS: ClassVar[dict[str, int]] = {"beauty": 4, "diffuse": 3, "specular": 3,
                                          "ambient": 3, "emissive": 3, "depth": 1, "normal": 3}
    TERMS: ClassVar[tuple[str, ...]] = ("diffuse", "specular", "ambient", "emissive")
    ALL: ClassVar[tuple[str, ...]] = tuple(CHANNELS)

    beauty = _PixelView()
    diffuse = _PixelView()
    specular = _PixelView()
    ambient = _PixelView()
    emissive = _PixelView()
    depth = _PixelView()
    normal = _PixelView()

    @staticmethod
    def select(names: tuple[str, ...] | list[str]) -> tuple[str, ...]:
        """The layers to make for `names`: the beauty and the named ones, in CHANNELS order."""
        if isinstance(names, str):  # "beauty" would be read as its letters
            raise TypeError(f"layers must be a sequence of names, such as ({names!r},), "
                            f"not the string {names!r}")
        unknown = sorted(set(names) - set(Layers.CHANNELS))
        if unknown:
            raise ValueError(f"unknown layer {unknown[0]!r}; the layers are "
                             f"{', '.join(Layers.CHANNELS)}")
        return tuple(name for name in Layers.CHANNELS if name == "beauty" or name in names)

    @staticmethod
    def floats(names: tuple[str, ...]) -> int:
        """The float planes (channels) of the layers made for `names`, the beauty's included."""
        return sum(Layers.CHANNELS[name] for name in Layers.select(names))

    @classmethod
    def empty(cls, width: int, height: int, dtype: type = np.float32,
              names: tuple[str, ...] = ALL) -> Layers:
        return cls({name: np.empty((cls.CHANNELS[name], height, width), dtype)
                    for name in cls.select(names)})

    @classmethod
    def touched(cls, width: int, height: int, names: tuple[str, ...] = ALL) -> Layers:
        """float32 layers for the OpenCL kernel to write: aligned (buffers.py), and their
        pages written here, on one thread: faulted in later by the kernel's threads, the same
        pages took 5x as long (1 s instead of 0.2 for a 3840x2160 image, measured on PoCL)."""
        return cls({name: aligned_full((cls.CHANNELS[name], height, width), 0.0, np.float32)
                    for name in cls.select(names)})

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self.planes)

    def flat(self, name: str) -> np.ndarray:
        """The planes of one layer as (C, H*W), a view."""
        planes = self.planes[name]
        return planes.reshape(len(planes), -1)
