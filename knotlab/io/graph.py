"""The graph of a scalar function as a plane curve or a 3-D surface, for formats that hold
geometry only."""

from __future__ import annotations

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface, design_matrix

__all__ = ["graph_curve", "graph_surface", "greville"]


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """Greville abscissae ``(t[i+1] + ... + t[i+degree]) / degree``, shape ``(n_basis,)``."""
    t = np.asarray(knots, dtype=float)
    n = t.shape[0] - degree - 1
    c = np.concatenate([[0.0], np.cumsum(t)])
    return (c[degree + 1 : degree + 1 + n] - c[1 : 1 + n]) / degree


def _check_scalar(name: str, shape: object, kind: type) -> None:
    if not isinstance(shape, kind):
        raise TypeError(f"{name} must be a {kind.__name__}, got {type(shape).__name__}")
    if shape.dim != 1:
        raise ValueError(f"{name} must be a scalar function (dim=1), got dim={shape.dim}")


def _elevated(t: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """The clamped knot vector of degree ``p + 1`` with each interior knot once more (it holds
    ``x`` times a spline of degree ``p`` on ``t``), and its Greville abscissae."""
    lo, hi = float(t[p]), float(t[-p - 1])
    inside = t[(t > lo) & (t < hi)]
    values, counts = np.unique(inside, return_counts=True)
    t2 = np.concatenate([np.full(p + 2, lo), np.repeat(values, counts + 1), np.full(p + 2, hi)])
    return t2, np.clip(greville(t2, p + 1), lo, hi)


def graph_curve(curve: NurbsCurve) -> NurbsCurve:
    """The plane curve ``(t, f(t))`` of a scalar function ``f`` (a ``dim=1`` NurbsCurve).

    Parameters
    ----------
    curve : NurbsCurve
        ``dim == 1``: ``f(t) = sum w_i c_i N_i(t) / sum w_i N_i(t)``.

    Returns
    -------
    NurbsCurve
        ``dim == 2``, the same parameter: ``graph(t) = (t, f(t))`` on ``curve.domain``. With
        equal weights (a B-spline) it has the same degree, knots and weights, the x control
        points at the Greville abscissae (``sum xi_i N_i(t) = t`` exactly). A rational ``f``
        needs one degree more (``x = t`` times the denominator): the homogeneous components
        are interpolated at the Greville abscissae of the elevated, clamped knot vector, which
        represents them exactly up to rounding (about 1e-15 relative). ``meta`` is kept.

    Raises
    ------
    TypeError
        ``curve`` is not a NurbsCurve.
    ValueError
        ``curve.dim != 1``.
    """
    _check_scalar("curve", curve, NurbsCurve)
    p, t = curve.degree, curve.knots
    if np.ptp(curve.weights) == 0:  # a B-spline, even with constant weights != 1
        pts = np.column_stack([greville(t, p), curve.control_points[:, 0]])
        out = NurbsCurve(pts, curve.weights, t, p)
        return out.with_meta(curve.meta)
    q = p + 1
    t2, g = _elevated(t, p)
    hom = design_matrix(t, p, g) @ curve.homogeneous  # (w c, w) at the sites
    rhs = np.column_stack([g * hom[:, 1], hom[:, 0], hom[:, 1]])  # x = t, y = f: times w
    from scipy.sparse.linalg import splu

    coef = splu(design_matrix(t2, q, g).tocsc()).solve(rhs)
    w = coef[:, 2]
    if np.any(w <= 0):  # degree elevation keeps weights positive (convex combinations)
        raise ValueError(f"graph_curve: the degree-elevated weights are not all positive: "
                         f"min {w.min()!r}")
    out = NurbsCurve(coef[:, :2] / w[:, None], w, t2, q)
    return out.with_meta(curve.meta)


def graph_surface(surface: NurbsSurface) -> NurbsSurface:
    """The 3-D surface ``(u, v, f(u, v))`` of a scalar function ``f`` (a ``dim=1`` surface).

    Parameters
    ----------
    surface : NurbsSurface
        ``dim == 1``.

    Returns
    -------
    NurbsSurface
        ``dim == 3``, the same parameters and domain. With equal weights (a B-spline) the same
        degrees, knots and weights, the u and v control points at the Greville abscissae. A
        rational ``f`` needs one degree more in each direction (``u`` and ``v`` times the
        denominator): the homogeneous components are interpolated at the Greville abscissae of
        the elevated knot vectors (exact up to rounding, as :func:`graph_curve`). ``meta`` is
        kept.

    Raises
    ------
    TypeError
        ``surface`` is not a NurbsSurface.
    ValueError
        ``surface.dim != 1``.
    """
    _check_scalar("surface", surface, NurbsSurface)
    pu, pv, tu, tv = surface.degree_u, surface.degree_v, surface.knots_u, surface.knots_v
    if np.ptp(surface.weights) == 0:
        gu, gv = np.meshgrid(greville(tu, pu), greville(tv, pv), indexing="ij")
        pts = np.stack([gu, gv, surface.control_points[..., 0]], axis=-1)
        return NurbsSurface(pts, surface.weights, tu, tv, pu, pv).with_meta(surface.meta)
    (tu2, gu), (tv2, gv) = _elevated(tu, pu), _elevated(tv, pv)
    bu, bv = design_matrix(tu, pu, gu), design_matrix(tv, pv, gv)
    hom = surface.homogeneous  # (w f, w) on the net
    wf, w = (bu @ hom[..., c] @ bv.T for c in range(2))  # at the sites
    rhs = np.stack([gu[:, None] * w, gv[None, :] * w, wf, w], axis=-1)
    from scipy.sparse.linalg import splu

    su, sv = splu(design_matrix(tu2, pu + 1, gu).tocsc()), splu(design_matrix(tv2, pv + 1, gv)
                                                                .tocsc())
    coef = np.stack([sv.solve(su.solve(rhs[..., c]).T).T for c in range(4)], axis=-1)
    weights = coef[..., 3]
    if np.any(weights <= 0):
        raise ValueError(f"graph_surface: the degree-elevated weights are not all positive: "
                         f"min {weights.min()!r}")
    out = NurbsSurface(coef[..., :3] / weights[..., None], weights, tu2, tv2, pu + 1, pv + 1)
    return out.with_meta(surface.meta)
