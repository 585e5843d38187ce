"""Plotly figures of the dashboard (drawn by Panel's Plotly pane; plotly.js comes from the
app's own server, as Panel bundles it): the shaded patch of the Fairing tab and the fitted
surface of the Free-knot fit tab's surface mode. Drawing only: every number comes from
knotlab (``evaluate``, :func:`knotlab.report.cad_figures.patch_figure`).

Both figures set ``uirevision``: plotly.js then keeps the user's camera (a rotation, a zoom)
when the figure is replaced by the next state's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import knotlab as kl

from .plots import ACCENT, INK, thin

__all__ = ["PATCH_COLOURS", "patch_view", "surface_fit_figure"]

#: The patch view's colourings (knotlab.report.cad_figures.patch_figure's ``color``).
PATCH_COLOURS = {"mean curvature": "mean", "Gaussian curvature": "gaussian",
                 "zebra stripes": "zebra"}
PATCH_GRID = 60  # grid points along a patch's longer direction (at most 10 per span)
SURFACE_GRID = 41  # grid points per direction of the fitted surface


def _spans(knots: np.ndarray, degree: int, n: int) -> int:
    return max(1, len(np.unique(knots[degree:n + 1])) - 1)


def patch_view(original: kl.NurbsSurface, current: kl.NurbsSurface, color: str = "mean",
               title: str = "") -> Any:
    """The current patch, shaded and coloured by ``color`` (``"mean"``, ``"gaussian"`` or
    ``"zebra"``), knot lines in black; rotatable.

    The right-hand view of :func:`knotlab.report.cad_figures.patch_figure` (the report's
    before/after figure: the colour scale and the zebra lights are those of the pair, so the
    colours compare with the original's), alone: one WebGL scene, half the render of two
    (see :meth:`dashboard.fairing_view.FairingView._draw_patch`); without the figure's own
    colour buttons (the tab's control chooses); at most :data:`PATCH_GRID` points a side.
    """
    import plotly.graph_objects as go

    from knotlab.report.cad_figures import patch_figure

    spans = max(_spans(current.knots_u, current.degree_u, current.shape[0]),
                _spans(current.knots_v, current.degree_v, current.shape[1]))
    per_span = int(np.clip(PATCH_GRID // spans, 2, 10))
    pair = patch_figure(original, current, title, color=color, per_span=per_span,
                        labels=("original", "current"))
    traces = [t for t in pair.data if t.scene == "scene2"]
    for t in traces:
        t.scene = "scene"
    fig = go.Figure(traces)
    scene = pair.layout.scene2.to_plotly_json()
    scene.pop("domain", None)
    fig.update_layout(scene=scene, title=title or None, uirevision="patch", height=560,
                      margin=dict(l=0, r=0, t=50 if title else 10, b=0), showlegend=False)
    fig.update_scenes(uirevision="patch", camera=dict(eye=dict(x=1.6, y=1.6, z=1.3)))
    return fig


def _graph(surface: kl.NurbsSurface, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Points ``(len(u), len(v), 3)`` of the surface on the grid ``u x v``: a height field
    ``z(u, v)`` as its graph ``(u, v, z)``, a 3-D surface as is."""
    p = np.asarray(surface.evaluate(u, v), dtype=float)
    if p.shape[-1] == 3:
        return p
    uu, vv = np.meshgrid(u, v, indexing="ij")
    return np.stack([uu, vv, p[..., 0]], axis=-1)


def _knot_paths(surface: kl.NurbsSurface, n: int = SURFACE_GRID) -> np.ndarray:
    """The iso-lines at the interior knots, one NaN-broken polyline ``(k, 3)``."""
    (u0, u1), (v0, v1) = surface.domain
    nu, nv = surface.shape
    ku = np.unique(surface.knots_u[surface.degree_u + 1:nu])
    kv = np.unique(surface.knots_v[surface.degree_v + 1:nv])
    gap = np.full((1, 3), np.nan)
    lines = [np.concatenate([row, gap]) for row in _graph(surface, ku, np.linspace(v0, v1, n))]
    cols = _graph(surface, np.linspace(u0, u1, n), kv)
    lines += [np.concatenate([cols[:, j], gap]) for j in range(len(kv))]
    return np.concatenate(lines) if lines else np.zeros((0, 3))


def surface_fit_figure(data: tuple[np.ndarray, np.ndarray, np.ndarray, bool],
                       surface: kl.NurbsSurface | None, title: str = "") -> Any:
    """Data points (at most :data:`dashboard.plots.MAX_MARKERS`), the fitted surface and its
    knot lines, in one rotatable 3-D scene.

    Parameters
    ----------
    data : (u, v, z, grid)
        :attr:`dashboard.models.SurfaceFitModel.data` (a height field ``z``).
    surface : NurbsSurface or None
        The fit to draw (None: the data alone).
    """
    import plotly.graph_objects as go

    u, v, z, grid = data
    if grid:
        uu, vv = np.meshgrid(u, v, indexing="ij")
        pts = np.column_stack([uu.ravel(), vv.ravel(), np.asarray(z).reshape(uu.size, -1)[:, 0]])
    else:
        pts = np.column_stack([u, v, np.asarray(z).reshape(len(u), -1)[:, 0]])
    pts = pts[thin(len(pts))]
    traces = [go.Scatter3d(x=pts[:, 0], y=pts[:, 1], z=pts[:, 2], mode="markers", name="data",
                           marker=dict(size=2.5, color=INK, opacity=0.8))]
    if surface is not None:
        (u0, u1), (v0, v1) = surface.domain
        s = _graph(surface, np.linspace(u0, u1, SURFACE_GRID), np.linspace(v0, v1, SURFACE_GRID))
        traces.append(go.Surface(x=s[..., 0], y=s[..., 1], z=s[..., 2], name="fit",
                                 colorscale=[[0, "#c6dbef"], [1, ACCENT]], opacity=0.85,
                                 showscale=False, showlegend=True, hoverinfo="skip"))
        k = _knot_paths(surface)
        traces.append(go.Scatter3d(x=k[:, 0], y=k[:, 1], z=k[:, 2], mode="lines",
                                   name="knot lines", line=dict(color=INK, width=3),
                                   hoverinfo="skip"))
    fig = go.Figure(traces)
    fig.update_layout(title=title or None, height=560, uirevision="fit",
                      margin=dict(l=0, r=0, t=50 if title else 10, b=0),
                      legend=dict(orientation="h", y=0.02),
                      scene=dict(xaxis_title="u", yaxis_title="v", zaxis_title="z",
                                 aspectmode="cube", uirevision="fit",
                                 camera=dict(eye=dict(x=1.5, y=-1.5, z=1.1))))
    return fig
