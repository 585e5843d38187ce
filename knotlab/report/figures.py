"""Bokeh figures for :mod:`knotlab.report.build` (private; bokeh is imported by the caller lazily).

Every function takes plain knotlab values and arrays and returns a Bokeh model; nothing here
computes an optimisation.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

GREY, BLACK = "#9a9a9a", "#111111"
PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b")


def _figure(title: str, width: int = 330, height: int = 280, **kw: Any):
    from bokeh.plotting import figure

    kw.setdefault("tools", "pan,wheel_zoom,box_zoom,reset,save")
    fig = figure(title=title, width=width, height=height, **kw)
    fig.toolbar.logo = None
    return fig


def project(points: np.ndarray) -> np.ndarray:
    """2-D drawing coordinates of 1-, 2- or 3-D points, shape ``(..., 2)``.

    3-D points get a cabinet projection ``(x + z/2 cos 40°, y + z/2 sin 40°)``; 1-D points (a
    scalar function) are drawn against their index.
    """
    p = np.asarray(points, dtype=float)
    if p.shape[-1] == 1:
        idx = np.broadcast_to(np.arange(p.shape[-2], dtype=float)[:, None], p.shape)
        return np.concatenate([idx, p], axis=-1)
    if p.shape[-1] == 2:
        return p
    a = np.deg2rad(40.0)
    x = p[..., 0] + 0.5 * p[..., 2] * np.cos(a)
    y = p[..., 1] + 0.5 * p[..., 2] * np.sin(a)
    return np.stack([x, y], axis=-1)


def curve_before_after(before, after, title: str, n: int = 400):
    """The paper's Figure 6: original curve grey, improved black, control points as triangles."""
    fig = _figure(title, match_aspect=True)
    u0 = np.linspace(*before.domain, n)
    u1 = np.linspace(*after.domain, n)
    if before.dim == 1:  # a scalar function: plot against the parameter
        a = np.column_stack([u0, before.evaluate(u0)[:, 0]])
        b = np.column_stack([u1, after.evaluate(u1)[:, 0]])
        ctrl = None
    else:
        a, b = project(before.evaluate(u0)), project(after.evaluate(u1))
        ctrl = project(before.control_points)
    if ctrl is not None:
        fig.line(ctrl[:, 0], ctrl[:, 1], color="#cccccc", line_dash="dashed")
        fig.scatter(ctrl[:, 0], ctrl[:, 1], marker="triangle", size=9, color=BLACK,
                    fill_alpha=0.2, legend_label="control points")
    fig.line(a[:, 0], a[:, 1], color=GREY, line_width=3, legend_label="original")
    fig.line(b[:, 0], b[:, 1], color=BLACK, line_width=1.5, legend_label="improved")
    fig.legend.location = "top_left"
    fig.legend.label_text_font_size = "8pt"
    fig.legend.background_fill_alpha = 0.6
    return fig


def _span_grid(knots: np.ndarray, per_span: int) -> np.ndarray:
    edges = np.unique(np.asarray(knots, dtype=float))
    pieces = [np.linspace(a, b, per_span + 1)[:-1] for a, b in itertools.pairwise(edges)]
    return np.concatenate([*pieces, edges[-1:]])


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cross = np.linalg.norm(np.cross(a, b), axis=-1)
    return np.degrees(np.arctan2(cross, np.sum(a * b, axis=-1)))


def turning_map(surface, tessellation: int = 5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where a patch bends: the normal turning at each facet of its tessellation.

    The patch is tessellated like the ``"curvature"`` metric (``tessellation`` points per
    knot span in u and v); each quad's normal is the cross product of its diagonals, and a
    facet's value is the mean angle (degrees) between its normal and its neighbours'.

    Returns
    -------
    u_edges : ndarray, shape (nu + 1,)
    v_edges : ndarray, shape (nv + 1,)
    values : ndarray, shape (nu, nv)
    """
    u = _span_grid(surface.knots_u, tessellation)
    v = _span_grid(surface.knots_v, tessellation)
    p = surface.evaluate(u, v)
    if p.shape[-1] == 2:
        p = np.concatenate([p, np.zeros((*p.shape[:-1], 1))], axis=-1)
    d1 = p[1:, 1:] - p[:-1, :-1]
    d2 = p[:-1, 1:] - p[1:, :-1]
    n = np.cross(d1, d2)
    total = np.zeros(n.shape[:2])
    count = np.zeros(n.shape[:2])
    for axis in (0, 1):
        a = n[1:] if axis == 0 else n[:, 1:]
        b = n[:-1] if axis == 0 else n[:, :-1]
        ang = _angle(a, b)
        sl_hi = (slice(1, None), slice(None)) if axis == 0 else (slice(None), slice(1, None))
        sl_lo = (slice(None, -1), slice(None)) if axis == 0 else (slice(None), slice(None, -1))
        total[sl_hi] += ang
        total[sl_lo] += ang
        count[sl_hi] += 1
        count[sl_lo] += 1
    return u, v, total / np.maximum(count, 1)


def _map_pair(maps, labels, title: str, unit: str, tooltip: tuple[str, str]):
    """Two cell maps ``(u edges, v edges, values[, (u knots, v knots)])`` side by side on one
    colour scale (the 99th percentile saturates), the knots as white lines."""
    from bokeh.layouts import row
    from bokeh.models import ColorBar, ColumnDataSource, LinearColorMapper

    allv = np.concatenate([m[2].ravel() for m in maps])
    hi = float(np.percentile(allv, 99)) if allv.size else 1.0
    mapper = LinearColorMapper(palette="Viridis256", low=0.0, high=max(hi, 1e-9))
    figs = []
    for m, label in zip(maps, labels, strict=True):
        u, v, val = m[:3]
        uu0, vv0 = np.meshgrid(u[:-1], v[:-1], indexing="ij")
        uu1, vv1 = np.meshgrid(u[1:], v[1:], indexing="ij")
        src = ColumnDataSource({"l": uu0.ravel(), "r": uu1.ravel(), "b": vv0.ravel(),
                                "t": vv1.ravel(), "val": val.ravel()})
        fig = _figure(f"{title}: {label}", width=250, height=230, x_axis_label="u",
                      y_axis_label="v", tools="hover,save", tooltips=[tooltip])
        fig.quad(left="l", right="r", bottom="b", top="t", source=src, line_color=None,
                 fill_color={"field": "val", "transform": mapper})
        if len(m) > 3:  # knot lines
            ku, kv = m[3]
            fig.segment(x0=list(ku), x1=list(ku), y0=[v[0]] * len(ku), y1=[v[-1]] * len(ku),
                        color="white", line_alpha=0.8)
            fig.segment(x0=[u[0]] * len(kv), x1=[u[-1]] * len(kv), y0=list(kv), y1=list(kv),
                        color="white", line_alpha=0.8)
        fig.x_range.range_padding = fig.y_range.range_padding = 0
        figs.append(fig)
    figs[-1].add_layout(ColorBar(color_mapper=mapper, width=8, title=unit), "right")
    figs[-1].width += 60
    return row(*figs)


def turning_pair(before, after, title: str):
    """The :func:`turning_map` of the original and the improved patch, one colour scale."""
    return _map_pair([turning_map(before), turning_map(after)], ("original", "improved"),
                     title, "deg", ("turning", "@val{0.00}°"))


def _edges(x: np.ndarray) -> np.ndarray:
    """Cell edges around grid values ``x`` (midpoints, the ends extended)."""
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[x[0]], mid, [x[-1]]])


def residual_pair(u: np.ndarray, v: np.ndarray, z: np.ndarray, surfaces: Mapping[str, Any],
                  title: str):
    """``|S(u_i, v_j) - z_ij|`` on a grid for two (scalar) surfaces, one colour scale, their
    knot lines in white: where each fit misses the data."""
    maps = []
    for s in surfaces.values():
        res = np.abs(s.evaluate(u, v)[..., 0] - z)
        maps.append((_edges(u), _edges(v), res, s.interior_knots))
    return _map_pair(maps, tuple(surfaces), title, "|residual|", ("|residual|", "@val{0.0000}"))


def fit_figure(t: np.ndarray, points: np.ndarray, curves: Mapping[str, Any], title: str,
               knots: Mapping[str, np.ndarray] | None = None):
    """Data as dots, each fitted curve as a line; knot positions as ticks along the bottom."""
    from bokeh.models import Span

    fig = _figure(title, width=520, height=320)
    pts = np.asarray(points, dtype=float)
    scalar = pts.ndim == 1 or pts.shape[1] == 1
    if scalar:
        fig.scatter(t, pts.reshape(-1), size=5, color="#555555", legend_label="data")
    else:
        fig.scatter(pts[:, 0], pts[:, 1], size=5, color="#555555", legend_label="data")
    for i, (label, curve) in enumerate(curves.items()):
        color = BLACK if i == 0 else PALETTE[i % len(PALETTE)]
        dash = "solid" if i == 0 else "dashed"
        u = np.linspace(*curve.domain, 600)
        y = curve.evaluate(u)
        if scalar:
            fig.line(u, y[:, 0], color=color, line_dash=dash, line_width=2, legend_label=label)
        else:
            fig.line(y[:, 0], y[:, 1], color=color, line_dash=dash, line_width=2,
                     legend_label=label)
    if knots and scalar:
        for i, ks in enumerate(knots.values()):
            color = BLACK if i == 0 else PALETTE[i % len(PALETTE)]
            for k in np.asarray(ks, dtype=float):
                fig.add_layout(Span(location=float(k), dimension="height", line_color=color,
                                    line_alpha=0.35, line_dash="dotted" if i else "solid"))
    fig.legend.location = "top_left"
    fig.legend.label_text_font_size = "8pt"
    fig.legend.background_fill_alpha = 0.6
    return fig


def traces_figure(traces: Mapping[str, Sequence[Mapping[str, np.ndarray]]], title: str,
                  x: str = "n_evaluations", y: str = "best_energy"):
    """Best energy against evaluations, one colour per sampler, one line per seed."""
    fig = _figure(title, width=520, height=320, x_axis_label=x.replace("_", " "),
                  y_axis_label=y.replace("_", " "))
    for i, (label, runs) in enumerate(traces.items()):
        color = PALETTE[i % len(PALETTE)]
        for j, tr in enumerate(runs):
            if x not in tr or y not in tr:
                continue
            kw = {"legend_label": label} if j == 0 else {}
            fig.line(np.asarray(tr[x], float), np.asarray(tr[y], float), color=color,
                     alpha=0.7, **kw)
    if fig.legend:
        fig.legend.location = "top_right"
        fig.legend.label_text_font_size = "8pt"
    return fig


def _label(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def heatmap(pivot, title: str, value: str):
    """A pivot table (rows ``y``, columns ``x``) as coloured cells labelled with their values."""
    from bokeh.models import ColorBar, ColumnDataSource, LinearColorMapper

    xs = [_label(c) for c in pivot.columns]
    ys = [_label(i) for i in pivot.index]
    vals = pivot.to_numpy(dtype=float)
    cx, cy, cv, ct = [], [], [], []
    for i, yl in enumerate(ys):
        for j, xl in enumerate(xs):
            cx.append(xl)
            cy.append(yl)
            cv.append(vals[i, j])
            ct.append("" if np.isnan(vals[i, j]) else f"{vals[i, j]:.4g}")
    finite = vals[np.isfinite(vals)]
    lo, hi = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    span = hi - lo if hi > lo else 1.0
    # dark text on the light (yellow) end of Viridis, white on the dark end
    tc = ["black" if np.isfinite(v) and (v - lo) / span > 0.6 else "white" for v in cv]
    mapper = LinearColorMapper(palette="Viridis256", low=lo, high=hi if hi > lo else lo + 1,
                               nan_color="#eeeeee")
    src = ColumnDataSource({"x": cx, "y": cy, "v": cv, "t": ct, "tc": tc})
    fig = _figure(title, width=max(300, 90 * len(xs) + 120), height=max(220, 45 * len(ys) + 90),
                  x_range=xs, y_range=ys, x_axis_label=pivot.columns.name,
                  y_axis_label=pivot.index.name, tools="hover,save",
                  tooltips=[(value, "@v{0.0000}")])
    fig.rect("x", "y", 1, 1, source=src, fill_color={"field": "v", "transform": mapper},
             line_color="white")
    fig.text("x", "y", text="t", source=src, text_align="center", text_baseline="middle",
             text_font_size="8pt", text_color="tc")
    fig.add_layout(ColorBar(color_mapper=mapper, width=8, title=value), "right")
    fig.grid.visible = False
    return fig
