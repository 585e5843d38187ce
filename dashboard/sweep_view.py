"""The Sweep explorer tab: a small grid of fairing runs (or a sweep CSV), as a heat map.

The runs are :func:`knotlab.experiments.sweep.sweep` in this process (``workers=0``) on a
worker thread;
the table is :func:`knotlab.experiments.sweep.sweep_pivot`.
"""

from __future__ import annotations

import os
import tempfile
import threading
from typing import Any

import holoviews as hv
import numpy as np
import panel as pn
import param

from .models import MAX_UPLOAD_BYTES, _shape_labels
from .views import PLOT_OPTS, ModelView, message_pane, show_message, status_badge

__all__ = ["SweepModel", "SweepView"]

AXES = {
    "cooling": [0.99, 0.995, 0.998, 0.999],
    "k": [0.25, 0.5, 1.0, 2.0, 4.0],
    "bound": [0.1, 0.2, 0.3, 0.4, 0.5],
}
VALUES = ["energy", "evaluations", "seconds", "iterations"]


class SweepModel(param.Parameterized):
    """A grid of two fairing parameters times seeds, run with knotlab.sweep."""

    problem = param.Selector(default="Curve: wave", objects=["Curve: wave"])
    x = param.Selector(default="cooling", objects=list(AXES))
    y = param.Selector(default="bound", objects=list(AXES))
    seeds = param.Integer(default=2, bounds=(1, 5))
    value = param.Selector(default="energy", objects=VALUES)
    status = param.Selector(default="idle", objects=["idle", "running", "finished", "error"])
    message = param.String(default="")
    done = param.Integer(default=0)

    def __init__(self, **params: Any) -> None:
        labels = [lb for lb in _shape_labels() if lb.startswith("Curve")]
        problem = params.pop("problem", labels[0])
        super().__init__(**params)
        self.param.problem.objects = labels
        self.problem = problem
        self.axes = {k: list(v) for k, v in AXES.items()}  # the values of each grid axis
        self.table: Any = None
        self._result: Any = None
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def grid(self) -> dict[str, Any]:
        if self.x == self.y:
            raise ValueError(f"choose two different parameters, got {self.x} twice")
        return {"shape": self.problem.split(": ", 1)[1], self.x: self.axes[self.x],
                self.y: self.axes[self.y]}

    def start(self) -> None:
        if self.status == "running":
            return
        try:
            grid = self.grid()
        except ValueError as exc:
            self.message, self.status = str(exc), "error"
            return
        self.message, self.status = "", "running"
        self._thread = threading.Thread(target=self._work, args=(grid, int(self.seeds)),
                                        daemon=True, name="knotlab-sweep")
        self._thread.start()

    def _work(self, grid: dict[str, Any], seeds: int) -> None:
        from knotlab.experiments.sweep import sweep

        try:
            out: Any = sweep(grid, task="fair", seeds=seeds, workers=0)
        except Exception as exc:  # shown in the page
            out = exc
        with self._lock:
            self._result = out

    def load_csv(self, data: bytes, filename: str) -> None:
        """A sweep's results CSV (``knotlab sweep --out``); raises ValueError."""
        from knotlab.experiments.sweep import read_results

        if len(data) > MAX_UPLOAD_BYTES:
            raise ValueError(f"{filename}: larger than the 5 MB limit")
        fd, path = tempfile.mkstemp(suffix=".csv")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            df = read_results(path)
        finally:
            os.unlink(path)
        axes = [c for c in AXES if c in df.columns and df[c].nunique() > 1]
        if len(axes) < 2:
            raise ValueError(f"{filename}: needs two varied parameters among {list(AXES)}")
        self.table = df
        self.x, self.y = axes[0], axes[1]
        self.status = "finished"
        self.done += 1

    def poll(self) -> bool:
        with self._lock:
            out, self._result = self._result, None
        if out is None:
            return False
        if isinstance(out, Exception):
            self.message, self.status = f"{type(out).__name__}: {out}", "error"
            return True
        self.table = out
        self.status = "finished"
        self.done += 1
        return True

    def wait(self, timeout: float = 120.0) -> bool:
        if self._thread is not None:
            self._thread.join(timeout)
        return self.poll()

    def pivot(self) -> Any:
        from knotlab.experiments.sweep import sweep_pivot

        if self.table is None:
            return None
        return sweep_pivot(self.table, self.x, self.y, self.value)


class SweepView(ModelView):
    model = param.ClassSelector(class_=SweepModel)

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
        self.w_upload = pn.widgets.FileInput(accept=".csv", sizing_mode="stretch_width")
        self.b_run = pn.widgets.Button(label="▶ Run sweep", color="primary", width=140)
        self.b_run.on_click(lambda e: m.start())
        self.w_upload.param.watch(self._upload, "value")
        self.message = message_pane()
        self.status = pn.pane.HTML(status_badge(m.status), margin=(12, 10))
        self.plot = pn.pane.HoloViews(self._heatmap(), sizing_mode="stretch_width",
                                      min_height=460, linked_axes=False)
        self.table = pn.pane.DataFrame(None, sizing_mode="stretch_width")
        m.param.watch(self._status_changed, ["status", "message"])
        m.param.watch(self._redraw, ["value", "x", "y"])

    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Parameter sweep", margin=(0, 10)),
            self.w_problem, self.w_x, self.w_y, self.w_seeds, self.w_value, self.b_run,
            pn.pane.HTML("<small>…or a results CSV of <code>knotlab sweep --out</code>:"
                         "</small>", margin=(4, 10)),
            self.w_upload, sizing_mode="stretch_width")

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(
            pn.Row(self.status, pn.pane.Markdown(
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

    def _redraw(self, *events: Any) -> None:
        m = self.model
        self.plot.object = self._heatmap()
        try:
            piv = m.pivot()
        except ValueError:
            piv = None
        self.table.object = None if piv is None else piv.round(3)

    def tick(self) -> bool:
        if not self.model.poll():
            return False
        self._redraw()
        return True

    def _status_changed(self, *events: Any) -> None:
        m = self.model
        self.status.object = status_badge(m.status)
        self.b_run.disabled = m.status == "running"
        show_message(self.message, m.message, "danger")

    def _upload(self, event: Any) -> None:
        if not event.new:
            return
        try:
            self.model.load_csv(event.new, self.w_upload.filename or "sweep.csv")
        except (ValueError, OSError) as exc:
            show_message(self.message, f"Could not use the file: {exc}")
            return
        show_message(self.message, "")
        self._redraw()
