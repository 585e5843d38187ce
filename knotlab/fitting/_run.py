"""The run object of the free-knot fits: an iterator of states that also has ``result()``.

Private; :class:`~.curve.FitRun` (curves) and :class:`~.surface.SurfaceFitRun` (surfaces) are
this run with their own states and results. What they share lives here once:

* iteration: each state is computed on ``next()``, its wall time added to ``seconds``;
* one count of knots (an int for a curve, a ``(u, v)`` pair for a surface): the global search
  (:func:`._search.search` with the subclass's kind), every record turned into a state, the
  best admissible state on all points and the best on a thinned copy kept, then the count's
  criterion value (:func:`._core.information`);
* ``n_knots="auto"``: a selection scan over counts (``_fit_count(..., select=True)``: one
  start per count, no random draw, so the same for every seed) by forward selection, the
  count picked being the last that :func:`improves` on the count chosen before it
  (:func:`pick`); then the fit of that count, as for a fixed count;
* the choice: for a fixed count its best state (stopped on the counts below it, the best
  state so far); for ``"auto"`` the fit of the count picked, or the scan's own fit of that
  count if it is better (while the scan runs, the best state of the count picked so far);
  the stream's last state is that choice;
* the trace: one entry per state of ``iteration``, ``rss``, ``n_evaluations``, ``start``,
  ``best_rss``, ``n_knots``, ``n_points``, ``work`` and the list of ``free_knots``.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from . import _core as C
from . import _search as S

#: the trace's arrays: state attribute and dtype
TRACE = (("iteration", np.int64), ("rss", float), ("n_evaluations", np.int64),
         ("start", np.int64), ("best_rss", float), ("n_knots", np.int64),
         ("n_points", np.int64), ("work", np.int64))


@dataclass(frozen=True)
class KnotState:
    """One state of a free-knot fit (what a dashboard draws live): the fields every fit's
    states have (:class:`~.curve.FitState`, :class:`~.surface.SurfaceFitState`).

    Attributes
    ----------
    iteration : int
        Running count of iterates over all starts (and counts, for ``n_knots="auto"``); a
        state that only reports progress (a chunk of work with no new iterate) repeats it.
    rss : float
        Residual sum of squares of this iterate's shape on the ``n_points`` points searched
        (caller's units).
    free_knots : ndarray, shape (n_free,)
        Free knots of this iterate (caller's parameter units; a surface's u-interior, then
        v-interior).
    n_evaluations : int
        Linear solves so far (each Jacobian column is one).
    start : int
        Which start of the multi-start search this iterate belongs to (0: the start knots,
        then the seeds, then the random starts and hops).
    best_rss : float
        Best rss so far of this count of knots (on the same points).
    n_knots : int or tuple of int
        Number of interior knots (a surface: ``(u, v)``).
    n_points : int
        Points the rss is measured on: all of them, except in the coarse stage of a large fit
        (more than 10 000 points), which searches an evenly thinned copy.
    work : int
        Work the run had done when it produced this state (units of about a nanosecond). Two
        consecutive states are at most about :data:`~._core.CHUNK_WORK` plus one
        uninterruptible step apart, whatever the data size (the bound on the time a caller
        waits for the next state).
    """

    iteration: int
    rss: float
    free_knots: np.ndarray
    n_evaluations: int
    start: int = 0
    best_rss: float = np.inf
    n_knots: Any = 0
    n_points: int = 0
    work: int = 0
    _build: Any = field(default=None, repr=False, compare=False)


def start_knots(s: Any, knots0: Any, check_count: Any, parse: Any) -> np.ndarray | None:
    """A run's checked first start: ``parse(knots0)`` (``None`` without ``knots0``) once
    ``check_count(s.n_knots)`` passed, for an integer ``n_knots``; for ``"auto"`` no start
    knots (``knots0`` is then refused)."""
    if s.n_knots != "auto":
        check_count(s.n_knots)
        return parse(knots0)
    if knots0 is not None:
        raise ValueError("knots0 needs an integer n_knots, not 'auto'")
    return None


def built(state: Any) -> Any:
    """A state's shape, built by its ``_build`` on first access and kept on the (frozen)
    state."""
    shape = state.__dict__.get("_shape")
    if shape is None:
        shape = state._build()
        object.__setattr__(state, "_shape", shape)
    return shape


#: ``n_knots="auto"``: a count is taken over the one chosen before it only if its AIC or BIC is
#: lower by more than AUTO_GAIN (2: "positive evidence", Kass & Raftery 1995; within 2 both
#: counts have substantial support, Burnham & Anderson 2002) ...
AUTO_GAIN = 2.0
#: ... or its GCV lower by more than this fraction
AUTO_TOL = 0.02


def improves(value: float, chosen: float, criterion: str) -> bool:
    """Whether a count with criterion ``value`` is taken over the count chosen so far (whose
    criterion is ``chosen``): lower by more than :data:`AUTO_GAIN` (AIC, BIC), or by more than
    the fraction :data:`AUTO_TOL` (GCV)."""
    if criterion == "gcv":
        return bool(value < chosen - AUTO_TOL * abs(chosen))
    return bool(value < chosen - AUTO_GAIN)


class Forward:
    """Forward selection over counts in the order scanned (each with ``.value``): the first
    count, replaced by every later one that :func:`improves` on the one chosen so far; the
    scans of the curve and the surface fit stop once ``since`` (counts in a row not taken)
    reaches :data:`~.curve.AUTO_PATIENCE`. A count is thus chosen on the counts up to it and
    the few after it, not on how low far larger counts happen to get: where the criterion is
    flat, the search's noise at many knots (which depends on the seed) does not decide."""

    def __init__(self, criterion: str) -> None:
        self.criterion, self.chosen, self.since = criterion, None, 0

    def add(self, count: Any) -> None:
        """The next count scanned."""
        if self.chosen is None or improves(count.value, self.chosen.value, self.criterion):
            self.chosen, self.since = count, 0
        else:
            self.since += 1

    @property
    def picked(self) -> Any:
        """The count chosen, if it has a fit (``None`` if none has)."""
        return self.chosen if self.chosen is not None and self.chosen.best is not None else None


def pick(counts: list, criterion: str) -> Any:
    """The count ``n_knots="auto"`` takes among complete ``counts``: :class:`Forward`."""
    f = Forward(criterion)
    for c in counts:
        f.add(c)
    return f.chosen


def _latest_pick(scan: list, criterion: str) -> Any:
    """The best state of the count :func:`pick` takes among the complete counts of a
    selection scan still running (before the first is complete, the latest count's best)."""
    done = [c for c in scan if c.complete and c.best is not None]
    if done:
        return pick(done, criterion).best
    for c in reversed(scan):
        if c.best is not None or c.best_coarse is not None:
            return c.best if c.best is not None else c.best_coarse
    return None


class Count:
    """What the run knows about one count of knots: its best state, whether it is complete."""

    def __init__(self, n_knots: Any):
        self.n_knots = n_knots
        self.best: Any = None  # best admissible state on all the points
        self.best_coarse: Any = None  # best state on the thinned copy
        self.complete = False
        self.value = np.inf  # the criterion, once complete


class KnotRun(Iterator[Any]):
    """The run of a free-knot fit (module docstring); subclasses supply

    * ``_stream_counts()``: the states of the counts they fit, each through :meth:`_fit_count`;
    * ``_check_count(n_knots)`` (raises for a count the data cannot take),
      ``_default_starts(n_knots)``, ``_n_par(n_knots)`` (parameters of a fit, for the
      criterion), ``_strategy`` and ``_kind`` (of the search);
    * ``_make_state(rec, count, rss, best_rss)`` and ``_admissible(state, rec, count)``;
    * ``result()`` (from :meth:`_summary`).

    ``data`` is the search's data (``m``, ``dim``, ``rss_units``), ``s`` the checked settings
    (``n_knots``, ``degree``, ``rational``, ``alpha``, ``eps``, ``n_starts``,
    ``max_evaluations``, ``criterion``).
    """

    _kind: Any = S.CurveKind

    def __init__(self, data: Any, s: Any, rng: np.random.Generator, knots0: np.ndarray | None):
        self._data, self._s, self._rng, self._knots0 = data, s, rng, knots0
        self._states: list[Any] = []
        self._counts: list[Count] = []  # the counts fitted
        self._scan: list[Count] = []  # n_knots="auto": the counts of the selection scan ...
        self._picked: Count | None = None  # ... and the one it picked, once it is done
        self._seconds = 0.0
        self._iteration = -1
        self._cnt = C.counter()
        self._gen = self._stream()

    def __iter__(self) -> KnotRun:
        return self

    def __next__(self) -> Any:
        t0 = time.perf_counter()
        try:
            state = next(self._gen)
        finally:
            self._seconds += time.perf_counter() - t0
        self._states.append(state)
        return state

    # -- the stream -----------------------------------------------------------------------
    def _stream(self) -> Iterator[Any]:
        yield from self._stream_counts()
        chosen = self._chosen()
        last = self._states[-1] if self._states else None
        if chosen is not None and last is not None and chosen is not last:
            # the last state is the fit's
            yield replace(chosen, iteration=last.iteration, n_evaluations=last.n_evaluations,
                          work=last.work)

    def _information(self, n_knots: Any, rss: float) -> tuple[float, float, float]:
        """``(AIC, BIC, GCV)`` of a fit with ``n_knots`` and this ``rss`` (all points)."""
        return C.information(self._data.m * self._data.dim, self._n_par(n_knots), rss)

    def _fit_count(self, n_knots: Any, theta0: np.ndarray | None, seeds: tuple,
                   target: bool = True, select: bool = False) -> Iterator[Any]:
        """The states of the search for one count of knots; then its criterion value.

        ``n_starts`` and ``max_evaluations`` apply to a ``target`` count; a count on the way
        to a larger one (``target=False``) gets the default search. A count of the selection
        scan of ``n_knots="auto"`` (``select``) gets one start (``theta0`` or the equidistant
        knots, and the seeds) and no random draw, whatever ``rng``."""
        s, data = self._s, self._data
        self._check_count(n_knots)
        ns = s.n_starts if target and s.n_starts is not None else self._default_starts(n_knots)
        budget = s.max_evaluations if target and s.max_evaluations is not None else 10**9
        rng = self._rng
        if select:
            ns, budget, rng = 1, 10**9, None
        count = Count(n_knots)
        (self._scan if select else self._counts).append(count)
        # linear solves and work continue from the previous counts (the run's totals)
        cnt = self._cnt = C.counter(self._states[-1].n_evaluations if self._states else 0,
                                    int(self._cnt[1]))
        budget += int(cnt[0])
        for rec in S.search(data, n_knots, s.degree, s.rational, s.alpha, s.eps, rng,
                            self._strategy, ns, budget, theta0, seeds, cnt, self._kind):
            state = self._state(rec, count)
            if state is not None:
                yield state
        count.complete = True
        if count.best is not None:
            aic, bic, gcv = self._information(n_knots, count.best.rss)
            count.value = {"bic": bic, "aic": aic, "gcv": gcv}[s.criterion]

    def _state(self, rec: S.Record, count: Count) -> Any:
        if rec.progress:
            if not self._states:
                return None
            return replace(self._states[-1], n_evaluations=rec.n_solves,
                           work=int(self._cnt[1]))
        self._iteration += 1
        full = rec.n_points == self._data.m
        rss = self._data.rss_units(rec.rss)
        group = count.best if full else count.best_coarse
        best_rss = min(rss, group.rss) if group is not None else rss
        state = self._make_state(rec, count, rss, best_rss)
        if not rss < (group.rss if group is not None else np.inf):
            return state
        if not full:
            count.best_coarse = state
        elif self._admissible(state, rec, count):  # knots increasing strictly inside
            count.best = state
        return state

    # -- the result -----------------------------------------------------------------------
    def chosen(self) -> Any:
        """The state :meth:`result` is built from so far (``None`` before the first): the
        best admissible state of the count the criterion picks (what a live view draws as
        the fit)."""
        return self._chosen()

    def _chosen(self) -> Any:
        """The best state of the count fitted (a fixed count, or the one ``"auto"`` picked);
        while ``"auto"`` still scans, the best state of the count picked so far."""
        if self._s.n_knots == "auto" and self._picked is None:
            return _latest_pick(self._scan, self._s.criterion)
        target = self._s.n_knots if self._picked is None else self._picked.n_knots
        mine = [c for c in self._counts if c.n_knots == target]
        fit = None
        if mine and (mine[0].best is not None or mine[0].best_coarse is not None):
            fit = mine[0].best if mine[0].best is not None else mine[0].best_coarse
        if self._picked is not None:
            # "auto": the fit of the count picked, unless the scan's own fit of that count is
            # better (or the fit has not got that far yet)
            scan = self._picked.best
            return fit if fit is not None and fit.n_points == self._data.m and \
                fit.rss <= scan.rss else scan
        if fit is not None:
            return fit
        # stopped before the count (on the counts below it): the best state so far
        bests = [c.best for c in self._counts if c.best is not None]
        return min(bests, key=lambda b: b.rss) if bests else None

    def _summary(self, rss_all: Any) -> tuple[Any, float, float, float, dict, dict | None]:
        """``(chosen state, rss, aic, bic, trace, criterion)`` of the states consumed so far;
        ``rss_all(state)`` gives a coarse-stage state's rss on all points.

        Raises ``ValueError`` if no state has been consumed yet.
        """
        if not self._states:
            raise ValueError("the fit has no state yet: consume at least one state first")
        s, states = self._s, self._states
        chosen = self._chosen()
        rss = chosen.rss if chosen.n_points == self._data.m else rss_all(chosen)
        aic, bic, _ = self._information(chosen.n_knots, rss)
        trace: dict[str, Any] = {key: np.array([getattr(x, key) for x in states], dtype=dtype)
                                 for key, dtype in TRACE}
        trace["free_knots"] = [x.free_knots for x in states]
        criterion = None
        if s.n_knots == "auto":
            done = [c for c in self._scan if c.complete and c.best is not None]
            criterion = {"n_knots": np.array([c.n_knots for c in done], dtype=np.int64),
                         "rss": np.array([c.best.rss for c in done]),
                         s.criterion: np.array([c.value for c in done]),
                         "name": s.criterion}
        return chosen, rss, aic, bic, trace, criterion
