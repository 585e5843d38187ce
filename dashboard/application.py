"""The knotlab dashboard's page, :class:`KnotlabApp` (served by ``dashboard/app.py``).

Every browser session runs ``app.py`` and gets its own :class:`KnotlabApp`: its own models,
worker threads, plots and periodic callback. (This is a regular module, not the served
script: Bokeh clears a script's globals when its session ends, so the session-end callback
would lose them.) Nothing mutable lives at module level; the only
process-wide thing is a one-off warm-up thread (it loads knotlab's compiled kernels from the
numba cache so the first Run starts at once), guarded through ``pn.state.cache``.
"""

from __future__ import annotations

import asyncio
import io
import logging
import os
import shutil
import tempfile
import threading
import time
from typing import Any, ClassVar

import panel as pn
import param
from bokeh.protocol.exceptions import ProtocolError

from .compare_view import CompareView
from .fairing_view import FairingView
from .fit_view import FitTab
from .models import report_state
from .sweep_view import SweepView

__all__ = ["KnotlabApp", "create_app"]

TICK_MS = 80  # >= 12 plot updates per second while a run streams
TICK_LOG = os.environ.get("KNOTLAB_TICK_LOG", "")
LOG = logging.getLogger("knotlab.dashboard")
if not LOG.handlers:  # the server log (stderr), like Bokeh's own lines
    _handler = logging.StreamHandler()
    _handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    LOG.addHandler(_handler)
    LOG.setLevel(logging.INFO)
    LOG.propagate = False

ABOUT = """
**knotlab** moves the knots of a NURBS so that the curve becomes fairer
(simulated annealing, the *Fairing* tab) or fits data better (Levenberg-Marquardt with free
knots, the *Free-knot fit* tab).

Press **Run**, watch the energy fall; **Stop** pauses, **Run** resumes, **Reset** starts over.
"""


def preload() -> None:
    """Run tiny fairing, patch, curve and surface fit problems: loads knotlab's compiled
    kernels (numba cache).

    ``panel serve --setup dashboard/warmup.py`` calls this before the server listens.
    """
    from knotlab import shapes
    from knotlab.data import franke, w_form
    from knotlab.fairing.fair import fair
    from knotlab.fitting.curve import fit
    from knotlab.fitting.surface import fit_surface

    fair(shapes.curve("wave"), cooling=0.9, rng=0, every=5)
    fair(shapes.surface("gauss"), cooling=0.8, rng=0, every=5)
    t, y = w_form(n=30, rng=0)
    fit(t, y, n_knots=2, rng=0, n_starts=1)
    u, v, z = franke(8, rng=0)
    for rational in (True, False):
        fit_surface(u, v, z, n_knots=1, rational=rational, rng=0, n_starts=1)
    u, v, z = franke(40, grid=False, rng=0)
    fit_surface(u, v, z, n_knots=1, rng=0, n_starts=1)


def _wait_for_preload_child() -> None:
    """Wait for the child that ``python -m dashboard.serve`` started to fill an empty numba
    cache (``$KNOTLAB_PRELOAD_PID``; the server process is its parent): compiling the same
    kernels here too would take twice the CPU, and hold the event loop's GIL."""
    from .serve import PRELOAD_PID

    pid = os.environ.get(PRELOAD_PID)
    if pid:
        t = time.perf_counter()
        try:
            os.waitpid(int(pid), 0)
        except (ChildProcessError, ValueError):  # not ours, or gone already
            return
        LOG.info("knotlab: the kernels were compiled in %.1f s (first start)",
                 time.perf_counter() - t)


def warm_up() -> None:
    """:func:`preload` once per server process, in the background (if --setup did not)."""
    if pn.state.cache.setdefault("knotlab-warm-up", threading.Event()).is_set():
        return
    pn.state.cache["knotlab-warm-up"].set()

    def run() -> None:
        try:
            _wait_for_preload_child()
            preload()
        except Exception:  # warm-up is best effort; real errors show in the page
            LOG.exception("knotlab warm-up failed")

    threading.Thread(target=run, name="knotlab-warm-up", daemon=True).start()


class Fast(pn.theme.Fast):
    """The Fast design without its web font: the page must work with no internet.

    (Named ``Fast`` on purpose: Panel finds a design's bundled files by its class name.)
    """

    _resources: ClassVar[dict] = {
        k: v for k, v in pn.theme.Fast._resources.items() if k != "font"}


class KnotlabApp(pn.viewable.Viewer):
    """The whole page: a FastListTemplate with one sidebar and the tabs."""

    title = param.String(default="knotlab · NURBS knot-vector optimisation")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self.fairing = FairingView()
        self.fit_tab = FitTab()
        self.fit, self.fit_surface = self.fit_tab.views
        self.compare = CompareView()
        self.sweep = SweepView()
        self._views = [self.fairing, self.fit_tab, self.compare, self.sweep]
        self.models = {"fairing": self.fairing.model, "fit": self.fit.model,
                       "fit_surface": self.fit_surface.model,
                       "compare": self.compare.model, "sweep": self.sweep.model}
        self._stops_logged: dict[str, float] = {}
        self.tabs = pn.Tabs(("Fairing", self.fairing), ("Free-knot fit", self.fit_tab),
                            ("Compare samplers", self.compare), ("Sweep explorer", self.sweep),
                            dynamic=True,
                            sizing_mode="stretch_width", css_classes=["main-tabs"])
        self.sidebar = pn.Column(self.fairing.controls, sizing_mode="stretch_width")
        self.tabs.param.watch(self._tab_changed, "active")
        self.download = pn.widgets.FileDownload(
            callback=self._report, filename="knotlab-report.html", label="Download report",
            color="success", sizing_mode="stretch_width", css_classes=["report-download"],
            description="One self-contained HTML file of the current runs (works offline).")
        self._callback: Any = None
        self._doc: Any = None
        self._was_connected = False

    # -- session --------------------------------------------------------------------------
    def start(self) -> KnotlabApp:
        """Attach the periodic callback and the cleanup to the current session."""
        self._doc = pn.state.curdoc
        self._callback = pn.state.add_periodic_callback(self.tick, period=TICK_MS)
        pn.state.on_session_destroyed(self._destroyed)
        return self

    def tick(self) -> None:
        """Drain every tab's new states into its plots (the periodic callback).

        Also watches the page: once it has connected and then lost its last websocket (the
        tab was closed), every running run is paused at once, rather than when Bokeh
        discards the session (:data:`dashboard.serve.SESSION_LIFETIME_MS` later).
        """
        t = time.perf_counter()
        connections = page_connections(self._doc)
        if connections:
            self._was_connected = True
        elif connections == 0 and self._was_connected:
            self._was_connected = False
            paused = self.pause_all()
            LOG.info("knotlab session %s: its page disconnected; paused %d running run(s)",
                     _session_id(self._doc), paused)
        for view in self._views:
            view.tick()
        self._log_stops()
        if TICK_LOG:  # KNOTLAB_TICK_LOG=file: one line "unix time, seconds" per tick
            with open(TICK_LOG, "a") as fh:
                fh.write(f"{time.time():.3f} {time.perf_counter() - t:.4f}\n")

    def _log_stops(self) -> None:
        """One server-log line per Stop, once the run is idle and drained: how long the state
        in flight took, how many states came after Stop, and the last one as the page names it."""
        for tab, model in self.models.items():
            latency = model.stop_latency
            if (latency is None or not model.drained
                    or self._stops_logged.get(tab) == model.stop_requested_at):
                continue
            self._stops_logged[tab] = model.stop_requested_at
            LOG.info("knotlab %s: the run stopped %.3f s after Stop (%d state(s) after it, "
                     "%d in all; the last: %s)", tab, latency, model.states_after_stop,
                     model.states_produced, model.state_label() or "-")

    def pause_all(self) -> int:
        """Stop every running run (a fairing or fit can be resumed); returns how many ran."""
        running = [m for m in self.models.values() if m.running]
        for model in running:
            model.stop()
        return len(running)

    def close(self) -> None:
        """End every run of every tab (their threads exit after the state in flight)."""
        for model in self.models.values():
            model.dispose()
        if self._callback is not None:
            self._callback.stop()
            self._callback = None

    def _destroyed(self, session_context: Any) -> None:
        running = [m for m in self.models.values() if m.running]
        self.close()
        session = getattr(session_context, "id", "?")
        LOG.info("knotlab session %s closed; stopped %d running run(s)", session, len(running))
        threading.Thread(target=self._log_threads_ended, args=(session,), daemon=True,
                         name="knotlab-session-end").start()

    def _log_threads_ended(self, session: str, timeout: float = 60.0) -> None:
        ended = all(model.join(timeout) for model in self.models.values())
        LOG.info("knotlab session %s: %s", session,
                 "every worker thread has exited" if ended
                 else f"a worker thread is still alive after {timeout:.0f} s")

    def _tab_changed(self, event: Any) -> None:
        self.sidebar.objects = [self._views[event.new].controls]

    # -- report ---------------------------------------------------------------------------
    def report_state(self) -> dict[str, Any]:
        state = report_state(self.fairing.model, self.fit.model, self.compare.model)
        if self.sweep.model.table is not None:
            state["sweep"] = self.sweep.model.table
        return state

    async def _report(self) -> io.BytesIO:
        """The report of the current state (the FileDownload callback).

        The state is read here, on the session's thread; the report is built in a worker
        thread, so the page (and a running run's plots) stays live meanwhile.
        """
        state = self.report_state()
        t = time.perf_counter()
        path = await asyncio.to_thread(write_report, state)
        try:
            with open(path, "rb") as fh:
                data = io.BytesIO(fh.read())
        finally:
            shutil.rmtree(os.path.dirname(path), ignore_errors=True)
        LOG.info("knotlab report built in %.2f s (%d kB)", time.perf_counter() - t,
                 len(data.getbuffer()) // 1024)
        return data

    def __panel__(self) -> pn.template.FastListTemplate:
        return pn.template.FastListTemplate(
            title=self.title,
            sidebar=[self.sidebar, pn.layout.Divider(), self.download,
                     pn.pane.Markdown(ABOUT, margin=(0, 10))],
            main=[self.tabs],
            accent="#1f5fa8",
            sidebar_width=360,
            main_layout=None,
            theme_toggle=False,
            design=Fast,
            font="system-ui, 'DejaVu Sans', sans-serif",
        )


def page_connections(doc: Any) -> int | None:
    """Open websocket connections of ``doc``'s server session (None outside a server).

    Read through Bokeh's server contexts (``ApplicationContext.get_session``), which Panel
    gives no hook for.
    """
    ctx = getattr(doc, "session_context", None)
    app_ctx = getattr(getattr(ctx, "server_context", None), "application_context", None)
    if app_ctx is None:
        return None
    try:
        return int(app_ctx.get_session(ctx.id).connection_count)
    except ProtocolError:  # not registered yet (the session is being created) or gone
        return None


def _session_id(doc: Any) -> str:
    return str(getattr(getattr(doc, "session_context", None), "id", "?"))


def write_report(state: dict[str, Any]) -> str:
    """``knotlab.report.build.build_report`` of the dashboard ``state``; returns the file's path.

    Only the dashboard's own state goes in (the paper's experiments take too long for a
    click; ``knotlab report`` writes the full report). In this process: ``build_report``
    inlines BokehJS and drops the links to Panel's static files that Bokeh would otherwise
    bundle, so the file opens offline. The file is written to a new temporary directory.
    """
    from knotlab.report.build import build_report

    out = os.path.join(tempfile.mkdtemp(prefix="knotlab-report-"), "knotlab-report.html")
    build_report(out, quick=True, state=state, sections=())
    return out


def create_app() -> KnotlabApp:
    """Build one session's app (panel serve calls this once per browser session)."""
    pn.state.onload(warm_up)  # after the page is up: do not compete with the first render
    return KnotlabApp().start()


