"""The primitive shapes of the scene format, built with exact vertex normals.

Each shape is centred at the origin with +y up (the plane's normal, the axis of the cylinder and
the torus). Hard edges (box, cylinder caps) get vertices of their own, so that smooth shading
interpolates only across surfaces that are really smooth.
"""

from __future__ import annotations

import numpy as np

from .triangles import TriangleMesh


def sphere(radius: float, subdivisions: int) -> TriangleMesh:
    import trimesh  # here: a scene without spheres does not pay its import (0.1 s)

    ico = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    unit = np.asarray(ico.vertices, dtype=np.float64)
    unit /= np.linalg.norm(unit, axis=1, keepdims=True)
    return TriangleMesh(unit * radius, unit.copy(), np.asarray(ico.faces, dtype=np.int64))


def plane(size: float) -> TriangleMesh:
    h = size / 2
    positions = np.array([[-h, 0, -h], [-h, 0, h], [h, 0, h], [h, 0, -h]], dtype=np.float64)
    normals = np.tile([0.0, 1.0, 0.0], (4, 1))
    return TriangleMesh(positions, normals, np.array([[0, 1, 2], [0, 2, 3]], dtype=np.int64))


def box(extents: tuple[float, float, float]) -> TriangleMesh:
    half = np.asarray(extents, dtype=np.float64) / 2
    positions, normals, faces = [], [], []
    for axis in range(3):
        for sign in (-1.0, 1.0):
            n = np.zeros(3)
            n[axis] = sign
            # two axes spanning the face, ordered so that (a x b) = n: counter-clockwise
            a = np.roll(np.eye(3)[axis], 1)
            b = np.cross(n, a)
            base = len(positions)
            for s, t in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
                positions.append((n + s * a + t * b) * half)
                normals.append(n)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return TriangleMesh(np.array(positions), np.array(normals), np.array(faces, dtype=np.int64))


def cylinder(radius: float, height: float, sections: int = 64) -> TriangleMesh:
    phi = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    ring = np.stack([np.cos(phi), np.zeros_like(phi), -np.sin(phi)], axis=1)
    y = np.array([0.0, height / 2, 0.0])
    k = np.arange(sections)
    k1 = (k + 1) % sections
    # side: two rings with radial normals
    side_pos = np.concatenate([ring * radius - y, ring * radius + y])
    side_n = np.concatenate([ring, ring])
    side_f = np.concatenate([np.stack([k, k1, sections + k1], 1),
                             np.stack([k, sections + k1, sections + k], 1)])
    # caps: a centre and a ring each, flat normals
    top_c = 2 * sections
    top_pos = np.concatenate([[y], ring * radius + y])
    top_f = np.stack([np.full(sections, top_c), top_c + 1 + k, top_c + 1 + k1], 1)
    bot_c = top_c + 1 + sections
    bot_pos = np.concatenate([[-y], ring * radius - y])
    bot_f = np.stack([np.full(sections, bot_c), bot_c + 1 + k1, bot_c + 1 + k], 1)
    up = np.tile([0.0, 1.0, 0.0], (sections + 1, 1))
    return TriangleMesh(np.concatenate([side_pos, top_pos, bot_pos]),
                        np.concatenate([side_n, up, -up]),
                        np.concatenate([side_f, top_f, bot_f]).astype(np.int64))


def torus(major_radius: float, minor_radius: float, sections: int = 64) -> TriangleMesh:
    major = np.linspace(0.0, 2 * np.pi, sections, endpoint=False)
    minor = np.linspace(0.0, 2 * np.pi, sections // 2, endpoint=False)
    a, b = np.meshgrid(major, minor, indexing="ij")
    radial = np.stack([np.cos(a), np.zeros_like(a), -np.sin(a)], axis=-1)
    normals = radial * np.cos(b)[..., None] + np.array([0.0, 1.0, 0.0]) * np.sin(b)[..., None]
    positions = radial * major_radius + normals * minor_radius
    return TriangleMesh(positions.reshape(-1, 3), normals.reshape(-1, 3),
                        wrapped_grid_faces(*a.shape))


def wrapped_grid_faces(rows: int, columns: int) -> np.ndarray:
    """The triangles of a rows x columns grid of vertices (row-major) closed in both
    directions, as a torus is: each quad (i, j), (i+1, j), (i+1, j+1), (i, j+1) cut in two,
    (R C, 2) quads' first triangles, then their second ones."""
    i, j = np.meshgrid(np.arange(rows), np.arange(columns), indexing="ij")
    v00 = i * columns + j
    v10 = ((i + 1) % rows) * columns + j
    v11 = ((i + 1) % rows) * columns + (j + 1) % columns
    v01 = i * columns + (j + 1) % columns
    return np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3),
                           np.stack([v00, v11, v01], -1).reshape(-1, 3)]).astype(np.int64)


def shape_triangles(name: str, params: dict) -> int:
    """The triangles build_shape makes, counted before it does: an icosphere's 20 faces are
    each split in four per subdivision."""
    counts = {"sphere": lambda: 20 * 4 ** params["subdivisions"], "plane": lambda: 2,
              "box": lambda: 12, "cylinder": lambda: 4 * 64, "torus": lambda: 64 * 32 * 2}
    return counts[name]()


def build_shape(name: str, params: dict) -> TriangleMesh:
    builders = {"sphere": sphere, "plane": plane, "box": box, "cylinder": cylinder,
                "torus": torus}
    return builders[name](**params)
