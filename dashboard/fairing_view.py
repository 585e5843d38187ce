"""The Fairing tab: controls, the live curve (or patch) and the traces of a FairingModel."""

from __future__ import annotations

from typing import Any

import numpy as np
import panel as pn
import param

from . import plots
from .live import ShapePlot, TracePlots
from .models import METRIC_LABELS, OWN_SHAPE, FairingModel
from .views import (
    READOUT_CSS,
    ModelView,
    Throttle,
    cooling_slider,
    hint,
    labelled_select,
    log_slider,
    readout_html,
    show_message,
    speed_select,
    text,
    upload_widget,
)

__all__ = ["FairingView"]

HISTORY = 8  # faded earlier states kept in the curve plot
HISTORY_EVERY = 3  # figure updates between two faded snapshots
PLOT_EVERY = 0.2  # seconds between two figure updates while running (at most)


class FairingView(ModelView):
    """Everything the Fairing tab shows; ``tick()`` pushes new states to the plots."""

    model = param.ClassSelector(class_=FairingModel)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model
        self._ticks = 0
        self._pending: list = []
        self._throttle = Throttle(PLOT_EVERY)
        self._history: list[tuple[np.ndarray, np.ndarray]] = []

        # -- controls -------------------------------------------------------------------
        self.w_problem = pn.widgets.Select.from_param(
            m.param.problem, name="Curve or patch", sizing_mode="stretch_width")
        self.w_upload = upload_widget()
        self.w_upload.visible = False
        self.w_metric = labelled_select(
            m, "metric", "Energy to minimise",
            {label: key for key, label in METRIC_LABELS.items()})
        self.w_sampler = pn.widgets.RadioButtonGroup(
            label="Sampler", options={"Metropolis annealing": "metropolis",
                                     "emcee ensemble": "emcee"},
            value=m.sampler, color="primary", variant="outline",
            sizing_mode="stretch_width")
        self.w_sampler.link(m, value="sampler")
        self.w_cooling = cooling_slider(m)
        self.w_t0_auto = pn.widgets.Checkbox.from_param(
            m.param.t0_auto, name="auto: 80 % acceptance")
        self.w_t0 = log_slider(m, "t0", "Initial temperature T0", -2, 4, step=0.05)
        self.t0_hint = hint("High T0: at first almost every move is accepted.")
        self.w_t0.visible = self.t0_hint.visible = not m.t0_auto
        self.t0_note = pn.pane.HTML("", css_classes=["t0-note"], margin=(0, 10))
        self.w_k = log_slider(m, "k", "Boltzmann constant k", -2, 2, step=0.05)
        self.w_tmin = log_slider(m, "t_min_ratio", "Final temperature Tmin (× T0)", -8, -1,
                                 step=0.1)
        self.w_bound = pn.widgets.FloatSlider.from_param(
            m.param.bound, name="Knot bound (max shift)", step=0.05,
            sizing_mode="stretch_width")
        self.w_sweeps = pn.widgets.IntSlider.from_param(
            m.param.sweeps, name="Sweeps per temperature", sizing_mode="stretch_width")
        self.w_move = pn.widgets.RadioButtonGroup.from_param(
            m.param.move, name="Move", sizing_mode="stretch_width")
        # sweeps and the move kind are Metropolis settings: an ensemble has neither
        m.param.watch(self._sampler_settings, "sampler")
        self._sampler_settings()
        self.w_seed = pn.widgets.IntInput.from_param(m.param.seed, name="Seed", width=120)
        self.w_speed = speed_select(m)

        self.w_upload.param.watch(self._upload, "value")
        m.param.watch(self._problem_changed, "problem")
        m.param.watch(self._t0_auto_changed, "t0_auto")
        m.param.watch(self._reset_plots, "resets")

        # -- plots (Bokeh, updated in place: see dashboard.live) ---------------------------
        self.shape_plot = ShapePlot()
        self.trace_plots = TracePlots()
        self.shape_pane = pn.pane.Bokeh(self.shape_plot.figure, sizing_mode="stretch_width",
                                        height=560)
        self.readout = pn.pane.HTML("", sizing_mode="stretch_width", css_classes=["readout-pane"],
                                    stylesheets=[READOUT_CSS], min_height=60)
        tp = self.trace_plots
        self.traces = pn.Column(
            *(pn.pane.Bokeh(f, sizing_mode="stretch_width")
              for f in (tp.energy, tp.temperature, tp.acceptance)),
            sizing_mode="stretch_width",
        )
        self._new_shape_plot()
        self._update_text()
        self._status_changed()

    # -- layout ---------------------------------------------------------------------------
    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Problem", margin=(0, 10)),
            self.w_problem, self.w_upload, self.w_metric, self.w_sampler,
            pn.pane.Markdown("### Annealing", margin=(0, 10)),
            self.w_cooling,
            hint("T ← rate · T every iteration. Further right: slower cooling, "
                 "fairer curve, longer run."),
            self.w_t0_auto, self.t0_note, self.w_t0,
            self.t0_hint,
            self.w_k, hint("A move that raises the energy by ΔE is accepted with "
                           "probability exp(−ΔE / (k·T))."),
            self.w_tmin, hint("The run ends when T falls below Tmin."),
            self.w_bound, self.w_sweeps, self.w_move, pn.Row(self.w_seed, self.w_speed),
            pn.Row(self.b_run, self.b_stop, self.b_reset),
            sizing_mode="stretch_width",
        )

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(
            pn.Row(self.status, self.readout, sizing_mode="stretch_width"),
            self.message,
            pn.Row(pn.Column(self.shape_pane, sizing_mode="stretch_width"),
                   pn.Column(self.traces, sizing_mode="stretch_width", max_width=560),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )

    # -- plots ----------------------------------------------------------------------------
    def _frame(self) -> dict[str, Any]:
        m = self.model
        current = m.current_shape
        if m.is_patch:
            return plots.patch_frame(m.shape, current)
        return plots.curve_frame(m.shape, current, self._history)

    def _new_shape_plot(self) -> None:
        """Show the selected problem: its shape, ranges and title; empty traces."""
        m = self.model
        self._history = []
        self.trace_plots.set_label(m.metric_label)
        try:
            frame = self._frame()
        except (ValueError, TypeError) as exc:
            show_message(self.message, str(exc))
            return
        name = m.problem.split(": ", 1)[-1]
        space = not m.is_patch and m.shape.dim == 3
        title = (f"{name} patch, oblique view: black lines at the knots" if m.is_patch
                 else f"{name}{' (oblique view)' if space else ''}: grey the original, "
                      "black the current curve")
        self.shape_plot.show(frame, m.is_patch, title, space=space)

    # -- events ---------------------------------------------------------------------------
    def tick(self) -> bool:
        """Drain new states: the readout at every tick, the figures as often as
        :class:`Throttle` allows (at most every PLOT_EVERY s; a loaded browser that redraws
        five figures twelve times a second falls behind, and a Stop click waits in its queue)."""
        m = self.model
        new = m.drain()
        if new:
            self._pending.extend(new)
        if not self._pending:
            return False
        if m.running and not self._throttle.due():
            self._update_text()
            return True
        new, self._pending = self._pending, []
        self._ticks += 1
        chunk = {k: np.asarray([float(getattr(s, k)) for s in new]) for k in m.TRACE_KEYS}
        with self._throttle, pn.io.hold():
            self.trace_plots.stream(chunk)
            snap = not m.is_patch and self._ticks % HISTORY_EVERY == 0
            if snap:
                self._history = [*self._history[-(HISTORY - 1):],
                                 plots.curve_xy(m.current_shape)]
            self.shape_plot.update(self._frame(), m.is_patch, history=snap)
            self._update_text()
        return True

    def _update_text(self) -> None:
        m = self.model
        try:
            r = m.readout()
        except (ValueError, TypeError):
            self.readout.object = ""
            return
        knots_label = "Knot vectors" if m.is_patch else "Knot vector"
        fields = [(knots_label, r["knots"], "knots-value"),
                  (m.metric_label, r["energy"], "energy-value"),
                  ("Best", r["best"], "best-value"),
                  ("Original", r["original"], "original-value")]
        line2 = (f"iteration <b class='iteration-value'>{r['iteration']}</b> · "
                 f"T = {text(r['temperature'])} · acceptance {text(r['acceptance'])}"
                 f" · {r['evaluations']} energy evaluations")
        self.readout.object = readout_html(fields, line2)
        if m.t0_auto:
            try:
                t0 = m.t0_used if m.t0_used is not None else m.preview_t0
            except (ValueError, TypeError):
                t0 = None
            note = "" if t0 is None else f"auto picked T0 = <b class='t0-value'>{t0:.4g}</b>"
            self.t0_note.object = f"<span style='color:#1f5fa8'>{note}</span>"
        else:
            self.t0_note.object = ""

    def _status_changed(self, *events: Any) -> None:
        super()._status_changed()
        self._update_text()

    def _reset_plots(self, *events: Any) -> None:
        self._pending = []
        with pn.io.hold():
            self.trace_plots.clear()
            self._new_shape_plot()
            self._update_text()

    def _problem_changed(self, event: Any) -> None:
        self.w_upload.visible = event.new == OWN_SHAPE
        if event.new == OWN_SHAPE and self.model._own_shape is None:
            show_message(self.message, "Upload a shape: JSON {\"control_points\": [[x, y], …], "
                         "\"weights\": […], \"degree\": 3} or CSV with columns x, y[, z][, w].",
                         "info")

    def _sampler_settings(self, *events: Any) -> None:
        metropolis = self.model.sampler == "metropolis"
        self.w_sweeps.disabled = not metropolis
        self.w_move.disabled = not metropolis

    def _t0_auto_changed(self, event: Any) -> None:
        self.w_t0.visible = self.t0_hint.visible = not event.new
        self._update_text()

    def _load(self, data: bytes, name: str) -> None:
        self.model.load_own_shape(data, name)
