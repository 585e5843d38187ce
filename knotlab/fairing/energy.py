"""Fairness metrics of NURBS curves and patches (section 3 of the fairing paper).

``energy(shape, metric="curvature", **options)`` measures one curve or surface; the samplers
evaluate the same compiled code (:mod:`knotlab.fairing._curves`, :mod:`._patches`) on every
proposal, incrementally for single-knot moves.

Invariance under reparametrisation
----------------------------------
Every metric is a property of the shape, not of how its knots are scaled: mapping the knot
vector ``t -> a t + b`` (``a > 0``; for a patch each direction separately) leaves every energy
unchanged, to rounding. Lengths along the parameter are therefore measured in units of the
**mean knot span** ``h = (end - start) / n_spans`` (``n_spans`` the number of non-empty knot
spans of the domain): on the paper's unit-spaced knots ``h = 1`` and every value is the paper's.

Metrics
-------
``"curvature"``
    *Curves*: the total turning of the tessellated curve, ``Phi = sum_t |Delta alpha_t|`` in
    **degrees**, over the polyline through ``C(t)`` at ``t = start, start + dt, ..., end``:
    the tessellation step is ``dt`` mean knot spans (``dt`` default 0.1, i.e. ``0.1 h``; when
    it does not divide the domain, the domain is cut into ``ceil(n_spans / dt)`` equal steps).
    ``Delta alpha_t = atan2(|g_last x g_next|, g_last . g_next)`` between the chords before and
    after each tessellation point.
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
    tessellated mesh, ``tessellation`` points per mean knot span in each direction (default 5:
    ``tessellation * n_spans + 1`` grid lines, evenly spaced); facet normals are the cross
    products of the quads' diagonals; degenerate facets count 0. As for curves no ``du dv``
    factor.
``"distance"``
    Distance from ``point=`` (required) to the curve/patch: the minimum over the tessellation
    (same grid as ``"curvature"``), refined locally by ``n_refine`` (default 40) halving steps
    of a pattern search around the best vertex.
``"length"``
    ``int |C'(t)| dt`` (curves), the area ``int int |S_u x S_v| du dv`` (patches); invariant
    as they stand.
``"approx_length"``
    ``int |C'(s)|^2 ds`` in the normalised parameter ``s = (t - start) / h`` (mean span 1), i.e.
    ``h int |C'(t)|^2 dt``; patches: ``int int |S_s|^2 + |S_r|^2 ds dr`` with ``s, r`` the
    normalised parameters of u and v.
``"approx_curvature"``
    ``int |C''(s)|^2 ds = h**3 int |C''(t)|^2 dt``; patches: the thin-plate energy
    ``int int |S_ss|^2 + 2 |S_sr|^2 + |S_rr|^2 ds dr`` in the normalised parameters.
``"elastic"``
    ``int kappa^2 ds = int |C' x C''|^2 / |C'|^5 dt`` (curves only; invariant as it stands; a
    point with ``C' = 0`` contributes 0).

The integrals use ``n_gauss`` (default 8) Gauss-Legendre nodes on every non-empty knot span, so
they are exact for polynomial integrands up to degree 15 (a straight B-spline segment's length
is exact). A callable ``metric(shape) -> float`` is accepted too: it may return ``inf`` to
reject the knots; ``-inf``, NaN and non-numbers (``"3"``, ``True``) are refused.

Size limit: a tessellation has at most :data:`MAX_POINTS` points.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from .. import _checks
from ..geometry.nurbs import NurbsCurve, NurbsSurface
from . import _curves as C
from . import _patches as S
from ._kernels import full_energy

__all__ = ["MAX_POINTS", "METRICS", "energy"]

METRICS: tuple[str, ...] = ("curvature", "distance", "length", "approx_length",
                            "approx_curvature", "elastic")

#: Most tessellation points a curvature or distance metric may use (curve points, or grid
#: points of a patch); about 100 MB of caches.
MAX_POINTS = 4_000_000
_MAX_GAUSS = 64
_MAX_REFINE = 200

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

#: every metric option of any metric (a sweep refuses other names before it runs)
OPTION_NAMES: tuple[str, ...] = tuple(sorted({name for table in (_CURVE_OPTIONS, _SURFACE_OPTIONS)
                                              for names in table.values() for name in names}))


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
    if not isinstance(metric, str) or metric not in METRICS:
        raise ValueError(
            f"unknown metric {metric!r}; valid metrics: {', '.join(METRICS)} or a callable"
        )
    if isinstance(shape, NurbsSurface) and metric not in _SURFACE_OPTIONS:
        raise ValueError(
            f"metric {metric!r} is defined for curves only; surface metrics: "
            f"{', '.join(_SURFACE_OPTIONS)}"
        )
    return metric


class Spans(NamedTuple):
    """The domain of one knot direction and its mean knot span ``h = width / n_spans``."""

    start: float
    end: float
    n_spans: int
    h: float


def spans_of(knots: np.ndarray, degree: int) -> Spans:
    """:class:`Spans` of a clamped knot vector (``n_spans`` counts the non-empty spans)."""
    n_basis = knots.shape[0] - degree - 1
    inner = np.asarray(knots[degree: n_basis + 1], dtype=float)
    n = int(np.count_nonzero(np.diff(inner) > 0))
    lo, hi = float(inner[0]), float(inner[-1])
    return Spans(lo, hi, n, (hi - lo) / n)


def _grid(sp: Spans, per_span: float, option: str, value: Any) -> np.ndarray:
    """``ceil(n_spans * per_span)`` equal steps over the domain; at most MAX_POINTS points."""
    steps = sp.n_spans * per_span
    if steps + 1 > MAX_POINTS:
        raise ValueError(
            f"{option}={value!r} gives {steps + 1:.3g} tessellation points "
            f"({sp.n_spans} knot spans); at most MAX_POINTS={MAX_POINTS} are allowed"
        )
    m = max(1, math.ceil(steps - 1e-9))
    return np.linspace(sp.start, sp.end, m + 1)


def _point(options: dict, dim: int) -> np.ndarray:
    if "point" not in options:
        raise ValueError("metric 'distance' needs point=(x, y[, z])")
    try:
        pt = np.asarray(options["point"], dtype=float).ravel()
    except (TypeError, ValueError):
        raise TypeError(f"point must be {dim} numbers, got {options['point']!r}") from None
    if pt.shape != (dim,) or not np.isfinite(pt).all():
        raise ValueError(
            f"point must be {dim} finite coordinates (the shape's dim), got {options['point']!r}"
        )
    out = np.zeros(3)
    out[:dim] = pt
    return out


def _gauss(options: dict) -> tuple[np.ndarray, np.ndarray]:
    n = _checks.integer("n_gauss", options.get("n_gauss", 8), low=1, high=_MAX_GAUSS)
    return np.polynomial.legendre.leggauss(n)


def _refine(options: dict) -> int:
    return _checks.integer("n_refine", options.get("n_refine", 40), low=0, high=_MAX_REFINE)


def _check_options(shape: Any, metric: str, options: dict) -> None:
    is_curve = isinstance(shape, NurbsCurve)
    allowed = (_CURVE_OPTIONS if is_curve else _SURFACE_OPTIONS)[metric]
    unknown = sorted(set(options) - set(allowed))
    if unknown:
        raise TypeError(
            f"unknown option {unknown[0]!r} for metric {metric!r} on a "
            f"{'curve' if is_curve else 'surface'}; valid options: {', '.join(allowed) or 'none'}"
        )


def build_record(shape: NurbsCurve | NurbsSurface, metric: str, options: dict) -> tuple:
    """The record of ``metric`` on ``shape`` the compiled kernels take, caches not yet filled
    (:mod:`knotlab.fairing._metric`; :func:`knotlab.fairing._metric.full` fills them).

    Raises
    ------
    ValueError, TypeError
        Unknown or bad options; a missing ``point`` for ``"distance"``; a tessellation above
        :data:`MAX_POINTS`.
    """
    _check_options(shape, metric, options)
    if isinstance(shape, NurbsCurve):
        return _curve_record(shape, metric, options)
    return _surface_record(shape, metric, options)


def _curve_record(c: NurbsCurve, metric: str, options: dict) -> tuple:
    p = c.degree
    dim = c.dim
    knots = np.array(c.knots, dtype=float)
    cpw = np.array(c.homogeneous, dtype=float)
    sp = spans_of(knots, p)
    if metric in ("curvature", "distance"):
        dt = _checks.positive("dt", options.get("dt", 0.1))
        grid = _grid(sp, 1.0 / dt, "dt", dt)
        m = grid.shape[0]
        nb, work = np.empty(p + 1), np.empty((2, p + 1))
        if metric == "curvature":
            closed = _checks.boolean("closed", options.get("closed", False))
            turning = C.ClosedCurveTurning if closed else C.CurveTurning
            return turning(knots, p, cpw, dim, grid, np.zeros((m, 3)), np.zeros(m - 1),
                           np.zeros(2), np.zeros((m, 3)), np.zeros(m - 1),
                           np.zeros(4, dtype=np.int64), nb, work)
        return C.CurveDistance(knots, p, cpw, dim, grid, _point(options, dim), _refine(options),
                               np.zeros(2), np.zeros((m, 3)), nb, work, np.zeros(4))
    gx, gw = _gauss(options)
    n = c.n_basis
    scale = {"approx_length": sp.h, "approx_curvature": sp.h ** 3}.get(metric, 1.0)
    return C.CurveIntegral(knots, p, cpw, dim, C.INTEGRANDS[metric], float(scale), gx, gw,
                           np.zeros(n), np.zeros(n), np.zeros(2, dtype=np.int64),
                           np.zeros((3, p + 1)), np.zeros((p + 1, p + 1)), np.zeros((2, p + 1)),
                           np.zeros(p + 1), np.zeros(p + 1), np.zeros((5, 4)))


def _surface_record(s: NurbsSurface, metric: str, options: dict) -> tuple:
    pu, pv = s.degree_u, s.degree_v
    nu, nv = s.shape
    dim = s.dim
    ku = np.array(s.knots_u, dtype=float)
    kv = np.array(s.knots_v, dtype=float)
    cpw = np.array(s.homogeneous, dtype=float)
    nfu = int(s.interior_knots[0].shape[0])
    su, sv = spans_of(ku, pu), spans_of(kv, pv)
    P = max(pu, pv) + 1
    scratch = (np.zeros((3, P)), np.zeros((P, P)), np.zeros((2, P)), np.zeros(P), np.zeros(P))
    if metric in ("curvature", "distance"):
        tess = _checks.positive_integer("tessellation", options.get("tessellation", 5))
        if (su.n_spans * tess + 1) * (sv.n_spans * tess + 1) > MAX_POINTS:
            raise ValueError(
                f"tessellation={tess!r} gives a grid of {su.n_spans * tess + 1} x "
                f"{sv.n_spans * tess + 1} points; at most MAX_POINTS={MAX_POINTS} are allowed"
            )
        gu, gv = _grid(su, tess, "tessellation", tess), _grid(sv, tess, "tessellation", tess)
        mu, mv = gu.shape[0], gv.shape[0]

        def grid_caches() -> tuple:
            return (np.zeros(mu, dtype=np.int64), np.zeros((mu, pu + 1)),
                    np.zeros(mv, dtype=np.int64), np.zeros((mv, pv + 1)),
                    np.zeros((nu, dim + 1, mv)), np.zeros((mu, mv, 3)))

        if metric == "distance":
            return S.SurfaceDistance(ku, pu, kv, pv, cpw, dim, nfu, gu, gv, _point(options, dim),
                                     _refine(options), np.zeros(2), *grid_caches(), *scratch)

        def facet_caches() -> tuple:
            fu, fv = max(mu - 1, 1), max(mv - 1, 1)
            return np.zeros((fu, fv, 3)), np.zeros((fu, fv)), np.zeros((fu, fv))

        return S.SurfaceTurning(ku, pu, kv, pv, cpw, dim, nfu, gu, gv, *grid_caches(),
                                *facet_caches(), *grid_caches(), *facet_caches(),
                                np.zeros(8, dtype=np.int64), *scratch)
    gx, gw = _gauss(options)
    ng = gx.shape[0]
    hu, hv = su.h, sv.h
    coef = np.array([hu / hv, hv / hu, hu ** 3 / hv, hu * hv, hv ** 3 / hu])
    if metric == "length":
        coef[:] = 1.0

    def node_caches() -> tuple:
        return (np.zeros((nu, ng, 3, pu + 1)), np.zeros((nu, ng)), np.zeros((nv, ng, 3, pv + 1)),
                np.zeros((nv, ng)), np.zeros((nu, nv)))

    return S.SurfaceIntegral(ku, pu, kv, pv, cpw, dim, nfu, S.INTEGRANDS[metric], coef, gx, gw,
                             *node_caches(), *node_caches(), np.zeros(3, dtype=np.int64),
                             np.zeros((6, 4)), *scratch)


def copy_record(M: tuple) -> tuple:
    """A record with its own arrays (the kernels write the knots and caches in place; every
    run and evaluation works on its own copy, so threads sharing a problem do not race)."""
    return type(M)(*[a.copy() if isinstance(a, np.ndarray) else a for a in M])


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
        Metric options: ``dt`` (curve tessellation step in mean knot spans, default 0.1),
        ``closed`` (curves, default False), ``tessellation`` (patches, points per mean knot
        span, default 5), ``point`` (distance), ``n_refine`` (distance, default 40),
        ``n_gauss`` (integrals, default 8).

    Returns
    -------
    float
        Unchanged when the knots are mapped ``t -> a t + b``.

    Raises
    ------
    ValueError
        Unknown metric (the message lists the valid ones), bad option values, a tessellation
        above :data:`MAX_POINTS`, a NaN or ``-inf`` from a callable metric.
    TypeError
        Unknown option names, a shape that is not a NURBS, a callable metric returning a
        non-number.
    """
    shape = _check_shape(shape)
    m = check_metric(metric, shape)
    if callable(m):
        if options:
            raise TypeError(f"a callable metric takes no options, got {sorted(options)}")
        return call_user(m, shape)
    return float(full_energy(build_record(shape, m, options)))


def domain_ends(shape: NurbsCurve | NurbsSurface) -> np.ndarray:
    """``(u0, u1, v0, v1)`` (a curve repeats ``u0, u1``) for the kernels' order checks."""
    if isinstance(shape, NurbsCurve):
        lo, hi = shape.domain
        return np.array([lo, hi, lo, hi], dtype=float)
    (u0, u1), (v0, v1) = shape.domain
    return np.array([u0, u1, v0, v1], dtype=float)


def call_user(f: Callable, shape: NurbsCurve | NurbsSurface) -> float:
    """Call a user metric and check its value.

    ``+inf`` rejects the knots (the samplers treat it as an infeasible state); a non-number
    (``"3"``, ``True``, an array) is a ``TypeError``; NaN and ``-inf`` are a ``ValueError``
    (an energy without a lower bound would make every run end at that knot vector).
    """
    val = f(shape)
    try:
        out = _checks.number("the value of the metric callable", val, finite=False)
    except ValueError:  # NaN
        raise ValueError(
            f"the metric callable returned NaN for knots {free_knots(shape).tolist()}; "
            "it must return a number (or inf to reject the knots)"
        ) from None
    if out == -math.inf:
        raise ValueError(
            f"the metric callable returned -inf for knots {free_knots(shape).tolist()}; "
            "an energy must be a finite number (or +inf to reject the knots)"
        )
    return out
