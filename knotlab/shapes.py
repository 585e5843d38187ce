"""The fairing paper's test shapes (its Figures 2, 6 and 7), cubic with default knots.

Curves: ``"wave"`` (planar, 9 points), ``"helix"`` (3-D, 16 points, 2.5 turns), ``"gauss"``
(a planar bell, 7 points), ``"circle"`` (a planar loop of 10 points overlapping by 36 degrees).
Patches: ``"gauss"`` (7x7 bump), ``"rugby"`` (7x5, a rugby ball with a seam), ``"terrain"`` (7x7
hills), ``"cloth"`` (7x7, a table-cloth hanging over a square table), ``"question-mark"``
(7x4: a question-mark profile swept along a straight line, flat in the v direction).

The control points are "randomized as if placed by a human modeller": the ideal positions plus
a small normal jitter (a few percent of the net spacing) from ``rng``. ``rng=None`` uses a
fixed seed, so the default shapes are always the same.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .geometry.nurbs import NurbsCurve, NurbsSurface

__all__ = ["CURVES", "SURFACES", "curve", "named", "surface"]

CURVES: tuple[str, ...] = ("wave", "helix", "gauss", "circle")
SURFACES: tuple[str, ...] = ("gauss", "rugby", "terrain", "cloth", "question-mark")

_DEFAULT_SEED = 2004  # the paper's year: the default shapes are fixed


def _rng(rng: Any) -> np.random.Generator:
    return np.random.default_rng(_DEFAULT_SEED if rng is None else rng)


def curve(name: str, rng: Any = None) -> NurbsCurve:
    """One of the paper's test curves (:data:`CURVES`).

    Parameters
    ----------
    name : str
    rng : numpy.random.Generator, int or None
        Jitter of the control points; ``None`` is a fixed seed.

    Returns
    -------
    NurbsCurve
        Cubic, default knots, unit weights.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the valid ones).
    """
    if name not in CURVES:
        raise ValueError(f"unknown curve {name!r}; valid curves: {', '.join(CURVES)}")
    g = _rng(rng)
    if name == "wave":
        x = np.arange(9.0)
        y = np.where(np.arange(9) % 2 == 0, -1.0, 1.0)
        y[0] = y[-1] = 0.0
        p = np.column_stack([x, 0.6 * y])
        p += g.normal(0.0, 0.06, p.shape)
    elif name == "helix":
        a = np.arange(16) * (np.pi / 3)  # 60 degrees per point: two and a half turns
        p = np.column_stack([np.cos(a), np.sin(a), 0.15 * np.arange(16)])
        p += g.normal(0.0, 0.04, p.shape)
    elif name == "gauss":
        x = np.linspace(-3.0, 3.0, 7)
        p = np.column_stack([x, 3.5 * np.exp(-0.5 * (x / 0.75) ** 2)])
        p += g.normal(0.0, 0.06, p.shape)
    else:  # circle
        a = np.arange(10) * (1.1 * 2 * np.pi / 9)  # a loop overlapping itself by 36 degrees
        p = np.column_stack([np.cos(a), np.sin(a)])
        p += g.normal(0.0, 0.03, p.shape)
    return NurbsCurve(p)


def surface(name: str, rng: Any = None) -> NurbsSurface:
    """One of the paper's test patches (:data:`SURFACES`).

    Parameters
    ----------
    name : str
    rng : numpy.random.Generator, int or None
        Jitter of the control points; ``None`` is a fixed seed.

    Returns
    -------
    NurbsSurface
        Bicubic, default knots, unit weights, 3-D.

    Raises
    ------
    ValueError
        For an unknown name (the message lists the valid ones).
    """
    if name not in SURFACES:
        raise ValueError(f"unknown surface {name!r}; valid surfaces: {', '.join(SURFACES)}")
    g = _rng(rng)
    if name == "gauss":
        x = np.linspace(-3.0, 3.0, 7)
        X, Y = np.meshgrid(x, x, indexing="ij")
        p = np.stack([X, Y, 4.0 * np.exp(-0.5 * (X**2 + Y**2))], axis=-1)
        p += g.normal(0.0, 0.06, p.shape)
    elif name == "rugby":
        th = np.linspace(0.0, np.pi, 7)  # along the ball's axis
        ph = np.linspace(0.0, 2 * np.pi, 5)  # all the way round (a seam at phi = 0)
        T, F = np.meshgrid(th, ph, indexing="ij")
        p = np.stack([-3.0 * np.cos(T), 1.6 * np.sin(T) * np.cos(F),
                      1.6 * np.sin(T) * np.sin(F)], axis=-1)
        p += g.normal(0.0, 0.05, p.shape)
    elif name == "terrain":
        x = np.linspace(0.0, 6.0, 7)
        X, Y = np.meshgrid(x, x, indexing="ij")
        z = (1.6 * np.exp(-((X - 1.5) ** 2 + (Y - 2.0) ** 2) / 1.5)
             + 2.2 * np.exp(-((X - 4.5) ** 2 + (Y - 4.0) ** 2) / 1.2)
             - 1.2 * np.exp(-((X - 4.0) ** 2 + (Y - 1.0) ** 2) / 1.0))
        p = np.stack([X, Y, z], axis=-1)
        p += g.normal(0.0, 0.12, p.shape)
    elif name == "cloth":
        x = np.linspace(-3.0, 3.0, 7)
        X, Y = np.meshgrid(x, x, indexing="ij")
        r = np.maximum(np.abs(X), np.abs(Y))  # square table of half-width 1
        drop = np.clip(r - 1.0, 0.0, None)
        shrink = 1.0 - 0.25 * drop / np.maximum(r, 1.0)
        p = np.stack([X * shrink, Y * shrink, -1.3 * drop], axis=-1)
        p += g.normal(0.0, 0.05, p.shape)
    else:  # question-mark: a hook profile in (x, z), swept straight along y
        prof = np.array([[0.0, 3.0], [1.5, 3.6], [2.4, 2.6], [1.2, 1.7], [0.6, 1.0],
                         [0.6, 0.4], [0.6, -0.2]])
        prof = prof + g.normal(0.0, 0.05, prof.shape)
        y = np.linspace(0.0, 3.0, 4)
        p = np.empty((7, 4, 3))
        p[:, :, 0] = prof[:, 0:1]
        p[:, :, 1] = y[None, :]
        p[:, :, 2] = prof[:, 1:2]
    return NurbsSurface(p)


def named(name: str, kind: str | None = None, rng: Any = None) -> tuple[str, Any]:
    """A test shape by name, and its kind: the one lookup of the CLI and of sweeps.

    Parameters
    ----------
    name : str
        A name of :data:`CURVES` or :data:`SURFACES`.
    kind : {"curve", "surface"} or None
        ``None`` takes the curve when the name is both (``"gauss"``).
    rng : numpy.random.Generator, int or None
        Jitter of the control points, as in :func:`curve`.

    Returns
    -------
    kind : str
    shape : NurbsCurve or NurbsSurface
    """
    from ._checks import choice

    if kind is not None:
        choice("kind", kind, ("curve", "surface"))
    elif name in CURVES or name in SURFACES:
        kind = "curve" if name in CURVES else "surface"
    else:
        raise ValueError(f"unknown shape {name!r}; valid curves: {', '.join(CURVES)}; "
                         f"valid surfaces: {', '.join(SURFACES)}")
    return kind, (curve if kind == "curve" else surface)(name, rng=rng)
