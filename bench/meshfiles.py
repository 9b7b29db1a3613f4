"""Mesh files and scene files the whole-process benchmark renders, written by the benchmark
itself (nothing outside the repository is read): a bumpy torus OBJ of about 70,000 triangles
with its MTL, the size of the Stanford bunny."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from phongcast.shapes import wrapped_grid_faces


def write_torus_obj(path: Path, rings: int = 240, sides: int = 146) -> int:
    """A torus (major radius 1, minor 0.35) with bumps, as OBJ text with an MTL, rings x sides
    quads cut in two: 2 x 240 x 146 = 70,080 triangles by default, none degenerate. Returns
    the triangle count."""
    u = np.linspace(0, 2 * np.pi, rings, endpoint=False)[:, None]
    v = np.linspace(0, 2 * np.pi, sides, endpoint=False)[None, :]
    r = 0.35 * (1 + 0.08 * np.sin(9 * u) * np.sin(6 * v))
    x = (1 + r * np.cos(v)) * np.cos(u)
    y = (1 + r * np.cos(v)) * np.sin(u)
    z = r * np.sin(v) + 0 * u
    vertices = np.stack([x, z, y], axis=-1).reshape(-1, 3)
    # the other winding: the vertices above swap y and z, which mirrors the torus
    faces = wrapped_grid_faces(rings, sides)[:, ::-1] + 1  # OBJ counts from 1
    mtl = path.with_suffix(".mtl")
    mtl.write_text("newmtl clay\nKd 0.8 0.7 0.6\nKs 0.3 0.3 0.3\nNs 32\n")
    lines = [f"mtllib {mtl.name}", "usemtl clay"]
    lines += [f"v {p[0]:.6f} {p[1]:.6f} {p[2]:.6f}" for p in vertices]
    lines += [f"f {f[0]} {f[1]} {f[2]}" for f in faces]
    path.write_text("\n".join(lines) + "\n")
    return len(faces)


def write_torus_scene(folder: Path, width: int, height: int) -> Path:
    """The torus under one directional light, seen from above at an angle, filling most of
    the frame."""
    write_torus_obj(folder / "torus.obj")
    scene = folder / "torus.toml"
    scene.write_text(textwrap.dedent(f"""\
        ambient = [0.04, 0.04, 0.05]
        background = [0.1, 0.12, 0.15]

        [image]
        width = {width}
        height = {height}

        [camera]
        position = [0, 1.9, 2.2]
        look_at = [0, 0, 0]
        fov = 45

        [[objects]]
        mesh = "torus.obj"

        [[lights]]
        type = "directional"
        direction = [-1, -1, -1]
        intensity = 1.0
        """))
    return scene
