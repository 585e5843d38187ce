"""The FITPACK baselines: for curves the interior knots FITPACK's smoothing spline places for a
given count; for surfaces FITPACK's least-squares surface on equidistant knots.

The free-knot fits (:func:`knotlab.fit`) are compared against the first in the report and in
notebook 03: the same number of knots, placed by ``scipy.interpolate.splrep``/``splprep``
(FITPACK's ``curfit``/``parcur``), then the least-squares B-spline on those knots. The free-knot
surfaces (:func:`knotlab.fit_surface`) against the second in the report, notebook 06 and
``bench/bench_fit_surface.py`` (:func:`fitpack_lsq_surface`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["fitpack_lsq_surface", "fitpack_reference"]


def fitpack_reference(x: Any, y: Any, n_knots: int, degree: int = 3) -> dict[str, Any]:
    """The interior knots FITPACK's smoothing spline places, for a given count.

    FITPACK's ``curfit`` (``scipy.interpolate.splrep``; ``parcur``/``splprep`` for points in
    the plane or space) adds knots where the residual is large as its smoothing factor ``s``
    falls. The largest ``s`` at which it uses ``n_knots`` interior knots is searched
    (bisection in ``log s``); reported are its knots, the smoothing spline's residual and the
    least-squares B-spline on those knots (``make_lsq_spline``), the fair comparison for a
    free-knot fit with the same number of knots.

    Parameters
    ----------
    x : array_like, shape (m,)
        Increasing parameters.
    y : array_like, shape (m,) or (m, dim)
        Values or points.
    n_knots : int
        Interior knots wanted.
    degree : int, optional
        Spline degree (default 3).

    Returns
    -------
    dict
        ``knots`` (interior, shape ``(n,)``), ``n_knots`` (``n``; FITPACK may skip a count,
        then the nearest count above), ``s``, ``rss_smoothing`` (FITPACK's smoothing spline),
        ``rss`` (least squares on FITPACK's knots) and ``curve`` (that least-squares
        B-spline as a :class:`~knotlab.geometry.nurbs.NurbsCurve`).
    """
    from scipy.interpolate import make_lsq_spline, splprep, splrep

    from .._checks import integer
    from ..geometry.nurbs import NurbsCurve

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    n_knots = integer("n_knots", n_knots, low=0)
    degree = integer("degree", degree, low=1, high=5)
    if y.ndim == 2 and y.shape[1] == 1:
        y = y[:, 0]
    if y.shape[0] != x.shape[0]:
        raise ValueError(f"x and y differ in length: {x.shape[0]} != {y.shape[0]}")

    def smooth(s: float) -> tuple[int, np.ndarray, float]:
        if y.ndim == 1:
            (t, _, _), fp, _, _ = splrep(x, y, k=degree, s=s, full_output=True, quiet=1)
        else:
            ((t, _, _), _), fp, _, _ = splprep(list(y.T), u=x, k=degree, s=s,
                                               full_output=True, quiet=1)
        return len(t) - 2 * (degree + 1), np.asarray(t, dtype=float), float(fp)

    scale = float(np.sum((y - y.mean(axis=0)) ** 2)) or 1.0
    lo, hi = math.log(scale * 1e-12), math.log(scale * 10)  # many knots at lo, few at hi
    best = None
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        n, t, fp = smooth(math.exp(mid))
        if n >= n_knots:
            if best is None or n < best[0] or (n == best[0] and mid > math.log(best[3])):
                best = (n, t, fp, math.exp(mid))
            lo = mid  # try a larger s (fewer knots)
        else:
            hi = mid
        if hi - lo < 1e-4:
            break
    if best is None:
        raise ValueError(f"FITPACK did not reach {n_knots} interior knots on these data")
    n, t, fp, s = best
    lsq = make_lsq_spline(x, y, t, k=degree)
    rss = float(np.sum((lsq(x) - y) ** 2))
    n_basis = len(t) - degree - 1
    curve = NurbsCurve(np.asarray(lsq.c[:n_basis], dtype=float), knots=t, degree=degree)
    return {"knots": t[degree + 1: len(t) - degree - 1], "n_knots": n, "s": s,
            "rss_smoothing": fp, "rss": rss, "curve": curve}


def fitpack_lsq_surface(u: Any, v: Any, z: Any, n_knots: int | tuple[int, int],
                        degree: int = 3, *, grid: bool | None = None) -> dict[str, Any]:
    """FITPACK's least-squares surface on equidistant interior knots (``surfit`` through
    ``scipy.interpolate.LSQBivariateSpline``), the peer of a free-knot surface fit.

    Parameters
    ----------
    u, v, z : array_like
        As :func:`knotlab.fit_surface`, scalar ``z``: a grid (axes ``(mu,)``, ``(mv,)``, ``z``
        ``(mu, mv)``, fitted on its flattened points, the gridded least-squares solution) or
        scattered points (``(m,)`` each).
    n_knots : int or (int, int)
        Equidistant interior knots in u and v on the data's ranges.
    degree : int, optional
        Degree in both directions (1 to 5, default 3).
    grid : bool, optional
        As for :func:`knotlab.fit_surface` (default: a grid if ``z`` is 2-D).

    Returns
    -------
    dict
        ``rss``, ``surface`` (the B-spline as a :class:`~knotlab.geometry.nurbs.NurbsSurface`),
        ``knots_u``, ``knots_v`` (interior).
    """
    from scipy.interpolate import LSQBivariateSpline

    from .._checks import integer
    from ..geometry.nurbs import NurbsSurface

    degree = integer("degree", degree, low=1, high=5)
    nu, nv = (n_knots, n_knots) if isinstance(n_knots, int | np.integer) else n_knots
    u, v, z = (np.asarray(a, dtype=float) for a in (u, v, z))
    if grid is None:
        grid = z.ndim == 2
    if grid:
        uu, vv = np.meshgrid(u, v, indexing="ij")
        u, v, z = uu.ravel(), vv.ravel(), z.ravel()
    bbox = [u.min(), u.max(), v.min(), v.max()]
    tx = np.linspace(bbox[0], bbox[1], integer("n_knots[0]", nu, low=0) + 2)[1:-1]
    ty = np.linspace(bbox[2], bbox[3], integer("n_knots[1]", nv, low=0) + 2)[1:-1]
    spl = LSQBivariateSpline(u, v, z, tx, ty, bbox=bbox, kx=degree, ky=degree)
    ku, kv = spl.get_knots()
    net = np.asarray(spl.get_coeffs()).reshape(ku.size - degree - 1, kv.size - degree - 1, 1)
    return {"rss": float(spl.get_residual()), "knots_u": tx, "knots_v": ty,
            "surface": NurbsSurface(net, None, ku, kv, degree, degree)}
