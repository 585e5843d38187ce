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

__all__ = ["FitPlots", "ShapePlot", "TracePlots"]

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


def glyph_data(frame: dict[str, Any], patch: bool) -> dict[str, dict[str, Any]]:
    """The data of every glyph source from a curve or patch frame of :mod:`dashboard.plots`."""
    if patch:
        def pts(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            return a[:, 0], a[:, 1]

        original = [pts(a) for a in frame["original"]]
        current = [pts(a) for a in frame["current"]]
        knot_lines = [pts(a) for a in frame["borders"]]
        net = [pts(a) for a in frame["net"]]
        history: list = []
        border_pts = (np.zeros(0), np.zeros(0))
    else:
        original = [frame["original"]]
        current = [frame["current"]]
        knot_lines = []
        net = [frame["control"]]
        history = frame.get("history") or []
        border_pts = frame["borders"]
    n = len(history)
    alpha = [0.08 + 0.35 * (i + 1) / n for i in range(n)]
    return {
        "original": _multi(original),
        "current": _multi(current),
        "knot_lines": _multi(knot_lines),
        "net": _multi(net),
        "history": {**_multi(history), "alpha": alpha},
        "control": {"x": np.asarray(frame["control"][0]), "y": np.asarray(frame["control"][1])},
        "borders": {"x": np.asarray(border_pts[0]), "y": np.asarray(border_pts[1])},
    }


class ShapePlot:
    """The curve (or patch wireframe) with control points ▲ and segment borders ■."""

    def __init__(self) -> None:
        self.sources = {k: ColumnDataSource(data=v) for k, v in glyph_data(
            {"original": (np.zeros(0), np.zeros(0)), "current": (np.zeros(0), np.zeros(0)),
             "control": (np.zeros(0), np.zeros(0)), "borders": (np.zeros(0), np.zeros(0))},
            patch=False).items()}
        self.x_range, self.y_range = Range1d(0, 1), Range1d(0, 1)
        fig = figure(x_range=self.x_range, y_range=self.y_range, match_aspect=True,
                     sizing_mode="stretch_width", height=560, min_width=420,
                     tools="pan,wheel_zoom,box_zoom,reset,save", toolbar_location="above",
                     x_axis_label="x", y_axis_label="y")
        s = self.sources
        self.r_orig = r_orig = fig.multi_line("xs", "ys", source=s["original"],
                                              line_color=plots.GREY, line_width=3)
        fig.multi_line("xs", "ys", source=s["history"], line_color=plots.ACCENT, line_width=1.5,
                       line_alpha="alpha")
        self.r_net = fig.multi_line("xs", "ys", source=s["net"], line_color=plots.INK,
                                    line_width=1, line_dash="dotted", line_alpha=0.6)
        self.r_current = fig.multi_line("xs", "ys", source=s["current"], line_color=plots.INK,
                                        line_width=3)
        r_knots = fig.multi_line("xs", "ys", source=s["knot_lines"], line_color=plots.INK,
                                 line_width=2.5)
        self.r_cp = r_cp = fig.scatter("x", "y", source=s["control"], marker="triangle", size=17,
                           fill_color=plots.INK, line_color=plots.INK)
        r_b = fig.scatter("x", "y", source=s["borders"], marker="square", size=10,
                          fill_color="white", line_color=plots.INK, line_width=2)
        self.legend = Legend(items=[
            LegendItem(label="original", renderers=[r_orig]),
            LegendItem(label="current", renderers=[self.r_current]),
            LegendItem(label="control points", renderers=[r_cp]),
            LegendItem(label="segment borders", renderers=[r_b]),
            LegendItem(label="knot lines", renderers=[r_knots]),
        ], orientation="horizontal", location="center", label_text_font_size="14px")
        fig.add_layout(self.legend, "below")
        self.figure = _style(fig)

    def show(self, frame: dict[str, Any], patch: bool, title: str, space: bool = False) -> None:
        """A new problem: all glyphs, the ranges and the title."""
        data = glyph_data(frame, patch)
        for key, src in self.sources.items():
            src.data = data[key]
        xs = np.concatenate([*data["original"]["xs"], data["control"]["x"]])
        ys = np.concatenate([*data["original"]["ys"], data["control"]["y"]])
        wx = float(xs.max() - xs.min()) or 1.0
        wy = float(ys.max() - ys.min()) or 1.0
        self.x_range.start, self.x_range.end = xs.min() - 0.06 * wx, xs.max() + 0.06 * wx
        self.y_range.start, self.y_range.end = ys.min() - 0.1 * wy, ys.max() + 0.1 * wy
        self.figure.title.text = title
        labels = ("original", "current", "control points") + (
            ("knot lines",) if patch else ("segment borders",))
        for item in self.legend.items:
            item.visible = item.label["value"] in labels
        # a patch is a dense wireframe: thinner, lighter lines and smaller points
        self.r_current.glyph.line_width = 1 if patch else 3
        self.r_current.glyph.line_color = plots.ACCENT if patch else plots.INK
        self.r_current.glyph.line_alpha = 0.55 if patch else 1.0
        self.r_orig.glyph.line_width = 1 if patch else 3
        self.r_orig.glyph.line_alpha = 0.45 if patch else 1.0
        self.r_net.glyph.line_alpha = 0.3 if patch else 0.6
        self.r_cp.glyph.size = 9 if patch else 17
        flat = not (patch or space)  # a projected 3-D view has no x, y axes to name
        self.figure.xaxis.axis_label = "x" if flat else ""
        self.figure.yaxis.axis_label = "y" if flat else ""

    def update(self, frame: dict[str, Any], patch: bool, history: bool = False) -> None:
        """A new state: only the glyphs that move (the faded history when ``history``)."""
        data = glyph_data(frame, patch)
        for key in ("current", "borders", "knot_lines") + (("history",) if history else ()):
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


class FitPlots:
    """The Free-knot fit tab's four figures, updated in place from a ``plots.fit_frame``:
    data with the initial, current and best fits and the knots; rss against iteration;
    residuals; weights (see the module docstring for why not DynamicMaps)."""

    KEYS = ("iteration", "rss", "best_rss")

    def __init__(self) -> None:
        xy = {"x": np.zeros(0), "y": np.zeros(0)}
        lines = {"xs": [], "ys": []}
        self.src = {k: ColumnDataSource(data=dict(xy)) for k in (
            "data", "initial", "current", "best", "knot_images", "weights")}
        self.src["knots"] = ColumnDataSource(data=dict(lines))
        self.src["res_knots"] = ColumnDataSource(data=dict(lines))
        self.src["residuals"] = ColumnDataSource(data={"x": np.zeros(0), "y": np.zeros(0)})
        self.trace = ColumnDataSource(data={k: np.zeros(0) for k in self.KEYS})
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
        r = figure(height=420, min_width=300, max_width=520, y_axis_type="log",
                   title="RSS against iteration (jumps: a new start)", x_axis_label="iteration",
                   y_axis_label="rss", **common)
        r.line("iteration", "rss", source=self.trace, color=plots.GREY, line_width=1.5,
               legend_label="iterate")
        r.line("iteration", "best_rss", source=self.trace, color=plots.ACCENT, line_width=3,
               legend_label="best")
        r.legend.location = "top_right"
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
        self.fit, self.rss, self.residual, self.weights = (_style(g) for g in (f, r, e, w))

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

    def clear(self) -> None:
        self.trace.data = {k: np.zeros(0) for k in self.KEYS}

    def stream(self, chunk: dict[str, np.ndarray]) -> None:
        self.trace.stream({k: chunk[k] for k in self.KEYS})
