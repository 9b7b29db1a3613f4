"""Camera rays: a pinhole at the origin of the camera-relative frame, one ray per pixel centre."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .scene import Camera


@dataclass(frozen=True)
class CameraFrame:
    """The camera's orthonormal basis and image plane; the eye is the origin."""

    right: np.ndarray  # (3,) float64
    up: np.ndarray
    forward: np.ndarray
    tan_half_fov: float  # vertical
    width: int
    height: int

    @classmethod
    def from_camera(cls, camera: Camera, width: int, height: int) -> CameraFrame:
        forward = np.subtract(camera.look_at, camera.position, dtype=np.float64)
        forward /= np.linalg.norm(forward)
        right = np.cross(forward, camera.up)
        right /= np.linalg.norm(right)
        return cls(right=right, up=np.cross(right, forward), forward=forward,
                   tan_half_fov=math.tan(math.radians(camera.fov) / 2),
                   width=width, height=height)

    def directions(self, row0: int, row1: int) -> np.ndarray:
        """Unit directions through the centres of pixels in rows [row0, row1), row-major,
        top row first: (n, 3) float32."""
        h = self.tan_half_fov
        x = (2 * (np.arange(self.width) + 0.5) / self.width - 1) * h * self.width / self.height
        y = (1 - 2 * (np.arange(row0, row1) + 0.5) / self.height) * h
        d = (self.forward + x[None, :, None] * self.right + y[:, None, None] * self.up)
        d /= np.linalg.norm(d, axis=2, keepdims=True)
        return d.reshape(-1, 3).astype(np.float32)
