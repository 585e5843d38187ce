"""Widgets and small view helpers shared by the tabs (Panel only, no numerics)."""

from __future__ import annotations

import html
import math
import time
from collections.abc import Callable
from typing import Any

import panel as pn
import param
from bokeh.models import CustomJSTickFormatter

__all__ = [
    "ModelView",
    "buttons",
    "cooling_slider",
    "labelled_select",
    "log_slider",
    "message_pane",
    "readout_html",
    "show_message",
    "speed_select",
    "status_badge",
    "text",
    "upload_file",
    "upload_widget",
]

PLOT_OPTS = {"fontsize": {"title": 15, "labels": 14, "xticks": 12, "yticks": 12, "legend": 12},
             "toolbar": "above", "active_tools": []}

# slider value x = -log10(1 - rate): 3 -> 0.99900, 4 -> 0.99990 (five decimals always)
COOLING_JS = "return (1 - Math.pow(10, -tick)).toFixed(5)"
POW10_JS = """
    const v = Math.pow(10, tick);
    return (v >= 1e4 || v < 1e-3) ? v.toExponential(1) : v.toPrecision(3);
"""
# (a Bokeh model belongs to one document: every widget gets its own formatter)


def text(value: Any) -> str:
    """``value`` as HTML that shows it literally: the one escaping helper of the dashboard.

    Every string that reaches an HTML pane and may hold user data (a file name, a cell of an
    uploaded file, an error message quoting either) goes through here, never raw.
    """
    return html.escape(str(value), quote=True).replace("\n", "<br>")


class ModelView(pn.viewable.Viewer):
    """A tab's view over one :class:`dashboard.runner.Runner` (its ``model`` parameter).

    Each view gets a fresh model of that class unless one is passed, so two browser sessions
    never share a model. The base gives every tab the same Run/Stop/Reset buttons
    (``RUN_LABEL`` on Run), status badge and message pane, kept in step with the model's
    status by :meth:`_status_changed`, and one upload handler (:meth:`_upload`) that hands
    the file to :meth:`_load` and reports a refusal as text.
    """

    RUN_LABEL = "▶ Run"

    def __init__(self, **params: Any) -> None:
        if "model" not in params:
            params["model"] = type(self).param["model"].class_()
        super().__init__(**params)
        m = self.model
        self.b_run, self.b_stop, self.b_reset = buttons(m.start, m.stop, m.reset,
                                                        self.RUN_LABEL)
        self.message = message_pane()
        self.status = pn.pane.HTML(status_badge(m.status), margin=(12, 10))
        m.param.watch(self._status_changed, ["status", "message"])

    def _status_changed(self, *events: Any) -> None:
        m = self.model
        set_buttons(m.status, self.b_run, self.b_stop, self.RUN_LABEL)
        self.status.object = status_badge(m.status)
        show_message(self.message, m.message, "danger" if m.status == "error" else "warning")

    def _load(self, data: bytes, name: str) -> None:  # pragma: no cover - tabs with uploads
        raise NotImplementedError

    def _upload(self, event: Any) -> bool:
        """A FileDropper's new file: :meth:`_load` it; True when it was taken."""
        upload = upload_file(event)
        if upload is None:
            return False
        name, data = upload
        try:
            self._load(data, name)
        except (ValueError, TypeError, OSError, ImportError) as exc:
            show_message(self.message, f"Could not use the file: {exc}")
            return False
        show_message(self.message, "")
        return True


class Throttle:
    """Spaces out costly redraws so the event loop stays free for clicks (Stop).

    ``due()`` is True when at least ``interval`` seconds, and four times the cost of the last
    redraw, have passed since it; time the redraw with ``with throttle:``.
    """

    def __init__(self, interval: float = 0.3) -> None:
        self.interval = interval
        self.cost = 0.0
        self.last = -math.inf

    def due(self) -> bool:
        return time.perf_counter() - self.last >= max(self.interval, 4.0 * self.cost)

    def __enter__(self) -> Throttle:
        self._t = time.perf_counter()
        return self

    def __exit__(self, *exc: Any) -> None:
        now = time.perf_counter()
        self.cost, self.last = now - self._t, now


def _link(widget: pn.widgets.Widget, model: param.Parameterized, name: str,
          to_model: Callable[[float], Any], to_widget: Callable[[Any], float]) -> None:
    """Keep ``widget.value`` and ``model.<name>`` in step through a transform."""
    guard = {"busy": False}

    def w2m(event: Any) -> None:
        if guard["busy"]:
            return
        guard["busy"] = True
        try:
            setattr(model, name, to_model(event.new))
        finally:
            guard["busy"] = False

    def m2w(event: Any) -> None:
        if guard["busy"]:
            return
        guard["busy"] = True
        try:
            widget.value = to_widget(event.new)
        finally:
            guard["busy"] = False

    widget.param.watch(w2m, "value")
    model.param.watch(m2w, name)


def cooling_slider(model: param.Parameterized, name: str = "cooling") -> pn.widgets.FloatSlider:
    """Cooling rate on a log scale of ``1 - rate``, shown with five decimals."""
    value = getattr(model, name)
    lo, hi = model.param[name].bounds
    widget = pn.widgets.FloatSlider(
        label="Cooling rate", start=round(-math.log10(1 - lo), 2),
        end=round(-math.log10(1 - hi), 2), step=0.05,
        value=round(-math.log10(1 - value), 4), format=CustomJSTickFormatter(code=COOLING_JS),
        sizing_mode="stretch_width",
    )
    _link(widget, model, name, lambda x: round(1 - 10 ** (-x), 8),
          lambda v: round(-math.log10(1 - v), 4))
    return widget


def log_slider(model: param.Parameterized, name: str, label: str, start: float, end: float,
               step: float = 0.1) -> pn.widgets.FloatSlider:
    """A slider on ``log10(value)`` between the exponents ``start`` and ``end``."""
    widget = pn.widgets.FloatSlider(
        label=label, start=start, end=end, step=step,
        value=round(math.log10(getattr(model, name)), 4),
        format=CustomJSTickFormatter(code=POW10_JS),
        sizing_mode="stretch_width",
    )
    _link(widget, model, name, lambda x: float(f"{10 ** x:.6g}"),
          lambda v: round(math.log10(v), 4))
    return widget


def labelled_select(model: param.Parameterized, name: str, label: str,
                    options: dict[str, Any], **kw: Any) -> pn.widgets.Select:
    """A Select showing readable labels for a model parameter's values."""
    widget = pn.widgets.Select(label=label, options=options, value=getattr(model, name),
                               sizing_mode="stretch_width", **kw)
    _link(widget, model, name, lambda v: v, lambda v: v)
    return widget


SPEEDS = {"slow": 0.03, "lecture": 0.01, "fast": 0.002, "full speed": 0.0}


def speed_select(model: param.Parameterized) -> pn.widgets.Select:
    """Animation speed: the Runner's ``delay`` between two states (watch a run unfold)."""
    widget = pn.widgets.Select(label="Animation speed", options=SPEEDS, value=model.delay,
                               width=170)
    widget.link(model, value="delay")
    return widget


def hint(text: str) -> pn.pane.HTML:
    """A one-line explanation under a control, for newcomers."""
    return pn.pane.HTML(f'<div style="font-size:12.5px;color:#555;line-height:1.3">{text}</div>',
                        margin=(-8, 12, 6, 12), sizing_mode="stretch_width")


def buttons(run: Callable, stop: Callable, reset: Callable,
            run_label: str = "▶ Run") -> tuple[pn.widgets.Button, ...]:
    """Run, Stop and Reset of a tab (every tab has the three, wired to its Runner)."""
    b_run = pn.widgets.Button(label=run_label, color="primary", width=95,
                              css_classes=["run-button"])
    b_stop = pn.widgets.Button(label="■ Stop", color="warning", width=95, disabled=True,
                               css_classes=["stop-button"])
    b_reset = pn.widgets.Button(label="↺ Reset", color="light", width=95,
                                css_classes=["reset-button"])
    b_run.on_click(lambda e: run())
    b_stop.on_click(lambda e: stop())
    b_reset.on_click(lambda e: reset())
    return b_run, b_stop, b_reset


def set_buttons(status: str, b_run: Any, b_stop: Any, run_label: str = "▶ Run") -> None:
    b_run.disabled = status == "running"
    b_stop.disabled = status != "running"
    b_run.label = "▶ Resume" if status == "paused" else run_label


_STATUS_COLOURS = {"idle": "#6b7280", "running": "#15803d", "paused": "#b45309",
                   "finished": "#1f5fa8", "error": "#b91c1c"}


def status_badge(status: str) -> str:
    colour = _STATUS_COLOURS.get(status, "#6b7280")
    return (f'<span class="run-status" style="background:{colour};color:white;'
            f'padding:2px 10px;border-radius:10px;font-size:0.9em">{text(status)}</span>')


MESSAGE_CSS = """
.message { padding: 10px 14px; border-radius: 6px; border: 1px solid; font-size: 14.5px;
           line-height: 1.4; overflow-wrap: anywhere; }
.message.danger { background: #fdecea; border-color: #f5c2c0; color: #7f1d1d; }
.message.warning { background: #fff7e6; border-color: #fcd9a0; color: #78350f; }
.message.info { background: #eaf2fb; border-color: #b9d3f0; color: #1e3a5f; }
"""


def message_pane() -> pn.pane.HTML:
    """Where a tab tells the user what is wrong: plain text (see :func:`show_message`)."""
    return pn.pane.HTML("", visible=False, sizing_mode="stretch_width", stylesheets=[MESSAGE_CSS],
                        css_classes=["message-pane"])


def show_message(pane: pn.pane.HTML, message: str, kind: str = "danger") -> None:
    """Show ``message`` as text (escaped: it may quote a file name or a cell of a file)."""
    pane.object = f'<div class="message {kind}" role="alert">{text(message)}</div>'
    pane.visible = bool(message)


def readout_html(fields: list[tuple[str, str, str]], line2: str = "") -> str:
    """One line of ``label: value`` items; each value in a span with the given class.

    Labels and values are text (escaped); ``line2`` is HTML made by the caller from text.
    """
    items = "".join(
        f'<span class="item"><span class="label">{text(label)}:</span> '
        f'<span class="{cls}">{text(value)}</span></span>'
        for label, value, cls in fields
    )
    second = f'<div class="line2">{line2}</div>' if line2 else ""
    return f'<div class="readout">{items}</div>{second}'


UPLOAD_CHUNK_BYTES = 1024 * 1024  # far below the server's websocket message limit


def upload_widget() -> pn.widgets.FileDropper:
    """The file upload of every tab: one file, refused *in the browser* above the size limit
    (with FilePond's message), sent in chunks far below the websocket limit, so no file can
    close the session (:data:`dashboard.serve.WEBSOCKET_MAX_BYTES`)."""
    from .uploads import MAX_UPLOAD_TEXT

    return pn.widgets.FileDropper(multiple=False, max_file_size=MAX_UPLOAD_TEXT,
                                  chunk_size=UPLOAD_CHUNK_BYTES, previews=[], layout="compact",
                                  sizing_mode="stretch_width", css_classes=["upload"])


def upload_file(event: Any) -> tuple[str, bytes] | None:
    """``(file name, bytes)`` of a FileDropper ``value`` event; None when a file was removed."""
    if not event.new:
        return None
    name, data = next(reversed(event.new.items()))
    return name, data.encode("utf-8") if isinstance(data, str) else bytes(data)


READOUT_CSS = """
.readout { font-family: ui-monospace, 'DejaVu Sans Mono', monospace; font-size: 17px;
           line-height: 1.6; color: #111; display: flex; flex-wrap: wrap; gap: 4px 26px; }
.readout .label { color: #555; }
.readout .energy-value, .readout .rss-value { font-weight: 700; color: #1f5fa8; }
.line2 { font-size: 14px; color: #444; margin-top: 4px; }
"""
