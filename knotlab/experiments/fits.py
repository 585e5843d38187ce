"""Free-knot fits against FITPACK's knot placement (the report's Table 3).

:func:`compare_with_fitpack` fits one data set with free knots (NURBS and B-spline, by
:func:`knotlab.fit`) and with the knots FITPACK's smoothing spline places for the same count
(:func:`knotlab.fitting.fitpack.fitpack_reference`), and returns every curve and residual;
the report draws and tabulates them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FitpackComparison", "compare_with_fitpack"]


@dataclass(frozen=True)
class FitpackComparison:
    """One data set fitted with free knots and on FITPACK's knots.

    Attributes
    ----------
    n_knots : int
        Interior knots of the free-knot fits.
    nurbs, bspline : FitResult
        ``kl.fit(t, points, n_knots=n_knots, rational=True / False, rng=..., ...)``.
    fitpack : dict
        :func:`~knotlab.fitting.fitpack.fitpack_reference` (``knots``, ``n_knots``, ``s``,
        ``rss_smoothing``, ``rss``, ``curve``).
    nurbs_on_fitpack : NurbsCurve
        The NURBS of the linear solve on FITPACK's knots (:func:`knotlab.fixed_knot_fit`).
    rss_nurbs_on_fitpack : float
        Its residual sum of squares.
    """

    n_knots: int
    nurbs: Any = field(repr=False)
    bspline: Any = field(repr=False)
    fitpack: dict[str, Any] = field(repr=False)
    nurbs_on_fitpack: Any = field(repr=False)
    rss_nurbs_on_fitpack: float

    def rows(self) -> list[tuple[str, int, float, np.ndarray]]:
        """``(method, interior knots, rss, interior knots at)``, one per method."""
        ref = self.fitpack
        return [
            ("free knots, NURBS (this library)", self.n_knots, float(self.nurbs.rss),
             self.nurbs.curve.interior_knots),
            ("free knots, B-spline (this library)", self.n_knots, float(self.bspline.rss),
             self.bspline.curve.interior_knots),
            (f"FITPACK smoothing spline (splrep/splprep, s={ref['s']:.3g})", ref["n_knots"],
             ref["rss_smoothing"], ref["knots"]),
            ("least-squares B-spline on FITPACK's knots", ref["n_knots"], ref["rss"],
             ref["knots"]),
            ("NURBS on FITPACK's knots (linear solve)", ref["n_knots"],
             self.rss_nurbs_on_fitpack, ref["knots"]),
        ]


def compare_with_fitpack(t: Any, points: Any, n_knots: int, *, seed: Any = None,
                         n_starts: int | None = None) -> FitpackComparison:
    """Fit ``(t, points)`` with ``n_knots`` free knots and on FITPACK's knots.

    Parameters
    ----------
    t : array_like, shape (m,)
        Increasing parameters.
    points : array_like, shape (m,) or (m, dim)
    n_knots : int
        Interior knots.
    seed : int, SeedSequence or None
        Both free-knot fits get ``rng=np.random.default_rng(seed)`` (the same stream).
    n_starts : int, optional
        Starts of :func:`knotlab.fit`'s multi-start search (default: its own).

    Returns
    -------
    FitpackComparison
    """
    from ..fitting.curve import fit, fixed_knot_fit
    from ..fitting.fitpack import fitpack_reference

    t = np.asarray(t, dtype=float)
    pts = np.asarray(points, dtype=float)
    kw = {} if n_starts is None else {"n_starts": n_starts}
    nurbs = fit(t, pts, n_knots=n_knots, rng=np.random.default_rng(seed), **kw)
    bspline = fit(t, pts, n_knots=n_knots, rational=False, rng=np.random.default_rng(seed),
                  **kw)
    ref = fitpack_reference(t, pts, n_knots)
    on_ref = fixed_knot_fit(t, pts, ref["knots"], rational=True)
    res = on_ref.evaluate(t) - pts.reshape(len(t), -1)
    return FitpackComparison(int(n_knots), nurbs, bspline, ref, on_ref, float(np.sum(res**2)))
