"""The one run mechanism of every tab: a knotlab run consumed in a worker thread.

A *run* is what a knotlab iterative API returns: an iterator of states (``fair_states``,
``fit_states``, ``sweep_iter``, ...). :class:`Runner` is a :class:`param.Parameterized` base
that knows nothing about Panel: a model subclasses it, says how to build the run
(:meth:`Runner._build`) and what to record from each state (:meth:`Runner._record`); the view
drains the queue from the event loop (a periodic callback), so no Bokeh object is ever touched
from a worker thread.

Each run has one :class:`_Worker`, the only thread that ever calls ``next()`` (or ``close()``)
on its iterator. Stop parks the worker after the state in flight (that state is kept: the
streamed states are exactly the run's states, in order); Run wakes it; Reset and the end of
the session cancel it, and the worker closes the iterator and exits after that state.

Life cycle::

    idle --start()--> running --stop()--> paused --start()--> running (same run)
                         |                   |
                         +--(exhausted)--> finished          reset() from anywhere -> idle
                         +--(exception)--> error
    a run that cannot resume (``resumable = False``): running --stop()--> stopped

The status changes at once on :meth:`Runner.stop` (the page shows "paused" while the state in
flight completes), and a stopped run is never reported "finished": a run that ends with the
state in flight stays "paused" and finishes at the next :meth:`Runner.start`.

Changing a parameter that defines the problem discards a paused run (``reset``); while a run
is going the change is kept and applies at the next :meth:`Runner.start`.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import param

__all__ = ["Runner", "Stopped"]

_STATE, _DONE, _ERROR, _STOPPED = "state", "done", "error", "stopped"


class Stopped(Exception):
    """Raised inside a run by its own stop check (:meth:`Runner.stop_requested`): the run
    ended early on request (a task that cannot pause between states)."""


class _Worker:
    """The thread that owns one run's iterator.

    It produces states until ``target`` states have been produced (None: no limit), then parks
    until :meth:`go`, :meth:`advance` or :meth:`cancel`. ``sink(kind, item)`` receives every
    state and the end of the run, from the worker thread.
    """

    def __init__(self, iterator: Iterator, sink: Callable[[str, Any], None],
                 delay: Callable[[], float], name: str) -> None:
        self._iterator = iterator
        self._sink = sink
        self._delay = delay
        self._cond = threading.Condition()
        self.lock = threading.Lock()  # held while inside next(): read the run under it
        self.target: int | None = 0
        self.produced = 0
        self.paused_at_state = 0  # states produced when pause() was last called
        self.cancelled = False
        self.parked = False
        self.ended = False
        self.seconds = 0.0  # wall time inside next()
        self.idle_at: float | None = None  # when it last parked or ended
        self.thread = threading.Thread(target=self._loop, name=name, daemon=True)
        self.thread.start()

    # -- control (any thread) ----------------------------------------------------------
    def go(self) -> None:
        with self._cond:
            self.target, self.parked = None, False
            self._cond.notify_all()

    def pause(self) -> None:
        with self._cond:
            self.target = self.produced
            self.paused_at_state = self.produced
            self._cond.notify_all()

    def advance(self, n: int) -> None:
        """Produce ``n`` more states, then park; returns when done (or the run ended)."""
        with self._cond:
            self.target, self.parked = self.produced + n, False
            self._cond.notify_all()
            self._cond.wait_for(lambda: self.ended or self.produced >= self.target)

    def cancel(self) -> None:
        with self._cond:
            self.cancelled = True
            self._cond.notify_all()

    def stop_requested(self) -> bool:
        with self._cond:
            return self.cancelled or (self.target is not None and self.produced >= self.target)

    def idle(self, timeout: float) -> bool:
        """Wait until no state is in flight (parked or ended); True when so."""
        with self._cond:
            return self._cond.wait_for(lambda: self.ended or self.parked, timeout)

    # -- the thread ----------------------------------------------------------------------
    def _wait_for_work(self) -> bool:
        with self._cond:
            while not self.cancelled and self.target is not None and self.produced >= self.target:
                if not self.parked:
                    self.parked, self.idle_at = True, time.perf_counter()
                    self._cond.notify_all()
                self._cond.wait()
            self.parked = False
            return not self.cancelled

    def _loop(self) -> None:
        try:
            while self._wait_for_work():
                t = time.perf_counter()
                try:
                    with self.lock:
                        state = next(self._iterator)
                except StopIteration:
                    self._sink(_DONE, None)
                    return
                except Stopped:
                    self._sink(_STOPPED, None)
                    return
                except Exception as exc:  # shown in the page, never lost in a thread
                    self._sink(_ERROR, exc)
                    return
                finally:
                    self.seconds += time.perf_counter() - t
                self._sink(_STATE, state)
                with self._cond:
                    self.produced += 1
                    self._cond.notify_all()
                    delay = self._delay() if self.target is None else 0.0
                    if delay > 0:  # animation pace; ends at once on stop/cancel
                        self._cond.wait_for(lambda: self.cancelled or self.target is not None,
                                            delay)
        finally:
            close = getattr(self._iterator, "close", None)
            if close is not None:
                try:
                    with self.lock:
                        close()
                except Exception:  # closing is best effort; the run is over
                    pass
            with self._cond:
                self.ended, self.idle_at = True, time.perf_counter()
                self._cond.notify_all()


class Runner(param.Parameterized):
    """Base class: run ``self._build()`` (an iterator of states) off the event loop.

    Subclasses define ``TRACE_KEYS`` (the scalar columns of :attr:`trace`), ``_build()`` and
    ``_record(state) -> dict``. Every instance owns its queue and worker: two models never
    share state. Parameters named in ``_display_params`` do not define the problem (changing
    them keeps the run).
    """

    TRACE_KEYS: tuple[str, ...] = ()
    #: False for a task that cannot pause between states: Stop ends it ("stopped").
    resumable: bool = True
    #: Keep every state in :attr:`states` (a sweep's rows). Otherwise only the first and the
    #: latest are kept: a fairing state of a 20 000-point curve holds two 160 kB knot arrays,
    #: and a long run makes thousands.
    keep_states: bool = False

    status = param.Selector(
        default="idle",
        objects=["idle", "running", "paused", "stopped", "finished", "error"],
        doc="Where the run is in its life cycle.",
    )
    message = param.String(default="", doc="Error or hint for the user (empty when none).")
    n_states = param.Integer(default=0, bounds=(0, None), doc="States received in this run.")
    resets = param.Integer(default=0, doc="Incremented by every reset (views clear their plots).")
    delay = param.Number(default=0.0, bounds=(0.0, 1.0),
                         doc="Seconds the worker waits between two states (animation pace; "
                             "0 is full speed). The wait ends at once on stop().")

    _display_params: tuple[str, ...] = ("name", "status", "message", "n_states", "resets",
                                        "delay")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._worker: _Worker | None = None
        self._last_worker: _Worker | None = None
        self._run: Any = None
        self._run_id = 0
        self._stale = True
        self._exhausted = False
        self.stop_requested_at: float | None = None
        self.trace: dict[str, list] = {}
        self.states: list = []
        self.first: Any = None
        self.latest: Any = None
        self._clear()
        watched = [p for p in self.param if p not in self._display_params]
        self.param.watch(self._problem_changed, watched)

    # -- to override --------------------------------------------------------------------
    def _build(self) -> Iterator:  # pragma: no cover - abstract
        raise NotImplementedError

    def _record(self, state: Any) -> dict[str, float]:
        return {}

    def _observe(self, run: Any, state: Any) -> Any:
        """Hook, called in the worker thread right after ``state`` (the only place where the
        run may be read without its lock); the value reaches :meth:`_observed` with the state
        on the event loop."""
        return None

    def _observed(self, state: Any, value: Any) -> None:
        """Hook: the value :meth:`_observe` took when ``state`` was made."""

    def _on_reset(self) -> None:
        """Hook: drop derived caches when the problem changed."""

    def state_label(self) -> str:
        """How the page names the latest state (what the tab's readout shows), "" if none."""
        return ""

    # -- control ------------------------------------------------------------------------
    @property
    def running(self) -> bool:
        return self.status == "running"

    def start(self) -> None:
        """Start a new run, or resume a paused one whose parameters did not change."""
        if self.running:
            return
        if self.status == "paused" and not self._stale and self._worker is not None:
            if self._exhausted:  # it ended with the state in flight at Stop
                self.status = "finished"
                return
            self.message = ""
            self.status = "running"
            self._worker.go()
            return
        if not self._new_run():
            return
        self.message = ""
        self.status = "running"
        self._worker.go()

    def stop(self) -> None:
        """Pause after the state in flight (:meth:`start` resumes); at once in the page."""
        self.stop_requested_at = time.perf_counter()
        if self._worker is not None:
            self._worker.pause()
        if self.running:
            self.status = "paused" if self.resumable else "stopped"

    def reset(self) -> None:
        """Stop and forget the run: traces cleared, the original problem shown again."""
        self._end_run()
        self._stale = True
        self._clear()
        self._on_reset()
        self.message = ""
        self.status = "idle"
        self.resets += 1

    def dispose(self) -> None:
        """End the run for good (the browser session ended)."""
        self._end_run()
        self._stale = True

    def stop_requested(self) -> bool:
        """True once the current run was asked to stop or end."""
        worker = self._worker
        return worker is None or worker.stop_requested()

    def _stop_check(self) -> Callable[[], bool]:
        """For :meth:`_build`: a callable, True once the run being built should stop (Stop,
        Reset, a newer run or the session's end). A long task calls it and raises
        :class:`Stopped`."""
        run_id = self._run_id
        return lambda: self._run_id != run_id or self.stop_requested()

    def wait(self, timeout: float = 10.0) -> bool:
        """Block until no state is in flight (the run paused or ended); True when so."""
        return self._worker is None or self._worker.idle(timeout)

    def join(self, timeout: float = 10.0) -> bool:
        """Block until the current worker thread has exited (after reset or dispose)."""
        worker = self._worker if self._worker is not None else self._last_worker
        if worker is None:
            return True
        worker.thread.join(timeout)
        return not worker.thread.is_alive()

    @property
    def worker_alive(self) -> bool:
        """Whether a thread of this model is still alive (tests, the session-end log)."""
        return any(w is not None and w.thread.is_alive()
                   for w in (self._worker, self._last_worker))

    @property
    def seconds(self) -> float:
        """Wall time spent inside the run's ``next()`` so far."""
        return 0.0 if self._worker is None else self._worker.seconds

    @property
    def stop_latency(self) -> float | None:
        """Seconds from the last :meth:`stop` until no state was in flight (None: not yet)."""
        w = self._worker
        if w is None or self.stop_requested_at is None:
            return None
        if w.idle_at is None or w.idle_at < self.stop_requested_at:
            return None
        return w.idle_at - self.stop_requested_at

    @property
    def states_after_stop(self) -> int | None:
        """States the run produced after the last :meth:`stop` (0, or 1: the state in flight);
        None until the worker is idle after it."""
        w = self._worker
        if self.stop_latency is None or w is None:
            return None
        return w.produced - w.paused_at_state

    @property
    def drained(self) -> bool:
        """True when every state the worker produced has been drained."""
        return self._queue.empty()

    @property
    def states_produced(self) -> int:
        """States the current run's worker has produced (drained or not)."""
        return 0 if self._worker is None else self._worker.produced

    def step(self, n: int = 1) -> list:
        """Advance ``n`` states in the worker and wait for them (tests, notebooks).

        Returns the states received (all queued states, at least ``n`` unless the run ends).
        Right after :meth:`stop` the state in flight counts as the first.
        """
        if self.running:
            raise RuntimeError("step() while the run is running; call stop() first")
        if self.status == "paused" and self._exhausted and not self._stale:
            self.status = "finished"
            return self.drain()
        if self._stale or self._worker is None or self.status not in ("paused",):
            if not self._new_run():
                return []
        self._worker.advance(int(n))
        got = self.drain()
        if self.status not in ("error", "stopped"):
            self.status = "finished" if self._exhausted else "paused"
        return got

    def drain(self, limit: int | None = None) -> list:
        """Move the states the worker produced into :attr:`trace`; returns the new ones.

        Called from the event loop (the view's periodic callback) or from a test.
        """
        got = []
        while limit is None or len(got) < limit:
            try:
                run_id, kind, item, observed = self._queue.get_nowait()
            except queue.Empty:
                break
            if run_id != self._run_id:
                continue
            if kind == _STATE:
                self._accept(item)
                self._observed(item, observed)
                got.append(item)
            elif kind == _DONE:
                self._exhausted = True
                if self.status == "running":
                    self.status = "finished"
            elif kind == _STOPPED:
                self.status = "stopped"
            elif kind == _ERROR:
                self.message = f"{type(item).__name__}: {item}"
                self.status = "error"
        if got:
            self._on_states(got)
        return got

    def result(self) -> Any:
        """``run.result()`` of the current run (what it has produced so far), or None.

        Read under the worker's lock, so never while a state is being computed.
        """
        run, worker = self._run, self._worker
        if run is None or self.latest is None or not hasattr(run, "result"):
            return None
        with worker.lock:
            return run.result()

    # -- internals ----------------------------------------------------------------------
    def _on_states(self, states: list) -> None:
        """Hook: after new states were accepted (e.g. rebuild a table)."""

    def _new_run(self) -> bool:
        self._end_run()
        self._run_id += 1
        self._clear()
        try:
            self._run = self._build()
            iterator = iter(self._run)
        except (ValueError, TypeError, OSError) as exc:
            self._run = None
            self.message = str(exc)
            self.status = "error"
            return False
        self._stale = False
        self._exhausted = False
        run_id, put, run, observe = self._run_id, self._queue.put, self._run, self._observe

        def sink(kind: str, item: Any) -> None:  # in the worker thread
            put((run_id, kind, item, observe(run, item) if kind == _STATE else None))

        self._worker = _Worker(iterator, sink,
                               lambda: float(self.delay),
                               name=f"knotlab-{type(self).__name__}-{run_id}")
        return True

    def _end_run(self) -> None:
        if self._worker is not None:
            self._worker.cancel()
            self._last_worker = self._worker
        self._worker = None
        self._run = None
        self._run_id += 1  # anything the old worker still sends is ignored

    def _clear(self) -> None:
        self.trace = {k: [] for k in self.TRACE_KEYS}
        self.states = []
        self.first = None
        self.latest = None
        self.n_states = 0

    def _accept(self, state: Any) -> None:
        for key, value in self._record(state).items():
            self.trace[key].append(value)
        if self.keep_states:
            self.states.append(state)
        if self.first is None:
            self.first = state
        self.latest = state
        self.n_states += 1

    def _problem_changed(self, *events: Any) -> None:
        self._stale = True
        if not self.running:
            self.reset()
        else:
            self.message = "Changed settings apply at the next Run (press Reset or Stop, Run)."
