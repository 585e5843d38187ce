"""The pictures designers judge fairness by, as Plotly figures (plotly imported lazily).

* :func:`comb_figure` -- curvature combs (porcupine plots), before and after, one tooth scale;
* :func:`curvature_figure` -- curvature against arc length, before and after, knots marked;
* :func:`patch_figure` -- shaded patches the reader can rotate, coloured by mean or Gaussian
  curvature, or zebra stripes (buttons switch between them), before and after, one colour
  scale, the two views' cameras kept together.

Each takes plain knotlab shapes and returns a ``plotly.graph_objects.Figure`` (the dashboard's
Plotly pane shows it as is). :func:`figure_html` turns one into an HTML fragment and
:func:`plotly_script` gives plotly.js itself as one inline ``<script>``: a page that includes
it once opens offline. :func:`standalone_html` is a whole page of figures.
"""

from __future__ import annotations

from collections.abc import Sequence
from html import escape
from typing import Any

import numpy as np

from ..geometry import curvature as C
from ..geometry.nurbs import NurbsCurve, NurbsSurface

__all__ = ["comb_figure", "curvature_figure", "figure_html", "patch_figure", "plotly_script",
           "standalone_html"]

GREY, BLACK, RED, BLUE = "#9a9a9a", "#111111", "#d62728", "#1f77b4"
_CONFIG = {"displaylogo": False, "responsive": True}
_LABELS = ("original", "improved")


def _go():
    try:
        import plotly.graph_objects as go
    except ImportError:
        raise ImportError("the CAD figures need plotly: pip install plotly (or "
                          "'knotlab[app]')") from None
    return go


def _check_pair(before: Any, after: Any, kind: type) -> None:
    for name, shape in (("before", before), ("after", after)):
        if not isinstance(shape, kind):
            raise TypeError(f"{name} must be a {kind.__name__}, got {type(shape).__name__}")


# --------------------------------------------------------------------------------------------
# curves
# --------------------------------------------------------------------------------------------
def _segments(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Line segments a_i -> b_i as one polyline broken by NaN rows (one trace for all)."""
    gap = np.full_like(a, np.nan)
    return np.stack([a, b, gap], axis=1).reshape(-1, a.shape[1])


def comb_figure(before: NurbsCurve, after: NurbsCurve, title: str = "", *,
                per_span: int = 16):
    """Curvature combs of a curve before and after fairing, side by side.

    Teeth point to the convex side (:func:`knotlab.geometry.curvature.comb`), both combs on
    one scale (the longest tooth of either is 20 % of the curve's size); squares mark the
    knots (segment borders). 3-D curves are drawn in rotatable 3-D scenes.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    from plotly.subplots import make_subplots

    _check_pair(before, after, NurbsCurve)
    combs = [C.comb(c, per_span=per_span, scale=1.0) for c in (before, after)]
    kappa = np.concatenate([cb.curvature for cb in combs])
    scale = C.comb_scale(before, kappa)
    combs = [C.comb(c, per_span=per_span, scale=scale) if scale > 0 else cb
             for c, cb in zip((before, after), combs, strict=True)]
    three_d = combs[0].points.shape[1] == 3
    spec = {"type": "scene"} if three_d else {"type": "xy"}
    fig = make_subplots(rows=1, cols=2, specs=[[spec, spec]], subplot_titles=_LABELS,
                        horizontal_spacing=0.06)
    for col, (shape, cb) in enumerate(zip((before, after), combs, strict=True), start=1):
        teeth = _segments(cb.points, cb.tips)
        knots = np.unique(shape.knots[shape.degree:shape.n_basis + 1])
        kp = _points_at(shape, knots)
        traces = [
            (teeth, dict(mode="lines", line=dict(color=BLUE, width=1), name="teeth",
                         hoverinfo="skip")),
            (cb.tips, dict(mode="lines", line=dict(color=BLUE, width=1.5), name="comb",
                           text=[f"κ = {k:.4g}" for k in cb.curvature], hoverinfo="text")),
            (cb.points, dict(mode="lines", line=dict(color=BLACK, width=3), name="curve",
                             hoverinfo="skip")),
            (kp, dict(mode="markers", marker=dict(symbol="square", size=6 if three_d else 8,
                                                  color=BLACK), name="knots")),
        ]
        for xyz, kw in traces:
            if three_d:
                tr = go.Scatter3d(x=xyz[:, 0], y=xyz[:, 1], z=xyz[:, 2], showlegend=col == 1,
                                  legendgroup=kw["name"], **kw)
            else:
                tr = go.Scatter(x=xyz[:, 0], y=xyz[:, 1], showlegend=col == 1,
                                legendgroup=kw["name"], **kw)
            fig.add_trace(tr, row=1, col=col)
    if three_d:
        fig.update_scenes(aspectmode="data")
    else:
        fig.update_yaxes(scaleanchor="x", row=1, col=1)
        fig.update_yaxes(scaleanchor="x2", row=1, col=2)
    fig.update_layout(title=title or None, height=420, margin=dict(l=10, r=10, t=60, b=10),
                      template="plotly_white", legend=dict(orientation="h", y=-0.05))
    return fig


def _points_at(shape: NurbsCurve, u: np.ndarray) -> np.ndarray:
    """Curve points at ``u``; a scalar function as its graph ``(u, f(u))``."""
    p = shape.evaluate(u)
    return np.column_stack([u, p[:, 0]]) if shape.dim == 1 else p


def curvature_figure(before: NurbsCurve, after: NurbsCurve, title: str = "", *,
                     per_span: int = 32):
    """Curvature against arc length, before (grey) and after (black), knots as squares.

    Planar curves and scalar functions show the signed curvature, 3-D curves ``|K|``.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    go = _go()
    _check_pair(before, after, NurbsCurve)
    fig = go.Figure()
    for shape, label, color, width in ((before, _LABELS[0], GREY, 3.5),
                                       (after, _LABELS[1], BLACK, 1.5)):
        _, s, kappa = C.curvature_profile(shape, per_span=per_span)
        knots = np.unique(shape.knots[shape.degree:shape.n_basis + 1])
        fig.add_trace(go.Scatter(x=s, y=kappa, mode="lines", name=label,
                                 line=dict(color=color, width=width)))
        fig.add_trace(go.Scatter(x=C.arc_length(shape, knots),
                                 y=C.curvature(shape, knots), mode="markers",
                                 name=f"{label}: knots", marker=dict(symbol="square",
                                                                     color=color, size=7)))
    signed = before.dim <= 2
    fig.update_layout(title=title or None, height=320, template="plotly_white",
                      xaxis_title="arc length", margin=dict(l=10, r=10, t=50, b=10),
                      yaxis_title="signed curvature κ" if signed else "curvature |κ|")
    return fig


# --------------------------------------------------------------------------------------------
# patches
# --------------------------------------------------------------------------------------------
# diverging scales with a grey (not white) zero, so that flat parts still look shaded
_MODES = {
    "mean": ("mean curvature H", [[0, "#2b59c3"], [0.5, "#d9d9d9"], [1, "#c0392b"]]),
    "gaussian": ("Gaussian curvature K", [[0, "#1b9e77"], [0.5, "#d9d9d9"], [1, "#d95f02"]]),
    # sin(stripes * phase) coloured black below 0, white above: Plotly interpolates the value
    # across each facet before the colour lookup, so the stripe edges stay sharp
    "zebra": ("zebra stripes", [[0, "#111111"], [0.5, "#111111"], [0.5, "#f4f4f4"],
                                [1, "#f4f4f4"]]),
}
_VIEW = np.array([1.0, 1.0, 1.0])  # the direction of Plotly's first camera eye


def _patch_values(shape: NurbsSurface, per_span: int) -> dict[str, Any]:
    u = C.sample_params(shape.knots_u, shape.degree_u, per_span)
    v = C.sample_params(shape.knots_v, shape.degree_v, per_span)
    sc = C.surface_curvature(shape, u, v)
    return {"points": sc.points, "mean": sc.mean, "gaussian": sc.gaussian,
            "normals": sc.normals, "u": u, "v": v}


def _light_axis(normals: np.ndarray) -> np.ndarray:
    """Line lights across the eye's reflection of the mean normal (``view x n``): the
    reflected rays then sweep across the lights, not along them."""
    n = np.nanmean(normals.reshape(-1, 3), axis=0)
    axis = np.cross(_VIEW, n)
    if not np.linalg.norm(axis) > 1e-6 * np.linalg.norm(n):
        axis = np.cross(_VIEW, [0.0, 0.0, 1.0])
    return axis


def _symmetric_range(values: Sequence[np.ndarray]) -> float:
    allv = np.concatenate([np.ravel(v) for v in values])
    allv = np.abs(allv[np.isfinite(allv)])
    top = float(np.percentile(allv, 95)) if allv.size else 1.0  # spikes saturate
    return top if top > 0 else 1.0


def _knot_lines(shape: NurbsSurface, data: dict[str, Any]) -> np.ndarray:
    """The isoparametric lines at the knots (the span borders) as one NaN-broken polyline."""
    pts = data["points"]
    u, v = data["u"], data["v"]
    lines = []
    for k in np.unique(shape.knots_u[shape.degree_u:shape.shape[0] + 1]):
        lines.append(pts[int(np.argmin(np.abs(u - k)))])
    for k in np.unique(shape.knots_v[shape.degree_v:shape.shape[1] + 1]):
        lines.append(pts[:, int(np.argmin(np.abs(v - k)))])
    gap = np.full((1, pts.shape[-1]), np.nan)
    return np.concatenate([np.concatenate([line, gap]) for line in lines])


def patch_figure(before: NurbsSurface, after: NurbsSurface, title: str = "", *,
                 color: str = "mean", per_span: int = 10, stripes: int = 16,
                 labels: tuple[str, str] = _LABELS):
    """Shaded patches before and after fairing that the reader can rotate.

    Parameters
    ----------
    before, after : NurbsSurface
        3-D patches (or height fields, drawn as their graphs).
    title : str, optional
    color : {"mean", "gaussian", "zebra"}, optional
        What colours the patches first; buttons in the figure switch between the three. Mean
        and Gaussian curvature share one colour scale across both patches, symmetric about 0.
    per_span : int, optional
        Grid points per knot span in u and v (default 10); black lines mark the span borders.
    stripes : int, optional
        Zebra stripe pairs per turn (:func:`knotlab.geometry.curvature.zebra`): the eye along
        (1, 1, 1), the camera's first view; line lights across the eye's reflection of the
        original patch's mean normal, the same for both patches.
    labels : (str, str), optional
        The two views' titles (default "original", "improved").

    Returns
    -------
    plotly.graph_objects.Figure
        Two 3-D scenes; the page script of :func:`figure_html` turns them together.
    """
    go = _go()
    from plotly.subplots import make_subplots

    from .._checks import choice

    _check_pair(before, after, NurbsSurface)
    color = choice("color", color, tuple(_MODES))
    data = [_patch_values(s, per_span) for s in (before, after)]
    axis = _light_axis(data[0]["normals"])  # one light for both: the stripes compare
    for d in data:
        phase, _ = C.zebra(d["normals"], view=_VIEW, axis=axis, stripes=stripes)
        d["zebra"] = np.sin(stripes * phase)
    ranges = {m: _symmetric_range([d[m] for d in data]) for m in ("mean", "gaussian")}
    ranges["zebra"] = 1.0
    fig = make_subplots(rows=1, cols=2, specs=[[{"type": "scene"}, {"type": "scene"}]],
                        subplot_titles=labels, horizontal_spacing=0.02)

    def style(mode: str) -> dict[str, Any]:
        label, scale = _MODES[mode]
        lo, hi = (-1.0, 1.0) if mode == "zebra" else (-ranges[mode], ranges[mode])
        return {"colorscale": scale, "cmin": lo, "cmax": hi, "label": label}

    first = style(color)
    for col, (shape, d) in enumerate(zip((before, after), data, strict=True), start=1):
        p = d["points"]
        fig.add_trace(go.Surface(
            x=p[..., 0], y=p[..., 1], z=p[..., 2], surfacecolor=d[color],
            colorscale=first["colorscale"], cmin=first["cmin"], cmax=first["cmax"],
            showscale=col == 2, colorbar=dict(title=dict(text=first["label"]), len=0.8),
            lighting=dict(ambient=0.45, diffuse=0.55, specular=0.1, roughness=0.8,
                          fresnel=0.05),
            hovertemplate="H=%{customdata[0]:.4g}<br>K=%{customdata[1]:.4g}<extra></extra>",
            customdata=np.stack([d["mean"], d["gaussian"]], axis=-1), name=labels[col - 1]),
            row=1, col=col)
        lines = _knot_lines(shape, d)
        fig.add_trace(go.Scatter3d(x=lines[:, 0], y=lines[:, 1], z=lines[:, 2], mode="lines",
                                   line=dict(color=BLACK, width=2), hoverinfo="skip",
                                   name="knot lines", showlegend=False), row=1, col=col)
    buttons = []
    for mode in _MODES:
        s = style(mode)
        buttons.append(dict(label=mode if mode != "gaussian" else "Gaussian", method="restyle",
                            args=[{"surfacecolor": [data[0][mode], data[1][mode]],
                                   "colorscale": [s["colorscale"]] * 2, "cmin": [s["cmin"]] * 2,
                                   "cmax": [s["cmax"]] * 2,
                                   "colorbar.title.text": [s["label"]] * 2}, [0, 2]]))
    fig.update_scenes(aspectmode="data", camera=dict(eye=dict(x=1.25, y=1.25, z=1.25)))
    fig.update_layout(
        title=title or None, height=460, margin=dict(l=0, r=0, t=60, b=0),
        updatemenus=[dict(type="buttons", direction="right", x=0.5, y=1.14, xanchor="center",
                          buttons=buttons, active=list(_MODES).index(color), showactive=True)])
    return fig


# --------------------------------------------------------------------------------------------
# HTML
# --------------------------------------------------------------------------------------------
_SYNC = """
(function(){var gd=document.getElementById('{plot_id}');if(!gd||!gd.on)return;
var busy=false;gd.on('plotly_relayout',function(ev){if(busy)return;
var c=ev['scene.camera'],d=ev['scene2.camera'];if(!c&&!d)return;
busy=true;var u=c?{'scene2.camera':c}:{'scene.camera':d};
Plotly.relayout(gd,u).then(function(){busy=false;},function(){busy=false;});});})();
"""


def plotly_script() -> str:
    """plotly.js as one inline ``<script>`` (include it once per page, before the figures)."""
    from plotly.offline import get_plotlyjs

    return f'<script type="text/javascript">{get_plotlyjs()}</script>'


def figure_html(fig, *, div_id: str | None = None) -> str:
    """One figure as an HTML fragment (a ``<div>`` and its script, no plotly.js: see
    :func:`plotly_script`). Two 3-D scenes turn together."""
    import plotly.io as pio

    two_scenes = "scene2" in fig.layout and fig.layout.scene2 is not None
    return pio.to_html(fig, full_html=False, include_plotlyjs=False, config=_CONFIG,
                       div_id=div_id, post_script=_SYNC if two_scenes else None)


def standalone_html(figures: Sequence[Any], title: str = "knotlab") -> str:
    """A whole page of figures with plotly.js inline: it opens offline."""
    body = "\n".join(f"<figure>{figure_html(f)}</figure>" for f in figures)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{escape(title)}</title>{plotly_script()}</head><body>"
            f"<h1>{escape(title)}</h1>{body}</body></html>\n")
