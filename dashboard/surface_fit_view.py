"""The surface mode of the Free-knot fit tab: Franke's function or an uploaded ``u, v, z`` CSV,
fitted by :func:`knotlab.fit_surface_states` (a :class:`~dashboard.models.SurfaceFitModel`);
the data as points, the fitted surface with its knot lines (Plotly, rotatable), rss live."""

from __future__ import annotations

from typing import Any

import panel as pn
import param

from . import shaded
from .fit_view import StreamedFitView
from .live import TraceSource, rss_figure
from .models import SurfaceFitModel
from .views import (
    READOUT_CSS,
    Throttle,
    hint,
    log_slider,
    readout_html,
    show_message,
    speed_select,
    upload_widget,
)

__all__ = ["SurfaceFitView"]

PLOT_EVERY = 0.6  # seconds between two updates of the rss trace while running (at most)
#: Seconds between two redraws of the 3-D view while running (at most). A WebGL render took
#: 4-7 s in the headless chromium of the browser tests (software GL, load 5-8; a GPU takes
#: milliseconds): renders queued behind each other would delay all the page shows, Stop too.
VIEW_EVERY = 8.0


class SurfaceFitView(StreamedFitView):
    """Controls, readout, the 3-D view and the rss trace of a surface fit (its states drawn
    as the curve fit's: :class:`~dashboard.fit_view.StreamedFitView`)."""

    PLOT_EVERY = PLOT_EVERY
    model = param.ClassSelector(class_=SurfaceFitModel)

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model
        wide = dict(sizing_mode="stretch_width")
        self.w_dataset = pn.widgets.Select.from_param(m.param.dataset, name="Data", **wide)
        self.w_upload = upload_widget()
        self.upload_note = pn.pane.HTML(
            "<small>CSV up to 5 MB: a header row, then columns u, v, z (x, y, z); rows that "
            "hold every (u, v) pair of a grid once are fitted as gridded data.</small>",
            margin=(0, 10))
        self.w_grid = pn.widgets.IntSlider.from_param(m.param.n_grid,
                                                      name="Grid points per axis", **wide)
        self.w_scattered = pn.widgets.IntSlider.from_param(
            m.param.n_scattered, name="Scattered points", step=10, **wide)
        self.w_noise = pn.widgets.FloatSlider.from_param(m.param.noise, name="Noise", step=0.005,
                                                         format="0.000", **wide)
        self.w_knots_u = pn.widgets.IntSlider.from_param(m.param.n_knots_u,
                                                         name="Interior knots in u", **wide)
        self.w_knots_v = pn.widgets.IntSlider.from_param(m.param.n_knots_v,
                                                         name="Interior knots in v", **wide)
        self.w_degree = pn.widgets.IntSlider.from_param(m.param.degree, name="Degree (u and v)",
                                                        **wide)
        self.w_rational = pn.widgets.RadioButtonGroup(
            label="Model", options={"NURBS": True, "B-spline": False}, value=m.rational,
            color="primary", variant="outline", **wide)
        self.w_rational.link(m, value="rational")
        self.w_alpha = log_slider(m, "alpha", "Alpha (order penalty α)", -4, 12, step=0.1)
        self.w_eps = log_slider(m, "eps", "Epsilon (minimum knot gap ε)", -6, -1, step=0.1)
        self.w_seed = pn.widgets.IntInput.from_param(m.param.seed, name="Seed", width=120)
        self.w_speed = speed_select(m)

        self.w_upload.param.watch(self._upload, "value")
        m.param.watch(self._dataset_changed, "dataset")
        self._dataset_changed()

        self._result_due = False
        self._view_throttle = Throttle(VIEW_EVERY)
        self.trace = self._traces = TraceSource()
        self.rss = rss_figure(self.trace.trace, height=460)
        self.view = pn.pane.Plotly(None, height=560, sizing_mode="stretch_width",
                                   config={"displaylogo": False, "responsive": True},
                                   css_classes=["surface-fit-view"])
        self.readout = pn.pane.HTML("", sizing_mode="stretch_width", stylesheets=[READOUT_CSS],
                                    min_height=60, css_classes=["surface-readout"])
        self._send_frame()
        self._status_changed()

    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Data", margin=(0, 10)),
            self.w_dataset, self.w_upload, self.upload_note, self.w_grid, self.w_scattered,
            self.w_noise,
            pn.pane.Markdown("### Model", margin=(0, 10)),
            self.w_knots_u, self.w_knots_v, self.w_degree, self.w_rational, self.w_alpha,
            hint("Weight of the penalty on knots closer than ε, in u and in v."),
            self.w_eps, hint("As a fraction of each direction's domain."),
            pn.Row(self.w_seed, self.w_speed),
            pn.Row(self.b_run, self.b_stop, self.b_reset),
            sizing_mode="stretch_width",
        )

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(
            pn.Row(self.status, self.readout, sizing_mode="stretch_width"),
            self.message,
            pn.Row(self.view, pn.pane.Bokeh(self.rss, sizing_mode="stretch_width",
                                            max_width=520),
                   sizing_mode="stretch_width"),
            sizing_mode="stretch_width",
        )

    def _send_frame(self, final: bool = False) -> None:
        """The readout, and the 3-D view: while running at most every VIEW_EVERY s; before a
        run at once; a paused or finished run's ``result()`` by :meth:`_idle_tick`
        (``final``), in a message of its own once no state is in flight."""
        m = self.model
        try:
            data = m.data
        except (ValueError, TypeError, OSError) as exc:
            show_message(self.message, str(exc), "info")
            self.view.object = None
            self.readout.object = ""
            return
        self._update_readout()
        if not m.running and m.latest is not None and not final:
            self._result_due = True
            return
        if final or not m.running or self._view_throttle.due():
            surface, _ = m.shown()
            title = ("Data and the fitted surface (black: knot lines)" if surface is not None
                     else "Data: press ▶ Run")
            with self._view_throttle:
                self.view.object = shaded.surface_fit_figure(data, surface, title)

    def _update_readout(self) -> None:
        m = self.model
        try:
            n = m.n_points
        except (ValueError, TypeError, OSError):
            self.readout.object = ""
            return
        r = m.readout()
        self.readout.object = readout_html(
            [("RSS", r["rss"], "rss-value"), ("best", r["best"], "best-value"),
             ("knots u", r["knots_u"], "knots-u-value"),
             ("knots v", r["knots_v"], "knots-v-value")],
            f"iteration <b>{r['iteration']}</b> · start {r['start']} · "
            f"{r['evaluations']} linear solves · {n} data points")

    def _idle_tick(self) -> bool:
        m = self.model
        if self._result_due and not m.running and m.wait(0):
            self._result_due = False  # paused or over, nothing in flight: result()
            self._send_frame(final=True)
            return True
        return False

    def _status_changed(self, *events: Any) -> None:
        super()._status_changed()
        # paused or over: draw the run's own result() once the state in flight is done
        # (tick; never wait for it here, on the event loop)
        self._result_due = not self.model.running and self.model.latest is not None

    def _dataset_changed(self, *events: Any) -> None:
        m = self.model
        upload = m.dataset == "upload"
        self.w_upload.visible = self.upload_note.visible = upload
        self.w_grid.visible = m.dataset == "Franke (grid)"
        self.w_scattered.visible = m.dataset == "Franke (scattered)"
        self.w_noise.visible = not upload

    def _load(self, data: bytes, name: str) -> None:
        self.model.load_csv(data, name)
