"""Precision `auto` (docs/lighting.md): float32 where its bound holds the 1e-5 contract, float64
in the specular path of materials above WIDE_SHININESS and in the light geometry of fast
mode's blind spot. Every pixel of every layer within 1e-5 of the float64 reference, on
adversarial scenes (lights at and near surfaces, shininess about the threshold and up to
10,000) and on random ones (hypothesis); the program is the float32 one where nothing needs
float64."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import trace_scene
from phongcast import Camera, Light, Material, Scene, SceneObject
from phongcast.accuracy import (
    ACCURATE_TOLERANCE,
    WIDE_SHININESS,
    contract_error,
    contract_floor,
    fast_tolerance,
    tolerance,
)
from phongcast.layers import Layers
from phongcast.opencl import KernelConfig

LAYERS = ("beauty", *Layers.TERMS, "normal")


def test_the_threshold_is_where_the_fast_bound_reaches_the_contract():
    """tol_fast(sh) = u (64 + 16 sh) = 1e-5 at sh = WIDE_SHININESS = 6.486..."""
    assert fast_tolerance(WIDE_SHININESS) == pytest.approx(ACCURATE_TOLERANCE, rel=1e-12)
    assert 6.48 < WIDE_SHININESS < 6.49


def scene(shininess: tuple[float, float], lights: tuple[Light, ...], size: int = 40,
          eye: tuple[float, float, float] = (0.4, 2.0, 4.0)) -> Scene:
    """A sphere on a plane (y = -1), each with its own shininess."""
    materials = {"a": Material(diffuse=(0.7, 0.4, 0.2), specular=(0.6, 0.6, 0.6),
                               shininess=shininess[0]),
                 "b": Material(diffuse=(0.3, 0.5, 0.6), specular=(0.4, 0.4, 0.4),
                               shininess=shininess[1])}
    objects = (SceneObject(shape="sphere", shape_params={"radius": 1.0, "subdivisions": 4},
                           material="a"),
               SceneObject(shape="plane", shape_params={"size": 12.0}, material="b",
                           translate=(0.0, -1.0, 0.0)))
    return Scene(path=Path("auto.toml"), width=size, height=size,
                 camera=Camera(position=eye, look_at=(0.0, -0.3, 0.0), fov=60.0),
                 materials=materials, objects=objects, lights=lights, ambient=(0.02,) * 3)


def check_auto(traced) -> None:
    ref = traced.shade("numpy")
    got = traced.shade("opencl", "auto")
    floor = contract_floor(traced.inputs)
    for name in LAYERS:
        err = contract_error(getattr(got, name), getattr(ref, name), floor)
        assert err <= ACCURATE_TOLERANCE, f"auto {name}: error {err:.3g} > 1e-5"


LIGHTS = (Light(kind="point", position=(1.5, 2.0, 2.0), intensity=6.0),
          Light(kind="directional", direction=(-0.3, -1.0, -0.4), intensity=0.5),
          Light(kind="spot", position=(-1.5, 2.5, 1.0), direction=(1.5, -3.5, -1.0),
                inner_angle=10.0, outer_angle=30.0, intensity=9.0))


@pytest.mark.parametrize("shininess", [(1.0, 6.4), (6.6, 1.0), (32.0, 32.0), (1000.0, 0.0),
                                       (10000.0, 5.0)])
def test_auto_holds_the_contract_about_the_threshold(shininess):
    """Shininess below, just above and far above WIDE_SHININESS, mixed in one image: the
    float32 material beside the float64 one, blocks on their border included."""
    check_auto(trace_scene(scene(shininess, LIGHTS)))


@pytest.mark.parametrize("height", [1e-7, 1e-6, 1e-4, 0.0])
def test_auto_with_a_light_at_the_surface(height):
    """A point light just above the plane (y = -1) and one on the sphere's surface, scaled
    out by the same height: fast mode's former blind spot, in both materials' paths."""
    on_sphere = np.array([0.3, 0.5, 0.8]) / np.linalg.norm([0.3, 0.5, 0.8]) * (1 + height)
    lights = (Light(kind="point", position=(0.6, -1.0 + height, 0.9), intensity=2.0),
              Light(kind="point", position=tuple(on_sphere), intensity=1.0))
    for shininess in ((5.0, 3.0), (40.0, 200.0)):
        check_auto(trace_scene(scene(shininess, lights)))


@pytest.mark.parametrize(("inner", "outer"), [(0.0, 5.0), (30.0, 30.5), (20.0, 20.0)])
def test_narrow_spot_cones(inner, outer):
    """A narrow penumbra divides float32's rounding of cd and cos(outer) by its width (1/width
    up to 1e4 at the width floor): those cones are float64 in their penumbra, in both float32
    kernels. Auto within 1e-5, fast within its own bound."""
    lights = (Light(kind="spot", position=(0.2, 1.5, 0.6), direction=(-0.1, -1.0, -0.3),
                    inner_angle=inner, outer_angle=outer, intensity=3.0),)
    traced = trace_scene(scene((1.0, 20.0), lights))
    assert KernelConfig.for_inputs(traced.inputs, "fast").narrow_cone  # PC_NARROW_CONE
    check_auto(traced)
    ref, fast = traced.shade("numpy"), traced.shade("opencl", "fast")
    tol, floor = tolerance("fast", traced.inputs), contract_floor(traced.inputs)
    for name in LAYERS:
        err = contract_error(getattr(fast, name), getattr(ref, name), floor)
        assert err <= tol, f"fast {name}: error {err:.3g} > {tol:.3g}"


def test_the_program_follows_the_scene():
    """The float64 parts are compiled in only where the scene asks: no specular path at
    shininess up to the threshold, no blind-spot test where no light can need it (a
    directional light over the plane alone), no narrow-cone path without a spot narrower than
    1 / NARROW_CONE, and neither in fast (specular) or accurate (none of them)."""
    def config(shininess, lights, precision="auto", objects=None):
        built = scene(shininess, lights, size=4)
        if objects is not None:
            built = replace(built, objects=built.objects[objects:])
        return KernelConfig.for_inputs(trace_scene(built).inputs, precision)
    directional = (LIGHTS[1],)
    assert not config((6.4, 1.0), directional).wide_specular
    assert config((6.6, 1.0), directional).wide_specular
    assert config((6.6, 1.0), directional).blind_rows == (0,)  # the sphere's terminator
    assert not config((6.6, 1.0), directional, objects=1).blind_spot  # the plane alone
    assert config((1.0, 1.0), LIGHTS).blind_spot
    assert config((1.0, 1.0), LIGHTS, "fast").blind_spot
    assert not config((100.0, 1.0), LIGHTS, "fast").wide_specular
    assert not config((1.0, 1.0), LIGHTS, "fast").narrow_cone  # its spot: 1 / width about 8
    narrow = (Light(kind="spot", position=(0.2, 1.5, 0.6), direction=(-0.1, -1.0, -0.3),
                    inner_angle=4.9, outer_angle=5.0),)
    assert config((1.0, 1.0), narrow, "fast").narrow_cone
    accurate = config((100.0, 1.0), LIGHTS, "accurate")
    assert not (accurate.blind_spot or accurate.narrow_cone or accurate.wide_specular)


def test_auto_is_fast_where_float32_holds():
    """At shininess up to the threshold auto is the fast program itself, but for its large
    triangles (auto rebuilds p from its float64 blend there) and n.l's band near point and
    spot lights' terminators, which auto tests and fast does not: a sphere under a
    directional light (neither applies) gives the same pixels bit for bit; the sphere on
    its plane (large) under point and spot lights too (the band) differs, within 1e-5."""
    plain = scene((6.0, 2.0), LIGHTS)
    alone = trace_scene(replace(plain, objects=plain.objects[:1], lights=(LIGHTS[1],)))
    assert not KernelConfig.for_inputs(alone.inputs, "auto").large_triangles
    assert not KernelConfig.for_inputs(alone.inputs, "auto").positional_band
    auto, fast = alone.shade("opencl", "auto"), alone.shade("opencl", "fast")
    assert (alone.hits.prim >= 0).mean() > 0.1  # the sphere: an eighth of the image
    for name in LAYERS:
        np.testing.assert_array_equal(getattr(auto, name), getattr(fast, name), err_msg=name)
    traced = trace_scene(plain)
    config = KernelConfig.for_inputs(traced.inputs, "auto")
    assert config.large_triangles and config.positional_band
    assert not KernelConfig.for_inputs(traced.inputs, "fast").positional_band
    check_auto(traced)


unit = st.floats(0, 1)
rgb = st.tuples(unit, unit, unit)
coord = st.floats(-4, 4)


@st.composite
def random_lights(draw) -> Light:
    kind = draw(st.sampled_from(["point", "spot", "directional", "near"]))
    common = {"color": draw(rgb), "intensity": draw(st.floats(0.01, 20))}
    if kind == "directional":
        d = draw(st.tuples(coord, st.floats(-4, -0.1), coord))
        return Light(kind=kind, direction=d, **common)
    if kind == "near":  # a point light at or just above the plane y = -1
        height = draw(st.sampled_from([0.0, 1e-7, 1e-5, 1e-3]))
        return Light(kind="point", position=(draw(coord), -1.0 + height, draw(coord)),
                     **common)
    position = (draw(coord), draw(st.floats(-0.5, 4)), draw(coord))
    if kind == "spot":
        outer = draw(st.floats(5, 90))
        return Light(kind=kind, position=position, direction=(0.0, -1.0, 0.0),
                     outer_angle=outer, inner_angle=draw(st.floats(0, outer)), **common)
    return Light(kind=kind, position=position, **common)


shininess = st.one_of(st.sampled_from([0.0, 1.0, 6.0, 6.5, 7.0, 32.0]),
                      st.floats(0, 1e4))


@settings(max_examples=25, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(sh_a=shininess, sh_b=shininess, lights=st.lists(random_lights(), min_size=1,
                                                       max_size=3),
       eye=st.tuples(st.floats(-3, 3), st.floats(0.5, 4), st.floats(2.5, 6)))
def test_auto_on_random_scenes(sh_a, sh_b, lights, eye):
    check_auto(trace_scene(scene((sh_a, sh_b), tuple(lights), size=24, eye=eye)))
