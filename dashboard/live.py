"""Live Bokeh figures of the Fairing tab, updated in place from the periodic callback.

Why not HoloViews DynamicMaps here: measured on this 2-core machine, one Buffer/Pipe-driven
DynamicMap update costs about 35 ms of Python (element rebuild, option lookup, a whole-document
model recompute), so the five live plots of the tab allowed only ~2 updates per second and
delayed a Stop click by over a second. Streaming into the figures' ColumnDataSources
(``source.stream`` for the traces, ``source.data = ...`` for the shape) costs about 1 ms each
and keeps the page at >= 10 updates per second. The Free-knot fit tab's figures
(:class:`FitPlots`) are drawn the same way: as four DynamicMaps, one update of a 2000-point fit
took up to 4 s of the event loop on a loaded machine, and Stop waited for it. The views drawn
once per run (compare, sweep) use HoloViews.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from bokeh.models import ColumnDataSource, Label, Legend, LegendItem, Range1d, Span
from bokeh.plotting import figure

from . import plots

__all__ = ["FitPlots", "ShapePlot", "TracePlots", "TraceSource", "rss_figure"]

_FONT = {"axis_label_text_font_size": "15px", "major_label_text_font_size": "13px"}


def _style(fig: Any, title_size: str = "16px") -> Any:
    fig.title.text_font_size = title_size
    for axis in (fig.xaxis, fig.yaxis):
        for k, v in _FONT.items():
            setattr(axis, k, v)
    fig.toolbar.logo = None
    fig.grid.grid_line_alpha = 0.35
    return fig


def _multi(paths: list[tuple[np.ndarray, np.ndarray]]) -> dict[str, list]:
    return {"xs": [np.asarray(x) for x, _ in paths], "ys": [np.asarray(y) for _, y in paths]}


def _comb(comb: dict[str, Any] | None) -> dict[str, np.ndarray]:
    keys = ("x0", "y0", "x1", "y1")
    if comb is None:
        return {k: np.zeros(0) for k in keys}
    return {k: np.asarray(comb[k], dtype=float) for k in keys}


def glyph_data(frame: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The data of every glyph source from a curve frame of :mod:`dashboard.plots` (with its
    curvature comb, ``frame["comb"]``, a :func:`dashboard.plots.comb_frame`, if any)."""
    history = frame.get("history") or []
    n = len(history)
    alpha = [0.08 + 0.35 * (i + 1) / n for i in range(n)]
    comb = _comb(frame.get("comb"))
    return {
        "original": _multi([frame["original"]]),
        "current": _multi([frame["current"]]),
        "net": _multi([frame["control"]]),
        "history": {**_multi(history), "alpha": alpha},
        "control": {"x": np.asarray(frame["control"][0]), "y": np.asarray(frame["control"][1])},
        "borders": {"x": np.asarray(frame["borders"][0]), "y": np.asarray(frame["borders"][1])},
        "comb": comb,
    }


class ShapePlot:
    """The curve with control points ▲, segment borders ■ and its live curvature comb (teeth
    to the convex side, their length proportional to the curvature)."""

    def __init__(self) -> None:
        empty = (np.zeros(0), np.zeros(0))
        self.sources = {k: ColumnDataSource(data=v) for k, v in glyph_data(
            {"original": empty, "current": empty, "control": empty, "borders": empty}).items()}
        self.x_range, self.y_range = Range1d(0, 1), Range1d(0, 1)
        fig = figure(x_range=self.x_range, y_range=self.y_range, match_aspect=True,
                     sizing_mode="stretch_width", height=560, min_width=420,
                     tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="above",
                     x_axis_label="x", y_axis_label="y")
        s = self.sources
        r_teeth = fig.segment("x0", "y0", "x1", "y1", source=s["comb"], line_color=plots.COMB,
                              line_width=1, line_alpha=0.55)
        fig.line("x1", "y1", source=s["comb"], line_color=plots.COMB, line_width=1.5)
        r_orig = fig.multi_line("xs", "ys", source=s["original"], line_color=plots.GREY,
                                line_width=3)
        fig.multi_line("xs", "ys", source=s["history"], line_color=plots.ACCENT, line_width=1.5,
                       line_alpha="alpha")
        fig.multi_line("xs", "ys", source=s["net"], line_color=plots.INK, line_width=1,
                       line_dash="dotted", line_alpha=0.6)
        r_current = fig.multi_line("xs", "ys", source=s["current"], line_color=plots.INK,
                                   line_width=3)
        r_cp = fig.scatter("x", "y", source=s["control"], marker="triangle", size=17,
                           fill_color=plots.INK, line_color=plots.INK)
        r_b = fig.scatter("x", "y", source=s["borders"], marker="square", size=10,
                          fill_color="white", line_color=plots.INK, line_width=2)
        self.legend = Legend(items=[
            LegendItem(label="original", renderers=[r_orig]),
            LegendItem(label="current", renderers=[r_current]),
            LegendItem(label="control points", renderers=[r_cp]),
            LegendItem(label="segment borders", renderers=[r_b]),
            LegendItem(label="curvature comb", renderers=[r_teeth]),
        ], orientation="horizontal", location="center", label_text_font_size="14px")
        fig.add_layout(self.legend, "below")
        self.figure = _style(fig)

    def show(self, frame: dict[str, Any], title: str, space: bool = False) -> None:
        """A new problem: all glyphs, the ranges (curve, control points and comb) and the
        title."""
        data = glyph_data(frame)
        for key, src in self.sources.items():
            src.data = data[key]
        comb = data["comb"]
        xs = np.concatenate([*data["original"]["xs"], data["control"]["x"], comb["x1"]])
        ys = np.concatenate([*data["original"]["ys"], data["control"]["y"], comb["y1"]])
        xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
        wx = float(xs.max() - xs.min()) or 1.0
        wy = float(ys.max() - ys.min()) or 1.0
        self.x_range.start, self.x_range.end = xs.min() - 0.06 * wx, xs.max() + 0.06 * wx
        self.y_range.start, self.y_range.end = ys.min() - 0.1 * wy, ys.max() + 0.1 * wy
        self.figure.title.text = title
        self.figure.xaxis.axis_label = "" if space else "x"  # a projected 3-D view has no
        self.figure.yaxis.axis_label = "" if space else "y"  # x, y axes to name

    def update(self, frame: dict[str, Any], history: bool = False) -> None:
        """A new state: only the glyphs that move (the faded history when ``history``)."""
        data = glyph_data(frame)
        for key in ("current", "borders", "comb") + (("history",) if history else ()):
            self.sources[key].data = data[key]


class TracePlots:
    """Energy (current and best), temperature and acceptance against iteration."""

    KEYS = ("iteration", "energy", "best_energy", "temperature", "acceptance")

    def __init__(self) -> None:
        self.source = ColumnDataSource(data={k: np.zeros(0) for k in self.KEYS})
        common = dict(sizing_mode="stretch_width", toolbar_location=None,
                      x_axis_label="iteration", tools="")
        e = figure(height=240, title="Energy against iteration", **common)
        e.line("iteration", "energy", source=self.source, color=plots.GREY, line_width=1.5,
               legend_label="current")
        e.line("iteration", "best_energy", source=self.source, color=plots.ACCENT,
               line_width=3, legend_label="best")
        e.legend.location = "top_right"
        e.legend.label_text_font_size = "13px"
        t = figure(height=180, title="Temperature T (log scale)", y_axis_type="log", **common)
        t.line("iteration", "temperature", source=self.source, color=plots.WARM, line_width=2.5)
        a = figure(height=180, title="Acceptance rate (dashed: 80 %)", y_range=(0, 1.02),
                   **common)
        a.line("iteration", "acceptance", source=self.source, color="#15803d", line_width=2)
        a.add_layout(Span(location=0.8, dimension="width", line_color=plots.GREY,
                          line_dash="dashed"))
        self.energy, self.temperature, self.acceptance = (_style(f) for f in (e, t, a))
        self.hints = []
        for f in (e, t, a):  # an empty plot has no axes yet: say what will come
            hint = Label(x=10, y=10, x_units="screen", y_units="screen",
                         text="press ▶ Run", text_color=plots.GREY, text_font_size="15px")
            f.add_layout(hint)
            self.hints.append(hint)

    def set_label(self, label: str) -> None:
        self.energy.title.text = f"{label} against iteration"
        self.energy.yaxis.axis_label = label

    def clear(self) -> None:
        self.source.data = {k: np.zeros(0) for k in self.KEYS}
        for hint in self.hints:
            hint.visible = True

    def stream(self, chunk: dict[str, np.ndarray]) -> None:
        if self.hints[0].visible:
            for hint in self.hints:
                hint.visible = False
        self.source.stream({k: chunk[k] for k in self.KEYS})


def _xy(pair: Any) -> dict[str, np.ndarray]:
    if pair is None:
        return {"x": np.zeros(0), "y": np.zeros(0)}
    return {"x": np.asarray(pair[0], dtype=float), "y": np.asarray(pair[1], dtype=float)}


def _knot_lines(knots: Any, lo: float, hi: float) -> dict[str, list]:
    ks = [] if knots is None else [float(k) for k in knots]
    return {"xs": [np.array([k, k]) for k in ks], "ys": [np.array([lo, hi]) for _ in ks]}


def rss_figure(source: ColumnDataSource, height: int = 420) -> Any:
    """RSS (iterate, grey; best, blue) against iteration from ``source``'s ``iteration``,
    ``rss`` and ``best_rss`` columns (log scale); the curve and surface fits stream into it."""
    r = figure(height=height, min_width=300, max_width=520, y_axis_type="log",
               title="RSS against iteration (jumps: a new start)", x_axis_label="iteration",
               y_axis_label="rss", sizing_mode="stretch_width", toolbar_location="above",
               tools="pan,wheel_zoom,box_zoom,reset,save")
    r.line("iteration", "rss", source=source, color=plots.GREY, line_width=1.5,
           legend_label="iterate")
    r.line("iteration", "best_rss", source=source, color=plots.ACCENT, line_width=3,
           legend_label="best")
    r.legend.location = "top_right"
    return _style(r)


class TraceSource:
    """The streamed trace of a fit (``KEYS`` columns) behind :func:`rss_figure`."""

    KEYS = ("iteration", "rss", "best_rss")

    def __init__(self) -> None:
        self.trace = ColumnDataSource(data={k: np.zeros(0) for k in self.KEYS})

    def clear(self) -> None:
        self.trace.data = {k: np.zeros(0) for k in self.KEYS}

    def stream(self, chunk: dict[str, np.ndarray]) -> None:
        self.trace.stream({k: chunk[k] for k in self.KEYS})


class FitPlots(TraceSource):
    """The Free-knot fit tab's four figures, updated in place from a ``plots.fit_frame``:
    data with the initial, current and best fits and the knots; rss against iteration;
    residuals; weights (see the module docstring for why not DynamicMaps)."""

    def __init__(self) -> None:
        super().__init__()
        xy = {"x": np.zeros(0), "y": np.zeros(0)}
        lines = {"xs": [], "ys": []}
        self.src = {k: ColumnDataSource(data=dict(xy)) for k in (
            "data", "initial", "current", "best", "knot_images", "weights")}
        self.src["knots"] = ColumnDataSource(data=dict(lines))
        self.src["res_knots"] = ColumnDataSource(data=dict(lines))
        self.src["residuals"] = ColumnDataSource(data={"x": np.zeros(0), "y": np.zeros(0)})
        common = dict(sizing_mode="stretch_width", toolbar_location="above",
                      tools="pan,wheel_zoom,box_zoom,reset,save")
        s = self.src
        f = figure(height=420, min_width=420, title="Data, initial and current fit",
                   x_axis_label="t", y_axis_label="value", **common)
        f.multi_line("xs", "ys", source=s["knots"], line_color=plots.ACCENT, line_alpha=0.35,
                     line_width=1.5)
        items = [
            ("data", f.scatter("x", "y", source=s["data"], size=5, color=plots.GREY,
                               alpha=0.8)),
            ("initial fit", f.line("x", "y", source=s["initial"], color=plots.WARM,
                                   line_dash="dashed", line_width=2)),
            ("current iterate", f.line("x", "y", source=s["current"], color=plots.INK,
                                       line_width=1.5, alpha=0.7)),
            ("best fit so far", f.line("x", "y", source=s["best"], color=plots.ACCENT,
                                       line_width=3.5)),
            ("knots", f.scatter("x", "y", source=s["knot_images"], marker="square", size=9,
                                fill_color="white", line_color=plots.INK, line_width=2)),
        ]
        f.add_layout(Legend(items=[LegendItem(label=k, renderers=[r]) for k, r in items],
                            location="top_left", label_text_font_size="13px"))
        r = rss_figure(self.trace)
        e = figure(height=220, min_width=420, title="Residuals (vertical lines: knots)",
                   x_axis_label="t", y_axis_label="residual", **common)
        e.multi_line("xs", "ys", source=s["res_knots"], line_color=plots.INK, line_alpha=0.35)
        e.segment(x0="x", y0=0, x1="x", y1="y", source=s["residuals"], color=plots.ACCENT,
                  line_width=2)
        e.add_layout(Span(location=0, dimension="width", line_color=plots.INK, line_width=1))
        w = figure(height=220, min_width=300, max_width=520, y_axis_type="log",
                   title="Weights (log scale)", x_axis_label="control point",
                   y_axis_label="weight", **common)
        w.line("x", "y", source=s["weights"], color=plots.ACCENT, line_width=2)
        w.scatter("x", "y", source=s["weights"], color=plots.INK, size=8)
        w.add_layout(Span(location=1.0, dimension="width", line_color=plots.GREY,
                          line_dash="dashed"))
        self.fit, self.residual, self.weights = (_style(g) for g in (f, e, w))
        self.rss = r

    def show(self, frame: dict[str, Any] | None) -> None:
        """A frame of ``plots.fit_frame`` (None: no data)."""
        frame = frame or {"scalar": True}
        scalar = frame.get("scalar", True)
        n, drawn = frame.get("n_data", 0), frame.get("n_drawn", 0)
        self.fit.title.text = "Data, initial and current fit" + (
            f" (every {-(-n // drawn)}th of {n} points drawn)" if drawn and drawn < n else "")
        self.fit.xaxis.axis_label, self.fit.yaxis.axis_label = (
            ("t", "value") if scalar else ("x", "y"))
        self.residual.yaxis.axis_label = "residual" if scalar else "|residual|"
        new = _xy(frame.get("data"))
        old = self.src["data"].data
        if len(new["x"]) != len(old["x"]) or not (np.array_equal(new["x"], old["x"])
                                                 and np.array_equal(new["y"], old["y"])):
            self.src["data"].data = new  # the data change with the data set only
        for key in ("initial", "current", "best", "knot_images", "residuals"):
            self.src[key].data = _xy(frame.get(key))
        data = self.src["data"].data
        ys = data["y"]
        lo, hi = (float(ys.min()), float(ys.max())) if len(ys) else (0.0, 1.0)
        self.src["knots"].data = _knot_lines(frame.get("knots") if scalar else None, lo, hi)
        r = self.src["residuals"].data["y"]
        top = float(np.abs(r).max()) if len(r) else 1.0
        self.src["res_knots"].data = _knot_lines(frame.get("knots"), -top, top)
        wts = frame.get("weights")
        wts = np.zeros(0) if wts is None else np.asarray(wts, dtype=float)
        self.src["weights"].data = {"x": np.arange(len(wts), dtype=float), "y": wts}
