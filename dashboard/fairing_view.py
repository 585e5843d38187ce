"""The Fairing tab: controls, the live curve with its curvature comb (or the shaded patch),
the traces of a FairingModel, CAD uploads and the download of the faired shape."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import panel as pn
import param

from . import plots, shaded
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
UPLOAD_HINT = ("Upload a shape: a Rhino .3dm or geomdl .json file (pick one of its curves or "
               "surfaces), JSON {\"control_points\": [[x, y], …], \"weights\": […], "
               "\"degree\": 3} or CSV with columns x, y[, z][, w].")


class FairingView(ModelView):
    """Everything the Fairing tab shows; ``tick()`` pushes new states to the plots."""

    model = param.ClassSelector(class_=FairingModel)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model
        self._ticks = 0
        self._pending: list = []
        self._throttle = Throttle(PLOT_EVERY)
        self._patch_due = False  # the shaded patch waits for a tick with no run going
        self._history: list[tuple[np.ndarray, np.ndarray]] = []
        self._comb_scale: float | None = None

        # -- controls -------------------------------------------------------------------
        self.w_problem = pn.widgets.Select.from_param(
            m.param.problem, name="Curve or patch", sizing_mode="stretch_width")
        self.w_upload = upload_widget()
        self.w_upload.visible = False
        self.w_pick = pn.widgets.Select(label="Curve or surface of the file", options=[],
                                        visible=False, sizing_mode="stretch_width",
                                        css_classes=["cad-pick"])
        self.w_pick.param.watch(self._picked, "value")
        self.cad_note = pn.pane.HTML("", visible=False, margin=(0, 10),
                                     css_classes=["cad-note"])
        self.w_download = pn.widgets.FileDownload(
            callback=self._faired_file, filename=m.download_name, label="Download faired shape",
            color="primary", sizing_mode="stretch_width", css_classes=["shape-download"])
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
        self.w_colour = pn.widgets.RadioButtonGroup(
            label="Colour", options=shaded.PATCH_COLOURS, value="mean", color="primary",
            variant="outline", css_classes=["patch-colour"])
        self.w_colour.param.watch(self._recolour, "value")
        self.patch_pane = pn.pane.Plotly(None, sizing_mode="stretch_width", height=560,
                                         config={"displaylogo": False, "responsive": True},
                                         css_classes=["patch-view"])
        self.patch_box = pn.Column(
            pn.Row(self.w_colour, hint("The shaded view is redrawn when a run pauses or ends.")),
            self.patch_pane, visible=False, sizing_mode="stretch_width")
        # (shown and hidden through a Column: Panel's Bokeh pane fails on its own visible)
        self.curve_box = pn.Column(self.shape_pane, sizing_mode="stretch_width")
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
            self.w_problem, self.w_upload, self.w_pick, self.cad_note, self.w_metric,
            self.w_sampler,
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
            self.w_download,
            sizing_mode="stretch_width",
        )

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(
            pn.Row(self.status, self.readout, sizing_mode="stretch_width"),
            self.message,
            pn.Row(pn.Column(self.curve_box, self.patch_box, sizing_mode="stretch_width"),
                   pn.Column(self.traces, sizing_mode="stretch_width", max_width=560),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )

    # -- plots ----------------------------------------------------------------------------
    def _frame(self) -> dict[str, Any]:
        """The curve frame of the current state, with its comb on the problem's scale."""
        m = self.model
        frame = plots.curve_frame(m.shape, m.current_shape, self._history)
        comb = plots.comb_frame(m.current_shape, self._comb_scale)
        self._comb_scale = comb["scale"]
        frame["comb"] = comb
        return frame

    def _patch_figure(self) -> Any:
        m = self.model
        it = 0 if m.latest is None else m.latest.iteration  # the state drawn, as the readout
        return shaded.patch_view(m.shape, m.current_shape, self.w_colour.value,
                                 title=f"{m.shape_name}, iteration {it}: drag to rotate; "
                                       "black: knot lines")

    def _new_shape_plot(self) -> None:
        """Show the selected problem: its shape, ranges and title; empty traces."""
        m = self.model
        self._history = []
        self._comb_scale = None
        self.trace_plots.set_label(m.metric_label)
        try:
            patch = m.is_patch
            if not patch:
                frame = self._frame()
        except (ValueError, TypeError) as exc:
            show_message(self.message, str(exc))
            self._download_state()
            return
        self.curve_box.visible = not patch
        self.patch_box.visible = patch
        if patch:
            self._patch_due = True  # drawn by the next tick, in a message of its own
        else:
            self._comb_scale = frame["comb"]["scale"]
            cp = m.shape.control_points
            space = m.shape.dim == 3 and bool(np.ptp(cp[:, 2]) > 0)  # not a curve in z = 0
            self.shape_plot.show(frame, f"{m.shape_name}{' (oblique view)' if space else ''}: "
                                        "original grey, current black, curvature comb blue",
                                 space=space)
        self._download_state()

    def _draw_patch(self) -> bool:
        """Draw the shaded patch when it is due and no state is in flight (True when drawn).

        Not at every state: a WebGL render of the two views took 6-15 s in the headless
        chromium of the browser tests (software GL, load 5-8; a GPU takes milliseconds), and
        renders queued behind each other would delay everything the page shows, Stop included.
        So the patch is drawn for a new problem, a new colouring, and when a run pauses or ends;
        the readout and the traces stream live meanwhile."""
        m = self.model
        if not (self._patch_due and self.patch_box.visible) or m.running or not m.wait(0):
            return False
        self._patch_due = False
        self.patch_pane.object = self._patch_figure()
        return True

    def _recolour(self, *events: Any) -> None:
        if self.patch_box.visible:
            self.patch_pane.object = self._patch_figure()

    # -- events ---------------------------------------------------------------------------
    def tick(self) -> bool:
        """Drain new states: the readout at every tick, the figures as often as
        :class:`Throttle` allows (at most every PLOT_EVERY s; a loaded browser that redraws
        five figures twelve times a second falls behind, and a Stop click waits in its queue)."""
        m = self.model
        new = m.drain()
        if new:
            self._pending.extend(new)
        shown = self._stream() if self._pending else False
        return self._draw_patch() or shown  # the patch after the text: it renders slowly

    def _stream(self) -> bool:
        m = self.model
        if m.running and not self._throttle.due():
            self._update_text()
            return True
        new, self._pending = self._pending, []
        self._ticks += 1
        chunk = {k: np.asarray([float(getattr(s, k)) for s in new]) for k in m.TRACE_KEYS}
        with self._throttle, pn.io.hold():
            self.trace_plots.stream(chunk)
            if not m.is_patch:
                snap = self._ticks % HISTORY_EVERY == 0
                if snap:
                    self._history = [*self._history[-(HISTORY - 1):],
                                     plots.curve_xy(m.current_shape)]
                self.shape_plot.update(self._frame(), history=snap)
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
        if not self.model.running:
            self._patch_due = True  # paused or over: the patch as it stands (next tick)

    def _reset_plots(self, *events: Any) -> None:
        self._pending = []
        with pn.io.hold():
            self.trace_plots.clear()
            self._new_shape_plot()
            self._update_text()

    def _problem_changed(self, event: Any) -> None:
        own = event.new == OWN_SHAPE
        self.w_upload.visible = own
        self._show_picks()
        if own and self.model.own_shape_file is None:
            show_message(self.message, UPLOAD_HINT, "info")

    def _show_picks(self) -> None:
        """The pick list and note of an uploaded CAD file (hidden for other problems)."""
        m = self.model
        picks = m.cad_objects if m.problem == OWN_SHAPE else {}
        self.w_pick.options = list(picks)
        if picks and self.w_pick.value != m.own_object:
            self.w_pick.value = m.own_object
        self.w_pick.visible = bool(picks)
        self.cad_note.object = f"<small>{text(m.cad_summary)}</small>" if picks else ""
        self.cad_note.visible = bool(picks)

    def _picked(self, event: Any) -> None:
        m = self.model
        if event.new is not None and event.new != m.own_object:
            m.own_object = event.new  # a new problem: the model resets (see Runner)

    def _download_state(self) -> None:
        """The download button: the file name of the selected problem, or disabled (and the
        reason as its tooltip) when the shape cannot go into a .3dm."""
        m = self.model
        try:
            problem = m.download_problem
        except (ValueError, TypeError):  # no shape yet (an upload is awaited)
            problem = "no shape yet"
        self.w_download.filename = m.download_name
        self.w_download.disabled = bool(problem)
        self.w_download.description = (
            f"Not available: {problem}" if problem else
            "A .3dm of the fairest shape so far (from an uploaded .3dm: the whole file, the "
            "picked object with its new knots).")

    def _faired_file(self) -> io.BytesIO:
        """The FileDownload callback: :meth:`dashboard.models.FairingModel.faired_file`."""
        return io.BytesIO(self.model.faired_file())

    def _sampler_settings(self, *events: Any) -> None:
        metropolis = self.model.sampler == "metropolis"
        self.w_sweeps.disabled = not metropolis
        self.w_move.disabled = not metropolis

    def _t0_auto_changed(self, event: Any) -> None:
        self.w_t0.visible = self.t0_hint.visible = not event.new
        self._update_text()

    def _load(self, data: bytes, name: str) -> None:
        self.model.load_own_shape(data, name)
        self._show_picks()
