"""Free-knot fits against FITPACK (the report's Tables 3 and 5).

:func:`compare_with_fitpack` fits one data set with free knots (NURBS and B-spline, by
:func:`knotlab.fit`) and with the knots FITPACK's smoothing spline places for the same count
(:func:`knotlab.fitting.fitpack.fitpack_reference`), and returns every curve and residual;
:func:`compare_surface_with_fitpack` does the same for surfaces (:func:`knotlab.fit_surface`
against FITPACK's least-squares surface on equidistant knots,
:func:`knotlab.fitting.fitpack.fitpack_lsq_surface`). The report draws and tabulates them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["FitpackComparison", "SurfaceComparison", "compare_surface_with_fitpack",
           "compare_with_fitpack"]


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


@dataclass(frozen=True)
class SurfaceComparison:
    """One surface data set fitted with free knots and by FITPACK on equidistant knots.

    Attributes
    ----------
    n_knots : tuple of int
        Interior knots in u and v of every fit.
    nurbs, bspline : SurfaceFitResult
        ``kl.fit_surface(u, v, z, n_knots=n_knots, rational=True / False, rng=...)``, each
        with its wall time in ``seconds``.
    fitpack : dict
        :func:`~knotlab.fitting.fitpack.fitpack_lsq_surface` (``rss``, ``surface``,
        ``knots_u``, ``knots_v``) and ``seconds``.
    """

    n_knots: tuple[int, int]
    nurbs: Any = field(repr=False)
    bspline: Any = field(repr=False)
    fitpack: dict[str, Any] = field(repr=False)

    def rows(self) -> list[tuple[str, float, float, float, np.ndarray, np.ndarray]]:
        """``(method, rss, rss / FITPACK's, seconds, u knots, v knots)``, one per method."""
        ref = self.fitpack
        out = [("FITPACK least squares, equidistant knots (LSQBivariateSpline)", ref["rss"],
                1.0, ref["seconds"], ref["knots_u"], ref["knots_v"])]
        for label, res in (("free knots, NURBS (this library)", self.nurbs),
                           ("free knots, B-spline (this library)", self.bspline)):
            out.append((label, res.rss, res.rss / ref["rss"], res.seconds, res.free_knots_u,
                        res.free_knots_v))
        return out


def compare_surface_with_fitpack(u: Any, v: Any, z: Any, n_knots: int | tuple[int, int], *,
                                 seed: Any = None, n_starts: int | None = None,
                                 grid: bool | None = None) -> SurfaceComparison:
    """Fit scalar surface data with free knots (NURBS, B-spline) and by FITPACK on equidistant
    knots, the same counts.

    Parameters
    ----------
    u, v, z : array_like
        As :func:`knotlab.fit_surface` (``z`` scalar).
    n_knots : int or (int, int)
    seed : int, SeedSequence or None
        Both free-knot fits get ``rng=np.random.default_rng(seed)``.
    n_starts : int, optional
        Starts of the multi-start search (default: :func:`knotlab.fit_surface`'s).
    grid : bool, optional
        As for :func:`knotlab.fit_surface`.

    Returns
    -------
    SurfaceComparison
    """
    import time

    from ..fitting.fitpack import fitpack_lsq_surface
    from ..fitting.surface import fit_surface

    kw = {"grid": grid} if n_starts is None else {"grid": grid, "n_starts": n_starts}
    nurbs, bspline = (fit_surface(u, v, z, n_knots=n_knots, rational=r,
                                  rng=np.random.default_rng(seed), **kw) for r in (True, False))
    t0 = time.perf_counter()
    ref = fitpack_lsq_surface(u, v, z, n_knots, grid=nurbs.grid)
    ref["seconds"] = time.perf_counter() - t0
    return SurfaceComparison(nurbs.n_knots, nurbs, bspline, ref)
