"""Fairness metrics of NURBS curves and patches (section 3 of the fairing paper).

``energy(shape, metric="curvature", **options)`` measures one curve or surface; the annealer
evaluates the same compiled code (:mod:`knotlab.fairing._kernels`) on every proposal.

Metrics
-------
``"curvature"``
    *Curves*: the total turning of the tessellated curve, ``Phi = sum_t |Delta alpha_t|`` in
    **degrees**, over the polyline through ``C(t)`` at ``t = start, start + dt, ..., end``
    (``dt`` default 0.1 knot units; when ``dt`` does not divide the domain, the domain is cut
    into ``ceil(width / dt)`` equal steps). ``Delta alpha_t = atan2(|g_last x g_next|,
    g_last . g_next)`` between the chords before and after each tessellation point.
    The paper writes ``sum |Delta alpha_t| * Delta t``; the factor ``Delta t`` is a constant that
    only rescales the energy (equivalently, ``k * T``), and the paper's own tables (a circle
    at 344 degrees, a helix at 841) are clearly the plain sum, so **knotlab omits it**: ``Phi``
    is an angle, it converges to ``int kappa ds`` (in degrees) as ``dt -> 0``, and a straight
    line gives 0, a half circle 180 less the end loss of the first and last chords.
    Zero-length chords (a stationary point, coinciding control points) are skipped, the angle is
    taken between the neighbouring non-zero chords, so no NaN. ``closed=True`` also counts the
    angle at the joint of the last and the first chord (a full circle then gives 360 exactly).
    *Patches*: ``Psi = sum (|d alpha| + |d beta|) / 2`` in degrees, where ``d alpha``
    (``d beta``) is the angle between the normals of neighbouring facets along u (v) of the
    tessellated mesh, ``tessellation`` points per knot span in each direction (default 5);
    facet normals are the cross products of the quads' diagonals; degenerate facets count 0.
    As for curves no ``du dv`` factor.
``"distance"``
    Distance from ``point=`` (required) to the curve/patch: the minimum over the tessellation
    (same grid as ``"curvature"``), refined locally by ``n_refine`` (default 40) halving steps
    of a pattern search around the best vertex.
``"length"``
    ``int |C'(t)| dt`` (curves), the area ``int int |S_u x S_v| du dv`` (patches).
``"approx_length"``
    ``int |C'|^2 dt``; patches: ``int int |S_u|^2 + |S_v|^2``.
``"approx_curvature"``
    ``int |C''|^2 dt``; patches: ``int int |S_uu|^2 + 2 |S_uv|^2 + |S_vv|^2`` (thin plate).
``"elastic"``
    ``int kappa^2 ds = int |C' x C''|^2 / |C'|^5 dt`` (curves only; a point with ``C' = 0``
    contributes 0).

The integrals use ``n_gauss`` (default 8) Gauss-Legendre nodes on every non-empty knot span, so
they are exact for polynomial integrands up to degree 15 (a straight B-spline segment's length
is exact). A callable ``metric(shape) -> float`` is accepted too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface
from . import _kernels as FK

__all__ = ["METRICS", "energy"]

METRICS: tuple[str, ...] = tuple(FK.METRIC_CODES)

_CURVE_OPTIONS = {
    "curvature": ("dt", "closed"),
    "distance": ("point", "dt", "n_refine"),
    "length": ("n_gauss",),
    "approx_length": ("n_gauss",),
    "approx_curvature": ("n_gauss",),
    "elastic": ("n_gauss",),
}
_SURFACE_OPTIONS = {
    "curvature": ("tessellation",),
    "distance": ("point", "tessellation", "n_refine"),
    "length": ("n_gauss",),
    "approx_length": ("n_gauss",),
    "approx_curvature": ("n_gauss",),
}


def _check_shape(shape: Any) -> NurbsCurve | NurbsSurface:
    if not isinstance(shape, NurbsCurve | NurbsSurface):
        raise TypeError(
            f"shape must be a NurbsCurve or NurbsSurface, got {type(shape).__name__}"
        )
    if shape.dim > 3:
        raise ValueError(f"shape: fairing metrics need 1 to 3 coordinates, got dim={shape.dim}")
    return shape


def check_metric(metric: Any, shape: NurbsCurve | NurbsSurface) -> str | Callable:
    """The metric name (validated against the shape's kind) or the user's callable."""
    if callable(metric):
        return metric
    if not isinstance(metric, str) or metric not in FK.METRIC_CODES:
        raise ValueError(
            f"unknown metric {metric!r}; valid metrics: {', '.join(METRICS)} or a callable"
        )
    if isinstance(shape, NurbsSurface) and metric not in _SURFACE_OPTIONS:
        raise ValueError(
            f"metric {metric!r} is defined for curves only; surface metrics: "
            f"{', '.join(_SURFACE_OPTIONS)}"
        )
    return metric


def _positive(name: str, value: Any, kind: type = float) -> Any:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a number, got {value!r}")
    if kind is int and int(value) != value:
        raise ValueError(f"{name} must be an integer, got {value!r}")
    v = kind(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be finite and > 0, got {value!r}")
    return v


def compile_problem(shape: NurbsCurve | NurbsSurface, metric: str, options: dict) -> tuple:
    """The tuple ``P`` the compiled kernels take (see :mod:`knotlab.fairing._kernels`).

    Raises
    ------
    ValueError, TypeError
        Unknown or bad options; a missing ``point`` for ``"distance"``.
    """
    is_curve = isinstance(shape, NurbsCurve)
    allowed = (_CURVE_OPTIONS if is_curve else _SURFACE_OPTIONS)[metric]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise TypeError(
            f"unknown option {unknown[0]!r} for metric {metric!r} on a "
            f"{'curve' if is_curve else 'surface'}; valid options: {', '.join(allowed) or 'none'}"
        )
    dim = shape.dim
    point = np.zeros(3)
    if metric == "distance":
        if "point" not in options:
            raise ValueError("metric 'distance' needs point=(x, y[, z])")
        pt = np.asarray(options["point"], dtype=float).ravel()
        if pt.shape != (dim,) or not np.isfinite(pt).all():
            raise ValueError(
                f"point must be {dim} finite coordinates (the shape's dim), "
                f"got {options['point']!r}"
            )
        point[:dim] = pt
    n_gauss = _positive("n_gauss", options.get("n_gauss", 8), int)
    gx, gw = np.polynomial.legendre.leggauss(n_gauss)
    n_refine = int(_positive("n_refine", options.get("n_refine", 40), int))
    closed = bool(options.get("closed", False))
    if "closed" in options and not isinstance(options["closed"], bool | np.bool_):
        raise TypeError(f"closed must be True or False, got {options['closed']!r}")
    if is_curve:
        dt = _positive("dt", options.get("dt", 0.1))
        lo, hi = shape.domain
        m = max(1, int(np.ceil((hi - lo) / dt - 1e-9)))
        ug = np.linspace(lo, hi, m + 1)
        vg = np.zeros(1)
        ku = np.array(shape.knots, dtype=float)
        kv = np.zeros(2)
        pu, pv = shape.degree, 0
        cpw2 = np.ascontiguousarray(shape.homogeneous, dtype=float)
        cpw3 = np.zeros((1, 1, dim + 1))
        nfu = shape.interior_knots.shape[0]
        kind = 0
    else:
        tess = int(_positive("tessellation", options.get("tessellation", 5), int))
        (u0, u1), (v0, v1) = shape.domain
        nsu = int(np.sum(np.diff(np.unique(shape.knots_u[shape.degree_u: shape.shape[0] + 1]))
                         > 0))
        nsv = int(np.sum(np.diff(np.unique(shape.knots_v[shape.degree_v: shape.shape[1] + 1]))
                         > 0))
        ug = np.linspace(u0, u1, tess * nsu + 1)
        vg = np.linspace(v0, v1, tess * nsv + 1)
        ku = np.array(shape.knots_u, dtype=float)
        kv = np.array(shape.knots_v, dtype=float)
        pu, pv = shape.degree_u, shape.degree_v
        cpw2 = np.zeros((1, dim + 1))
        cpw3 = np.ascontiguousarray(shape.homogeneous, dtype=float)
        nfu = shape.interior_knots[0].shape[0]
        kind = 1
    return (
        kind, FK.METRIC_CODES[metric], pu, pv, dim, closed, nfu, ku, kv, cpw2, cpw3,
        ug, vg, point, gx, gw, n_refine,
    )


def free_knots(shape: NurbsCurve | NurbsSurface) -> np.ndarray:
    """The interior knots (for a patch: u-interior then v-interior), shape ``(n,)``."""
    if isinstance(shape, NurbsCurve):
        return np.array(shape.interior_knots, dtype=float)
    iu, iv = shape.interior_knots
    return np.concatenate([iu, iv]).astype(float)


def energy(shape: NurbsCurve | NurbsSurface, metric: str | Callable = "curvature",
           **options: Any) -> float:
    """The fairness metric of a curve or patch.

    Parameters
    ----------
    shape : NurbsCurve or NurbsSurface
        Up to three coordinates.
    metric : str or callable, optional
        One of :data:`METRICS` (see the module docstring for the definitions) or a callable
        ``f(shape) -> float``.
    **options
        Metric options: ``dt`` (curve tessellation step, default 0.1), ``closed`` (curves,
        default False), ``tessellation`` (patches, points per knot span, default 5), ``point``
        (distance), ``n_refine`` (distance, default 40), ``n_gauss`` (integrals, default 8).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        Unknown metric (the message lists the valid ones), bad option values, a NaN from a
        callable metric.
    TypeError
        Unknown option names, a shape that is not a NURBS.
    """
    shape = _check_shape(shape)
    m = check_metric(metric, shape)
    if callable(m):
        if options:
            raise TypeError(f"a callable metric takes no options, got {sorted(options)}")
        return call_user(m, shape)
    return _raw(compile_problem(shape, m, options))


def _raw(P: tuple) -> float:
    return float(FK.energy_of(P, FK.workspace(P)))


def call_user(f: Callable, shape: NurbsCurve | NurbsSurface) -> float:
    """Call a user metric and check its value (NaN or non-numbers raise ``ValueError``)."""
    val = f(shape)
    try:
        out = float(val)
    except (TypeError, ValueError):
        raise ValueError(f"the metric callable must return a number, got {val!r}") from None
    if np.isnan(out):
        raise ValueError(
            f"the metric callable returned NaN for knots {free_knots(shape).tolist()}; "
            "it must return a number (or inf to reject)"
        )
    return out
