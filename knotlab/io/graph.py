"""The graph of a scalar function as a plane curve, for formats that hold geometry only."""

from __future__ import annotations

import numpy as np

from ..geometry.nurbs import NurbsCurve, design_matrix

__all__ = ["graph_curve", "greville"]


def greville(knots: np.ndarray, degree: int) -> np.ndarray:
    """Greville abscissae ``(t[i+1] + ... + t[i+degree]) / degree``, shape ``(n_basis,)``."""
    t = np.asarray(knots, dtype=float)
    n = t.shape[0] - degree - 1
    c = np.concatenate([[0.0], np.cumsum(t)])
    return (c[degree + 1 : degree + 1 + n] - c[1 : 1 + n]) / degree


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
    if not isinstance(curve, NurbsCurve):
        raise TypeError(f"curve must be a NurbsCurve, got {type(curve).__name__}")
    if curve.dim != 1:
        raise ValueError(f"curve must be a scalar function (dim=1), got dim={curve.dim}")
    p, t = curve.degree, curve.knots
    if np.ptp(curve.weights) == 0:  # a B-spline, even with constant weights != 1
        pts = np.column_stack([greville(t, p), curve.control_points[:, 0]])
        out = NurbsCurve(pts, curve.weights, t, p)
        return out.with_meta(curve.meta)
    lo, hi = curve.domain
    inside = t[(t > lo) & (t < hi)]
    values, counts = np.unique(inside, return_counts=True)
    q = p + 1
    t2 = np.concatenate([np.full(q + 1, lo), np.repeat(values, counts + 1), np.full(q + 1, hi)])
    g = np.clip(greville(t2, q), lo, hi)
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
