"""A knotlab state generator run in a worker thread, stoppable between states.

:class:`Runner` is the one piece of machinery shared by every model of the dashboard. It
knows nothing about Panel: a model subclasses it, says how to build the generator
(:meth:`Runner._build`) and what to record from each state (:meth:`Runner._record`), and the
view drains the queue from the event loop (a periodic callback), so no Bokeh object is ever
touched from the worker thread.

Life cycle::

    idle --start()--> running --stop()--> paused --start()--> running (same generator)
                         |                   |
                         +--(exhausted)--> finished         reset() from anywhere -> idle

Changing a parameter that defines the problem discards a paused run (``reset``); while a run
is going the change is kept and applies at the next :meth:`start`.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Iterator
from typing import Any

import param

__all__ = ["Runner"]

_STATE, _DONE, _ERROR = "state", "done", "error"


class Runner(param.Parameterized):
    """Base class: run ``self._build()`` (a generator of states) off the event loop.

    Subclasses define ``TRACE_KEYS`` (the scalar columns of :attr:`trace`), ``_build()``
    and ``_record(state) -> dict``. Every instance owns its queue, thread and stop event:
    two models never share state.
    """

    TRACE_KEYS: tuple[str, ...] = ("iteration",)

    status = param.Selector(
        default="idle",
        objects=["idle", "running", "paused", "finished", "error"],
        doc="Where the run is in its life cycle.",
    )
    message = param.String(default="", doc="Error or hint for the user (empty when none).")
    n_states = param.Integer(default=0, bounds=(0, None), doc="States received in this run.")
    resets = param.Integer(default=0, doc="Incremented by every reset (views clear their plots).")
    delay = param.Number(default=0.0, bounds=(0.0, 1.0),
                         doc="Seconds the worker waits between two states (animation pace; "
                             "0 is full speed). The wait ends at once on stop().")

    _runner_params = ("name", "status", "message", "n_states", "resets", "delay")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._stop_event = threading.Event()
        self._thread: threading.Thread | None = None
        self._generator: Iterator | None = None
        self._run_id = 0
        self._stale = True
        self.stop_requested_at: float | None = None
        self.stop_latency: float | None = None
        self.seconds = 0.0  # wall time spent inside the generator in this run
        self.trace: dict[str, list] = {}
        self.states: list = []
        self.first: Any = None
        self.latest: Any = None
        self._clear()
        watched = [p for p in self.param if p not in self._runner_params]
        self.param.watch(self._problem_changed, watched)

    # -- to override --------------------------------------------------------------------
    def _build(self) -> Iterator:  # pragma: no cover - abstract
        raise NotImplementedError

    def _record(self, state: Any) -> dict[str, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _on_reset(self) -> None:
        """Hook: drop derived caches when the problem changed."""

    # -- control ------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self.status == "running"

    def start(self) -> None:
        """Start a new run, or resume a paused one whose parameters did not change."""
        if self.running:
            return
        old = self._thread
        if old is not None and old.is_alive():
            old.join(timeout=1.0)  # a stopped worker exits after at most one state
            if old.is_alive():
                self._stale = True
        if self._stale or self._generator is None or self.status in ("finished", "error"):
            if not self._new_run():
                return
        self._stop_event = threading.Event()
        self._thread = threading.Thread(
            target=self._work,
            args=(self._generator, self._stop_event, self._run_id),
            name=f"knotlab-{type(self).__name__}-{self._run_id}",
            daemon=True,
        )
        self.message = ""
        self.status = "running"
        self._thread.start()

    def stop(self) -> None:
        """Ask the worker to stop before its next state (a pause: :meth:`start` resumes)."""
        self.stop_requested_at = time.perf_counter()
        self._stop_event.set()
        if self.running:
            self.status = "paused"

    def reset(self) -> None:
        """Stop and forget the run: traces cleared, the original problem shown again."""
        self._stop_event.set()
        self._run_id += 1  # anything the old worker still sends is ignored
        self._generator = None
        self._stale = True
        self._clear()
        self._on_reset()
        self.message = ""
        self.status = "idle"
        self.resets += 1

    def dispose(self) -> None:
        """Stop for good (the browser session ended)."""
        self._stop_event.set()
        self._run_id += 1
        self._generator = None

    def wait(self, timeout: float = 10.0) -> bool:
        """Block until the worker thread has exited; True when it has (tests, scripts)."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def step(self, n: int = 1) -> list:
        """Advance ``n`` states synchronously in the calling thread (tests, notebooks).

        Returns the states received; fewer than ``n`` when the run ends.
        """
        if self.running:
            raise RuntimeError("step() while a worker thread is running; call stop() first")
        if self._stale or self._generator is None or self.status in ("finished", "error"):
            if not self._new_run():
                return []
        got = []
        for _ in range(n):
            t = time.perf_counter()
            try:
                state = next(self._generator)
            except StopIteration:
                self.status = "finished"
                break
            self.seconds += time.perf_counter() - t
            self._accept(state)
            got.append(state)
        else:
            self.status = "paused"
        return got

    def drain(self, limit: int | None = None) -> list:
        """Move the states the worker produced into :attr:`trace`; returns the new ones.

        Called from the event loop (the view's periodic callback) or from a test.
        """
        got = []
        while limit is None or len(got) < limit:
            try:
                run_id, kind, item = self._queue.get_nowait()
            except queue.Empty:
                break
            if run_id != self._run_id:
                continue
            if kind == _STATE:
                self._accept(item)
                got.append(item)
            elif kind == _DONE:
                if self.status == "running":
                    self.status = "finished"
                self._generator = None
            elif kind == _ERROR:
                self._generator = None
                self.message = f"{type(item).__name__}: {item}"
                self.status = "error"
        return got

    # -- internals ----------------------------------------------------------------------
    def _new_run(self) -> bool:
        self._run_id += 1
        self._clear()
        try:
            self._generator = iter(self._build())
        except (ValueError, TypeError, OSError) as exc:
            self._generator = None
            self.message = str(exc)
            self.status = "error"
            return False
        self._stale = False
        return True

    def _clear(self) -> None:
        self.trace = {k: [] for k in self.TRACE_KEYS}
        self.states = []
        self.first = None
        self.latest = None
        self.n_states = 0
        self.stop_latency = None
        self.seconds = 0.0

    def _accept(self, state: Any) -> None:
        for key, value in self._record(state).items():
            self.trace[key].append(value)
        self.states.append(state)
        if self.first is None:
            self.first = state
        self.latest = state
        self.n_states += 1

    def _work(self, generator: Iterator, stop: threading.Event, run_id: int) -> None:
        put = self._queue.put
        try:
            while not stop.is_set():
                t = time.perf_counter()
                try:
                    state = next(generator)
                except StopIteration:
                    put((run_id, _DONE, None))
                    return
                finally:
                    if run_id == self._run_id:
                        self.seconds += time.perf_counter() - t
                put((run_id, _STATE, state))
                if self.delay > 0:
                    stop.wait(self.delay)
        except Exception as exc:  # shown in the page, never lost in a thread
            put((run_id, _ERROR, exc))
            return
        if self.stop_requested_at is not None:
            self.stop_latency = time.perf_counter() - self.stop_requested_at

    def _problem_changed(self, *events: Any) -> None:
        self._stale = True
        if not self.running:
            self.reset()
        else:
            self.message = "Changed settings apply at the next Run (press Reset or Stop, Run)."
