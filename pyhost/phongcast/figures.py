"""The Phong lecture's figures, rendered from shipped scenes: `phongcast figure NAME -o DIR`.

    terms      the five panels of one object: (a) diffuse, (b) specular, (c) ambient,
               (d) emissive, (e) their sum
    lobe       the specular lobe for sh = 1, 2, 64: the cos, cos^2, cos^64 plot and the spheres
    incidence  diffuse under four incident angles of the light
    lights     the three light types side by side

Each figure traces its scene once; the light variations are relit on the same hit buffer.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .choices import FIGURES as FIGURE_NAMES
from .film import atomic_path, preview_rgb8
from .model import Light
from .options import RenderOptions
from .pipeline import relight, render

SCENES = Path(__file__).parent / "scenes"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _show(ax, image: np.ndarray, title: str) -> None:
    ax.imshow(preview_rgb8(image))
    ax.set_title(title, fontsize=9)
    ax.axis("off")


def _save(fig, path: Path) -> Path:
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    _plt().close(fig)
    return path


def terms(out: Path) -> Path:
    plt = _plt()
    layers = render(SCENES / "terms.toml", RenderOptions(width=240, height=240)).layers
    panels = [("(a) diffuse\nmax(n.l,0) s_d*m_d", layers.diffuse),
              ("(b) specular\nmax(r.v,0)^sh s_s*m_s", layers.specular),
              ("(c) ambient\ns_a*m_a", layers.ambient),
              ("(d) emissive\nm_e", layers.emissive),
              ("(e) the sum", layers.beauty[..., :3])]
    fig, axes = plt.subplots(1, 5, figsize=(12, 3))
    for ax, (title, image) in zip(axes, panels, strict=True):
        _show(ax, image, title)
    fig.tight_layout()
    return _save(fig, out / "lecture-terms.png")


def lobe(out: Path) -> Path:
    plt = _plt()
    layers = render(SCENES / "figures" / "lobe.toml").layers
    fig = plt.figure(figsize=(9, 5.4))
    rho = np.linspace(-math.pi / 2, math.pi / 2, 721)
    for i, sh in enumerate((1, 2, 64)):
        ax = fig.add_subplot(2, 3, i + 1, projection="polar")
        ax.plot(rho, np.cos(rho) ** sh, color="C3")
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        ax.set_theta_zero_location("N")
        ax.set_yticklabels([])
        ax.set_title(f"cos^{sh} rho" if sh > 1 else "cos rho", fontsize=10)
    ax = fig.add_subplot(2, 1, 2)
    _show(ax, layers.specular, "specular term, sh = 1, 2, 64: (r.v)^sh")
    fig.tight_layout()
    return _save(fig, out / "lecture-lobe.png")


def incidence(out: Path) -> Path:
    plt = _plt()
    first = render(SCENES / "figures" / "incidence.toml")
    fig, axes = plt.subplots(1, 4, figsize=(10, 3))
    for ax, degrees in zip(axes, (0, 30, 60, 85), strict=True):
        theta = math.radians(degrees)
        light = Light(kind="directional", direction=(0.0, -math.cos(theta), -math.sin(theta)))
        layers = relight(first, (light,)).layers
        _show(ax, layers.diffuse, f"theta = {degrees} deg\nmax(n.l, 0) = {math.cos(theta):.2f}")
    fig.tight_layout()
    return _save(fig, out / "lecture-incidence.png")


def light_types(out: Path) -> Path:
    plt = _plt()
    first = render(SCENES / "figures" / "light-types.toml")
    fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
    for ax, light in zip(axes, first.scene.lights, strict=True):  # each light alone
        _show(ax, relight(first, (light,)).layers.beauty[..., :3], f"{light.kind} light")
    fig.tight_layout()
    return _save(fig, out / "lecture-lights.png")


FIGURES: dict[str, Callable[[Path], Path]] = dict(zip(
    FIGURE_NAMES, (terms, lobe, incidence, light_types), strict=True))


def make_figures(names: list[str], out: Path) -> list[Path]:
    """Render the named figures (or all of them, for "all") into `out`."""
    chosen = list(FIGURES) if "all" in names else names
    return [FIGURES[name](out) for name in chosen]
