"""Drawing: knotlab objects in, arrays and HoloViews elements out (no optimisation numerics).

The frames (``curve_frame``, ``comb_frame``, ``fit_frame``) sample a shape with the knotlab
API (``evaluate``) into plain arrays; :mod:`dashboard.live` draws them with Bokeh;
``quantile_elements`` are the Compare tab's HoloViews elements. The style
follows the fairing paper's Figures 4 and 6: control points as big black triangles, the
images of the knots (segment borders) as small squares, the original curve grey and the
current one black, earlier states fading.
"""

from __future__ import annotations

from typing import Any

import holoviews as hv
import numpy as np

import knotlab as kl
from knotlab.report.figures import project as report_project

hv.extension("bokeh", logo=False)

__all__ = [
    "comb_frame",
    "curve_frame",
    "curve_xy",
    "fit_frame",
    "project",
    "quantile_elements",
]

INK = "#111111"
GREY = "#9a9a9a"
ACCENT = "#1f5fa8"
WARM = "#c2410c"
COMB = "#2a7ab0"
FONT = {"title": 15, "labels": 14, "xticks": 12, "yticks": 12, "legend": 12}
N_SAMPLES = 240
MAX_SAMPLES = 4000  # samples of a curve with very many segments
MAX_MARKERS = 2000  # markers (data, control points, borders) drawn; more: every k-th


def thin(n: int, limit: int = MAX_MARKERS) -> slice:
    """Every k-th of ``n`` items, so that at most ``limit`` are drawn (a 100 000-row upload
    must not cost the browser 100 000 markers at every update)."""
    return slice(None, None, max(1, -(-n // limit)))


def project(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Screen ``(x, y)`` of points ``(m, dim)`` or ``(m,)``: the report's projection
    (:func:`knotlab.report.figures.project`, one for the app and its report), as two arrays."""
    p = np.asarray(points, dtype=float)
    xy = report_project(p[:, None] if p.ndim == 1 else p)
    return xy[:, 0], xy[:, 1]


def _samples(domain: tuple[float, float], n: int = N_SAMPLES) -> np.ndarray:
    return np.linspace(domain[0], domain[1], n)


def _border_params(knots: np.ndarray, domain: tuple[float, float]) -> np.ndarray:
    k = np.unique(np.asarray(knots))
    return k[(k >= domain[0]) & (k <= domain[1])]


def curve_xy(curve: kl.NurbsCurve) -> tuple[np.ndarray, np.ndarray]:
    """The curve sampled finely enough for its segments (8 points each, 240 to 4000)."""
    n = int(np.clip(8 * len(curve.interior_knots) + 8, N_SAMPLES, MAX_SAMPLES))
    return project(curve.evaluate(_samples(curve.domain, n)))


def curve_frame(original: kl.NurbsCurve, current: kl.NurbsCurve,
                history: list[tuple[np.ndarray, np.ndarray]] | None = None) -> dict[str, Any]:
    """Everything the curve plot draws, as arrays (markers thinned, see :func:`thin`)."""
    cp = np.asarray(current.control_points)
    cx, cy = project(cp[thin(len(cp))])
    borders = _border_params(current.knots, current.domain)
    kx, ky = project(current.evaluate(borders[thin(len(borders))]))
    return {
        "original": curve_xy(original),
        "current": curve_xy(current),
        "history": list(history or []),
        "control": (cx, cy),
        "borders": (kx, ky),
    }


COMB_TEETH = 1200  # teeth of a live comb (about; per span at most 16, at least 2)


def comb_frame(curve: kl.NurbsCurve, scale: float | None = None) -> dict[str, Any]:
    """The curvature comb of ``curve`` (:func:`knotlab.geometry.curvature.comb`) as drawn:
    teeth from the curve ``(x0, y0)`` to the comb's outline ``(x1, y1)``, projected like the
    curve; ``scale`` the tooth length per unit
    curvature (None: the comb's own, longest tooth 20 % of the curve's size) and the one used
    in ``frame["scale"]`` (give it back to keep the teeth comparable while a run streams).
    A scalar function (drawn against its index) has no comb: empty arrays."""
    from knotlab.geometry import curvature as KC

    empty = np.zeros(0)
    if curve.dim == 1:
        return {"x0": empty, "y0": empty, "x1": empty, "y1": empty, "scale": scale}
    spans = max(1, len(np.unique(curve.interior_knots)) + 1)
    per_span = int(np.clip(COMB_TEETH // spans, 2, 16))
    cb = KC.comb(curve, per_span=per_span, scale=scale or None)
    keep = thin(len(cb.u))
    x0, y0 = project(cb.points[keep])
    x1, y1 = project(cb.tips[keep])
    return {"x0": x0, "y0": y0, "x1": x1, "y1": y1, "scale": cb.scale}


# ------------------------------------------------------------------------------------------
# fit
# ------------------------------------------------------------------------------------------
def _as_2d(points: np.ndarray) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    return p[:, None] if p.ndim == 1 else p


def fit_frame(t: np.ndarray, points: np.ndarray, initial: kl.NurbsCurve | None,
              current: kl.NurbsCurve | None, best: kl.NurbsCurve | None = None
              ) -> dict[str, Any]:
    """Data, the initial, current and best fits, the knots on the axis, the residuals.

    Knots, residuals and weights are those of ``best`` (the fit so far), or of ``current``.
    Data and residuals are drawn at every k-th point of a large data set (:func:`thin`);
    ``frame["n_data"]``, ``frame["n_drawn"]`` say how many.
    """
    t = np.asarray(t, dtype=float)
    p = _as_2d(points)
    scalar = p.shape[1] == 1
    frame: dict[str, Any] = {"scalar": scalar, "n_data": len(t)}
    keep = thin(len(t))
    t, p = t[keep], p[keep]
    frame["n_drawn"] = len(t)
    frame["data"] = (t, p[:, 0]) if scalar else (p[:, 0], p[:, 1])

    def line(c: kl.NurbsCurve | None) -> tuple[np.ndarray, np.ndarray] | None:
        if c is None:
            return None
        u = _samples(c.domain)
        y = _as_2d(c.evaluate(u))
        return (u, y[:, 0]) if scalar else (y[:, 0], y[:, 1])

    frame["initial"] = line(initial)
    frame["current"] = line(current)
    frame["best"] = line(best)
    current = best if best is not None else current
    if current is not None:
        interior = np.asarray(current.interior_knots)
        frame["knots"] = interior
        y = _as_2d(current.evaluate(interior)) if len(interior) else np.zeros((0, p.shape[1]))
        frame["knot_images"] = (interior, y[:, 0]) if scalar else (y[:, 0], y[:, 1])
        tt = np.clip(t, *current.domain)
        r = p - _as_2d(current.evaluate(tt))
        frame["residuals"] = (t, r[:, 0] if scalar else np.linalg.norm(r, axis=1))
        frame["weights"] = np.asarray(current.weights, dtype=float)
    return frame


def quantile_elements(traces: Any, colours: dict[str, str]) -> list[hv.Element]:
    """Median (line) and quartile band of best energy against evaluations, one per sampler.

    ``traces`` is ``df.attrs["traces"]`` of
    :func:`knotlab.experiments.compare.compare_samplers`; the
    quantiles come from :func:`knotlab.experiments.compare.trace_quantiles`.
    """
    from knotlab.experiments.compare import trace_quantiles

    out: list[hv.Element] = []
    q = trace_quantiles(traces, n_grid=120)
    for name, g in q.groupby("sampler", sort=False):
        colour = colours.get(str(name), INK)
        x = g["n_evaluations"].to_numpy(float)
        out.append(hv.Area((x, g["q25"].to_numpy(float), g["q75"].to_numpy(float)),
                           "energy evaluations", ["best energy", "q75"],
                           label=f"{name}: quartiles").opts(color=colour, alpha=0.2,
                                                             line_alpha=0))
        out.append(hv.Curve((x, g["median"].to_numpy(float)), "energy evaluations",
                            "best energy", label=f"{name}: median").opts(color=colour,
                                                                        line_width=3.5))
    return out

