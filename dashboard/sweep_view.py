"""The Sweep explorer tab: a small grid of fairing runs (or a sweep CSV), as a heat map.

The runs are :func:`knotlab.experiments.sweep.sweep_iter` in this process, one row per state
of a :class:`dashboard.experiments.SweepModel` (so the heat map fills in as they come);
the table is :func:`knotlab.experiments.sweep.sweep_pivot`.
"""

from __future__ import annotations

from typing import Any

import holoviews as hv
import numpy as np
import panel as pn
import param

from .experiments import SweepModel
from .views import (
    PLOT_OPTS,
    ModelView,
    Throttle,
    show_message,
    text,
    upload_widget,
)

__all__ = ["SweepView"]

HEATMAP_EVERY = 1.0  # seconds between two heat maps while a sweep runs (a whole new figure)


class SweepView(ModelView):
    model = param.ClassSelector(class_=SweepModel)
    RUN_LABEL = "▶ Sweep"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model
        self.w_problem = pn.widgets.Select.from_param(m.param.problem, name="Curve",
                                                      sizing_mode="stretch_width")
        self.w_x = pn.widgets.Select.from_param(m.param.x, name="Across (x)",
                                                sizing_mode="stretch_width")
        self.w_y = pn.widgets.Select.from_param(m.param.y, name="Down (y)",
                                                sizing_mode="stretch_width")
        self.w_seeds = pn.widgets.IntSlider.from_param(m.param.seeds, name="Seeds per cell",
                                                       sizing_mode="stretch_width")
        self.w_value = pn.widgets.Select.from_param(m.param.value, name="Colour shows",
                                                    sizing_mode="stretch_width")
        self.w_upload = upload_widget()
        self.w_upload.param.watch(self._upload, "value")
        self.progress = pn.pane.HTML("", margin=(12, 10), css_classes=["sweep-progress"])
        self.plot = pn.pane.HoloViews(self._heatmap(), sizing_mode="stretch_width",
                                      min_height=460, linked_axes=False)
        self.table = pn.pane.DataFrame(None, sizing_mode="stretch_width")
        m.param.watch(self._redraw, ["value", "x", "y", "resets"])
        self._pending = False
        self._throttle = Throttle(HEATMAP_EVERY)
        self._status_changed()

    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Parameter sweep", margin=(0, 10)),
            self.w_problem, self.w_x, self.w_y, self.w_seeds, self.w_value,
            pn.Row(self.b_run, self.b_stop, self.b_reset),
            pn.pane.HTML("<small>…or a results CSV of <code>knotlab sweep --out</code>:"
                         "</small>", margin=(4, 10)),
            self.w_upload, sizing_mode="stretch_width")

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(
            pn.Row(self.status, self.progress, pn.pane.Markdown(
                "Every cell is a fairing run (averaged over the seeds) with the two "
                "parameters of its row and column; the others at their defaults.",
                sizing_mode="stretch_width"), sizing_mode="stretch_width"),
            self.message, self.plot, self.table, sizing_mode="stretch_width")

    def _heatmap(self) -> hv.HeatMap:
        m = self.model
        piv = None
        try:
            piv = m.pivot()
        except ValueError as exc:
            show_message(self.message, str(exc))
        rows = []
        if piv is not None:
            for yv in piv.index:
                for xv in piv.columns:
                    rows.append((str(xv), str(yv), float(piv.loc[yv, xv])))
        hm = hv.HeatMap(rows, [m.x, m.y], m.value)
        vals = np.array([v for _, _, v in rows if np.isfinite(v)])
        lo, hi = (vals.min(), vals.max()) if vals.size else (0.0, 1.0)

        def labels(dark: bool) -> hv.Labels:
            # viridis_r: low values light (black text), high values dark (white text)
            pick = [(a, b, f"{v:.4g}") for a, b, v in rows if np.isfinite(v)
                    and ((v - lo) / ((hi - lo) or 1.0) > 0.55) == dark]
            return hv.Labels(pick, [m.x, m.y], "text").opts(
                text_color="white" if dark else "black", text_font_size="13pt")

        return (hm.opts(cmap="viridis_r", colorbar=True, tools=["hover"])
                * labels(False) * labels(True)).opts(
            responsive=True, min_height=460, title=f"Mean {m.value} over the seeds",
            **PLOT_OPTS)

    def _show_progress(self) -> None:
        m = self.model
        self.progress.object = (
            f"<b class='runs-done'>{m.n_states}</b> of {m.n_runs} runs" if m.rows is not None
            else text(f"from {m.uploaded_name}") if m.uploaded is not None else "")

    def _redraw(self, *events: Any) -> None:
        m = self.model
        self._show_progress()
        self.plot.object = self._heatmap()
        try:
            piv = m.pivot()
        except ValueError:
            piv = None
        self.table.object = None if piv is None else piv.round(3)

    def tick(self) -> bool:
        """New rows: the count at once; the heat map as often as :class:`Throttle` allows (a
        HoloViews redraw costs tens of ms, seconds under load), and when the run pauses."""
        if self.model.drain():
            self._pending = True
            self._show_progress()
        if not self._pending or (self.model.running and not self._throttle.due()):
            return False
        self._pending = False
        with self._throttle:
            self._redraw()
        return True

    def _load(self, data: bytes, name: str) -> None:
        self.model.load_csv(data, name)

    def _upload(self, event: Any) -> bool:
        if not super()._upload(event):
            return False
        self._redraw()
        return True
