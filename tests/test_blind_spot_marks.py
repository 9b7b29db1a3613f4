"""The host's blind-spot marks (phongcast.blind_spot) against the kernel's own float32 test:
a block whose triangles are unmarked runs the copy of the code without the test, so a lane
the kernel's test would send to float64 must sit on a marked triangle. Rendering the same hits
with every triangle marked for every light (every block on the tested copy, the test run
everywhere) must then give the same bits as the marks the host computed; it differs exactly
where an unmarked lane would have fired, or where the two copies of the block's code disagree
on a lane the test leaves alone."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from conftest import trace_scene
from phongcast import Light, opencl
from phongcast.blind_spot import BITS, LARGE_BIT, BlindSpot, blind_spot_faces
from phongcast.layers import Layers
from test_auto_precision import LIGHTS, scene

LAYERS = ("beauty", *Layers.TERMS, "normal")


def every_triangle_marked(inputs, large: bool, marks) -> BlindSpot:
    """Every triangle marked for every light; the large triangles as `marks` (the host's
    blind_spot_faces) marks them."""
    rows = tuple(range(len(inputs.lights.rows)))
    word = np.bitwise_or.reduce([np.uint32(1 << (i % BITS)) for i in rows], initial=0)
    computed = marks(inputs, large)
    faces = (computed.faces & np.uint32(LARGE_BIT)) | word
    faces[0] = 0  # a miss
    return BlindSpot(rows, faces, computed.large)


def scenes():
    """A sphere on a plane of two triangles (test_auto_precision's): under its three lights,
    with a point light in the plane and 1e-6 above it, which the test catches on the plane,
    and with directional lights grazing the plane (1e-5 rad above its horizon) and at 0.13
    rad, beside the band where the test fires (n.l = 0.1296 against 0.111 x 1.01); the
    sphere's triangles far from the lights' terminators unmarked in each."""
    def in_plane(height):
        return Light(kind="point", position=(2.0, -1.0 + height, 1.0), intensity=2.0)

    def sun(angle):
        return Light(kind="directional", direction=(-0.6, -np.sin(angle), -0.8 * np.cos(angle)),
                     intensity=1.5)
    return {"three lights": scene((1.0, 20.0), LIGHTS),
            "a light in the plane": scene((1.0, 20.0), (in_plane(0.0), LIGHTS[1])),
            "a light 1e-6 above it": scene((1.0, 20.0), (in_plane(1e-6), LIGHTS[2])),
            "a sun grazing the plane": scene((1.0, 20.0), (sun(1e-5), LIGHTS[0])),
            "a sun beside the band": scene((1.0, 20.0), (sun(0.13),))}


@pytest.mark.parametrize("name", list(scenes()))
@pytest.mark.parametrize("precision", ["fast", "auto"])
def test_every_triangle_marked_gives_the_same_bits(name, precision, monkeypatch):
    traced = trace_scene(scenes()[name])
    marks = blind_spot_faces(traced.inputs)
    assert 0 < np.count_nonzero(marks.faces) < len(marks.faces) - 1, "marks some, not all"
    computed = traced.shade("opencl", precision)
    real = blind_spot_faces  # every_triangle_marked's, not the patched one
    monkeypatch.setattr(opencl, "blind_spot_faces",
                        lambda inputs, large=False, band=False:
                        every_triangle_marked(inputs, large, real))
    traced.inputs = copy.copy(traced.inputs)  # a new binding: the marks are taken again
    everywhere = traced.shade("opencl", precision)
    for layer in LAYERS:
        a, b = getattr(computed, layer), getattr(everywhere, layer)
        differ = np.count_nonzero(a.view(np.uint32) != b.view(np.uint32))
        assert differ == 0, f"{name}, {precision}, {layer}: {differ} values differ"
