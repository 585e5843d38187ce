"""The Free-knot fit tab: data, knots, degree, α and ε; the live fit of a FitModel."""

from __future__ import annotations

from typing import Any

import numpy as np
import panel as pn
import param

from . import plots
from .live import FitPlots
from .models import FitModel
from .views import (
    READOUT_CSS,
    ModelView,
    Throttle,
    hint,
    log_slider,
    readout_html,
    show_message,
    speed_select,
    upload_widget,
)

__all__ = ["FitTab", "FitView", "StreamedFitView"]

PLOT_EVERY = 0.3  # seconds between two updates of the fit plots while running


class StreamedFitView(ModelView):
    """The live part every fit view shares: new states go to the readout at every tick, and
    to the figures (the trace, ``_traces``: a :class:`~dashboard.live.TraceSource`, and
    :meth:`_send_frame`) as often as a :class:`Throttle` of ``PLOT_EVERY`` s allows."""

    PLOT_EVERY = PLOT_EVERY

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._pending: list = []
        self._throttle = Throttle(self.PLOT_EVERY)
        self.model.param.watch(self._reset_plots, "resets")

    def _send_frame(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _update_readout(self) -> None:  # pragma: no cover - abstract
        raise NotImplementedError

    def _idle_tick(self) -> bool:
        """Hook: a tick with no new state (True when it redrew)."""
        return False

    def tick(self) -> bool:
        m = self.model
        new = m.drain()
        if new:
            self._pending.extend(new)
        if not self._pending:
            return self._idle_tick()
        if m.running and not self._throttle.due():
            self._update_readout()
            return True
        chunk = {k: np.asarray([float(getattr(s, k)) for s in self._pending])
                 for k in m.TRACE_KEYS}
        self._pending = []
        with self._throttle, pn.io.hold():
            self._traces.stream(chunk)
            self._send_frame()
        return True

    def _reset_plots(self, *events: Any) -> None:
        self._pending = []
        with pn.io.hold():
            self._traces.clear()
            self._send_frame()


class FitView(StreamedFitView):
    model = param.ClassSelector(class_=FitModel)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model

        self.w_dataset = pn.widgets.Select.from_param(
            m.param.dataset, name="Data", sizing_mode="stretch_width")
        self.w_upload = upload_widget()
        self.w_upload.visible = False
        self.upload_note = pn.pane.HTML(
            "<small>CSV up to 5 MB: a header row, first column t, then one column per "
            "coordinate.</small>", visible=False, margin=(0, 10))
        self.w_noise = pn.widgets.FloatSlider.from_param(
            m.param.noise, name="Noise (synthetic data)", step=0.01, format="0.00",
            sizing_mode="stretch_width")
        self.w_points = pn.widgets.IntSlider.from_param(
            m.param.n_points, name="Samples (synthetic data)", step=5,
            sizing_mode="stretch_width")
        self.w_knots = pn.widgets.IntSlider.from_param(
            m.param.n_knots, name="Interior knots", sizing_mode="stretch_width")
        self.w_auto = pn.widgets.Checkbox.from_param(m.param.auto_knots,
                                                     name="auto number of knots (BIC)")
        self.w_degree = pn.widgets.IntSlider.from_param(
            m.param.degree, name="Degree", sizing_mode="stretch_width")
        self.w_rational = pn.widgets.RadioButtonGroup(
            label="Model", options={"NURBS": True, "B-spline": False}, value=m.rational,
            color="primary", variant="outline", sizing_mode="stretch_width")
        self.w_rational.link(m, value="rational")
        self.w_alpha = log_slider(m, "alpha", "Alpha (order penalty α)", -4, 12, step=0.1)
        self.w_eps = log_slider(m, "eps", "Epsilon (minimum knot gap ε)", -6, -1, step=0.1)
        self.w_strategy = pn.widgets.RadioButtonGroup.from_param(
            m.param.strategy, name="Search", color="primary", variant="outline",
            sizing_mode="stretch_width")
        self.w_seed = pn.widgets.IntInput.from_param(m.param.seed, name="Seed", width=120)
        self.w_speed = speed_select(m)

        self.w_upload.param.watch(self._upload, "value")
        m.param.watch(self._dataset_changed, "dataset")
        self._dataset_changed()

        self.plots = self._traces = FitPlots()
        self.readout = pn.pane.HTML("", sizing_mode="stretch_width", stylesheets=[READOUT_CSS],
                                    min_height=60)
        self._send_frame()
        self._status_changed()

    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Data", margin=(0, 10)),
            self.w_dataset, self.w_upload, self.upload_note, self.w_noise, self.w_points,
            pn.pane.Markdown("### Model", margin=(0, 10)),
            self.w_knots, self.w_auto, self.w_degree, self.w_rational, self.w_alpha,
            hint("Weight of Tail(T), the penalty on knots closer than ε (keeps them "
                 "ordered)."),
            self.w_eps, hint("As a fraction of the parameter domain."),
            self.w_strategy,
            hint("multistart: the best of many starts; equidistant: the paper's single "
                 "start."),
            pn.Row(self.w_seed, self.w_speed),
            pn.Row(self.b_run, self.b_stop, self.b_reset),
            sizing_mode="stretch_width",
        )

    def __panel__(self) -> pn.viewable.Viewable:
        f = self.plots
        pane = dict(sizing_mode="stretch_width")
        return pn.Column(
            pn.Row(self.status, self.readout, sizing_mode="stretch_width"),
            self.message,
            pn.Row(pn.pane.Bokeh(f.fit, **pane), pn.pane.Bokeh(f.rss, **pane, max_width=520),
                   sizing_mode="stretch_width"),
            pn.Row(pn.pane.Bokeh(f.residual, **pane),
                   pn.pane.Bokeh(f.weights, **pane, max_width=520),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )

    def _send_frame(self) -> None:
        m = self.model
        try:
            t, points = m.data
        except (ValueError, TypeError, OSError, ImportError) as exc:
            show_message(self.message, str(exc), "info")
            self.plots.show(None)
            self._update_readout()
            return
        initial = None if m.first is None else m.first.curve
        current = None if m.latest is None else m.latest.curve
        best = None if m.chosen is None else m.chosen.curve
        self.plots.show(plots.fit_frame(t, points, initial, current, best))
        self._update_readout()

    def _update_readout(self) -> None:
        m = self.model
        try:
            t, _ = m.data
        except (ValueError, TypeError, OSError, ImportError):
            self.readout.object = ""  # no data yet (upload chosen, no file)
            return
        r = m.readout()
        fields = [("RSS", r["rss"], "rss-value"), ("best", r["best"], "best-value"),
                  ("Interior knots", r["knots"], "knots-value")]
        if m.chosen_n_knots is not None:
            fields.append(("chosen by BIC", str(m.chosen_n_knots), "bic-value"))
        self.readout.object = readout_html(
            fields, f"iteration <b>{r['iteration']}</b> · start {r['start']} · "
                    f"{r['evaluations']} linear solves · {len(t)} data points")

    def _dataset_changed(self, *events: Any) -> None:
        m = self.model
        self.w_upload.visible = self.upload_note.visible = m.dataset == "upload"
        synthetic = m.dataset == "synthetic"
        self.w_noise.visible = self.w_points.visible = synthetic

    def _load(self, data: bytes, name: str) -> None:
        self.model.load_csv(data, name)


class FitTab(pn.viewable.Viewer):
    """The Free-knot fit tab: the curve fit (:class:`FitView`) or, in surface mode, the
    surface fit (:class:`~dashboard.surface_fit_view.SurfaceFitView`); each keeps its own
    model and run (switching pauses neither)."""

    def __init__(self, **params: Any) -> None:
        from .surface_fit_view import SurfaceFitView

        super().__init__(**params)
        self.curve = FitView()
        self.surface = SurfaceFitView()
        self.w_mode = pn.widgets.RadioButtonGroup(
            label="Fit", options=["Curve", "Surface"], value="Curve", color="primary",
            sizing_mode="stretch_width", css_classes=["fit-mode"])
        # each mode's layout is built once (its panes wrap the views' Bokeh figures)
        self.layouts = {"Curve": (self.curve.controls, self.curve.__panel__()),
                        "Surface": (self.surface.controls, self.surface.__panel__())}
        controls, main = self.layouts["Curve"]
        self._controls = pn.Column(controls, sizing_mode="stretch_width")
        self._main = pn.Column(main, sizing_mode="stretch_width")
        self.w_mode.param.watch(self._mode_changed, "value")

    @property
    def views(self) -> tuple[FitView, Any]:
        return self.curve, self.surface

    @property
    def controls(self) -> pn.Column:
        return pn.Column(self.w_mode, self._controls, sizing_mode="stretch_width")

    def __panel__(self) -> pn.viewable.Viewable:
        return self._main

    def _mode_changed(self, event: Any) -> None:
        controls, main = self.layouts[event.new]
        self._controls.objects = [controls]
        self._main.objects = [main]

    def tick(self) -> bool:
        a, b = self.curve.tick(), self.surface.tick()
        return a or b
