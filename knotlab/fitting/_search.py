"""The global free-knot search of a curve fit, as a stream of :class:`Record`.

Private; :mod:`knotlab.fitting.curve` turns the records into :class:`~.curve.FitState`.

* ``strategy="multistart"``: LM in Jupp's log-gap variables from the start knots (``knots0``
  or equidistant) and from random starts (Dirichlet gaps), each with a loose tolerance, then
  the best :data:`N_REFINE` to convergence. Above :data:`SUBSAMPLE` points the search runs on
  an evenly thinned copy (records with ``n_points < m``) and :data:`MAX_ITER_FINE` LM steps on
  all points finish it (cost linear in the points).
* ``strategy="equidistant"``: the paper's method, LM on the knots themselves from equidistant
  knots, the order kept by the penalty alone.
* The final choice: for a B-spline the search's rss is the true one, so only knots the search
  did not visit on all points (seeds, the start knots after a thinned search) are fitted. A
  NURBS is searched on Elsässer's solution, whose ranking of knot vectors can differ from the
  true residual's; so the best :data:`N_CANDIDATES` ends, the start knots and the seeds are each
  fitted with their knots fixed (Elsässer, then the polish), the best :data:`N_JOINT` get
  :data:`JOINT_SCOUT` steps of LM on knots, control points and weights together, and the better
  continues to convergence (above :data:`SUBSAMPLE` points only the best is refined).

The fit is the best record (:mod:`.curve`), so it is never worse than the fixed-knot fit on the
start knots, which every search fits on all the data.

The search is the same for curves and surfaces: a *kind* (:class:`CurveKind`, the default, or
:class:`~._surface_core.SurfaceKind`) supplies the start knots, the knot problem, the
fixed-knot fit and the joint refinement; ``n_knots`` and ``degree`` are whatever the kind takes
(an int for a curve, a ``(u, v)`` pair for a surface) and ``theta`` is one flat array.
"""

from __future__ import annotations

from collections.abc import Generator, Iterator
from typing import Any, NamedTuple

import numpy as np

from . import _core as C

FTOL_SCOUT = 1e-4  # relative cost decrease that ends a scouting start
N_REFINE = 3  # best scouting starts refined to convergence
MAX_ITER_SCOUT = 60
N_CANDIDATES = 4  # best ends of the search compared on the true residual (NURBS)
N_JOINT = 2  # best candidates refined jointly (knots, control points, weights) ...
JOINT_SCOUT, JOINT_ITER = 8, 50  # ... for a few steps each, then the best to convergence
FTOL = 1e-6  # relative cost decrease that ends a converging run
MAX_ITER = 100
SUBSAMPLE = 10000  # above this many points the multi-start search runs on a thinned copy
FTOL_FINE, MAX_ITER_FINE = 1e-6, 3  # then LM on all points from its knots
WORK = 2e5  # default budget of the multi-start search, in units of m * n_knots * q^2 * 25


class Record(NamedTuple):
    """One step of the search (normalised units).

    Attributes
    ----------
    start : int
        The start it belongs to; ``n_starts`` for the final choice.
    theta : ndarray, shape (n_knots,) or None
        Unit-interval interior knots (``None`` for a progress record).
    coef : ndarray or None
        Coefficients of this iterate's curve (homogeneous ``(w P, w)`` for a NURBS).
    rss : float
        Residual sum of squares of that curve on the ``n_points`` points searched.
    n_solves, work : int
        Running counts of linear solves and of work units.
    n_points : int
        Points of the data searched (fewer than all in the coarse stage of a large fit).
    progress : bool
        ``True``: no new iterate, only a bounded chunk of work done (``theta``/``coef`` None).
    """

    start: int
    theta: np.ndarray | None
    coef: np.ndarray | None
    rss: float
    n_solves: int
    work: int
    n_points: int
    progress: bool = False


def default_starts(m: int, n_knots: int, q: int) -> int:
    """Starts of the multi-start search: ``WORK / (m n_knots q^2 25)`` clipped to [1, 30].

    One LM run of ~25 iterations costs about ``m n_knots q^2 25`` (``q`` unknowns per basis
    function); titanium (m=49, 5 knots, B-spline) gets the maximum, 30 starts.
    """
    return int(np.clip(WORK / (m * max(n_knots, 1) * q * q * 25), 1, 30))


def random_start(rng: np.random.Generator, n_knots: int, eps: float) -> np.ndarray:
    """Interior knots with Dirichlet(2) gaps, all wider than ``2 eps`` (equidistant if none)."""
    for _ in range(100):
        g = rng.dirichlet(np.full(n_knots + 1, 2.0))
        if g.min() > 2 * eps:
            return np.cumsum(g)[:-1]
    return np.arange(1, n_knots + 1) / (n_knots + 1)


class CurveKind:
    """What the search needs of a curve fit: start knots, the knot problem, the fits."""

    @staticmethod
    def equidistant(n_knots: int) -> np.ndarray:
        return np.arange(1, n_knots + 1) / (n_knots + 1)

    @staticmethod
    def random_start(rng: np.random.Generator, n_knots: int, eps: float) -> np.ndarray:
        return random_start(rng, n_knots, eps)

    @staticmethod
    def problem(data: C.Data, n_knots: int, degree: int, rational: bool, alpha: float,
                eps: float, mode: str, cnt: np.ndarray) -> C.KnotProblem:
        return C.KnotProblem(data, n_knots, degree, rational, alpha, eps, mode, cnt)

    @staticmethod
    def fixed(data: C.Data, n_knots: int, theta: np.ndarray, degree: int, rational: bool,
              cnt: np.ndarray, hint: np.ndarray | None = None) -> Generator:
        return C.fixed(data, theta, degree, rational, cnt, hint)

    @staticmethod
    def joint_refine(data: C.Data, n_knots: int, theta: np.ndarray, y0: np.ndarray,
                     degree: int, alpha: float, eps: float, cnt: np.ndarray, max_iter: int
                     ) -> Generator:
        return C.joint_refine(data, theta, y0, degree, alpha, eps, cnt, max_iter=max_iter)


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and bool(np.all(np.abs(a - b) <= 1e-6))


def _distinct(thetas: list[np.ndarray], limit: int) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for th in thetas:
        if len(out) >= limit:
            break
        if not any(_same(th, o) for o in out):
            out.append(th)
    return out


class _Search:
    """The search's shared state: data, settings and the running count of solves and work."""

    def __init__(self, data: C.Data, n_knots: int, degree: int, rational: bool, alpha: float,
                 eps: float, rng: np.random.Generator, strategy: str, n_starts: int,
                 max_evaluations: int, cnt: np.ndarray, kind: Any = CurveKind):
        self.data, self.n_knots, self.degree, self.rational = data, n_knots, degree, rational
        self.alpha, self.eps, self.rng, self.strategy = alpha, eps, rng, strategy
        self.n_starts, self.max_evaluations, self.cnt = n_starts, max_evaluations, cnt
        self.kind = kind

    def fixed(self, theta: np.ndarray, hint: np.ndarray | None = None) -> Generator:
        """The kind's fixed-knot fit on ``theta`` (a chunked generator)."""
        return self.kind.fixed(self.data, self.n_knots, theta, self.degree, self.rational,
                               self.cnt, hint)

    def joint_refine(self, theta: np.ndarray, y0: np.ndarray, max_iter: int) -> Generator:
        """The kind's joint refinement from ``(theta, y0)``."""
        return self.kind.joint_refine(self.data, self.n_knots, theta, y0, self.degree,
                                      self.alpha, self.eps, self.cnt, max_iter)

    def progress(self, start: int) -> Record:
        C.mark(self.cnt)
        return Record(start, None, None, np.nan, int(self.cnt[0]), int(self.cnt[1]),
                      self.data.m, True)

    def record(self, start: int, theta: np.ndarray, coef: np.ndarray, rss: float) -> Record:
        C.mark(self.cnt)
        return Record(start, theta, coef, float(rss), int(self.cnt[0]), int(self.cnt[1]),
                      self.data.m)

    def steps(self, steps: Iterator[C.Step | None], start: int, skip_first: bool = False
              ) -> Generator[Record, None, C.Step | None]:
        """Records of a run's steps; returns its last step (``None`` if it had none)."""
        last = None
        for s in steps:
            if s is None:
                yield self.progress(start)
                continue
            if last is None and skip_first:
                last = s
                continue
            last = s
            C.mark(self.cnt)
            yield Record(start, s.theta, s.coef, s.rss, s.n_solves, s.work, self.data.m)
        return last

    def chunks(self, gen: Generator[Any, None, Any], start: int) -> Generator[Record, None, Any]:
        """Progress records while a chunked generator runs; returns its result."""
        while True:
            try:
                next(gen)
            except StopIteration as stop:
                return stop.value
            yield self.progress(start)


def search(data: C.Data, n_knots: int, degree: int, rational: bool, alpha: float, eps: float,
           rng: np.random.Generator, strategy: str, n_starts: int, max_evaluations: int,
           knots0: np.ndarray | None, seeds: tuple = (), cnt: np.ndarray | None = None,
           kind: Any = CurveKind) -> Iterator[Record]:
    """Records of the search for ``n_knots`` interior knots (see the module docstring).

    ``n_starts`` starts (1 for ``"equidistant"``); at most ``max_evaluations`` linear solves
    in the knot search. ``seeds``: ``(theta, coef)`` pairs, knots with homogeneous NURBS
    coefficients on them, candidates of the final choice. ``kind``: :class:`CurveKind` or
    a surface's (module docstring).
    """
    cnt = C.counter() if cnt is None else cnt
    s = _Search(data, n_knots, degree, rational, alpha, eps, rng, strategy, n_starts,
                max_evaluations, cnt, kind)
    equi = kind.equidistant(n_knots)
    if equi.size == 0:
        y, rss = yield from s.chunks(s.fixed(equi), 0)
        yield s.record(0, equi, y, rss)
        return
    first = start_knots = equi if knots0 is None else knots0
    mode = "raw" if strategy == "equidistant" else "jupp"
    starts = 1 if strategy == "equidistant" else n_starts
    coarse = strategy == "multistart" and data.m > SUBSAMPLE
    if coarse:
        # coarse to fine: the global search on an evenly thinned copy of the data, then LM on
        # all the data from its best knots (cost linear in m with a small constant)
        best_sub, best_rss = first, np.inf
        for rec in search(data.subsample(SUBSAMPLE), n_knots, degree, rational, alpha, eps,
                          rng, strategy, n_starts, max_evaluations, knots0, (), cnt, kind):
            yield rec
            if not rec.progress and rec.rss < best_rss:
                best_sub, best_rss = rec.theta, rec.rss
        first, starts = best_sub, 1
    prob = kind.problem(data, n_knots, degree, rational, alpha, eps, mode, cnt)
    ends: list[tuple[float, int, np.ndarray, np.ndarray]] = []
    # phase 1: every start with a loose tolerance; phase 2: the best few to convergence
    for i in range(starts):
        if prob.n_solves >= max_evaluations:
            return
        theta0 = first if i == 0 else kind.random_start(rng, n_knots, eps)
        if coarse:  # the fine stage of coarse to fine: a few steps on all the data
            ftol, iters = FTOL_FINE, MAX_ITER_FINE
        elif starts == 1:
            ftol, iters = FTOL, MAX_ITER
        else:
            ftol, iters = FTOL_SCOUT, MAX_ITER_SCOUT
        run = prob.run(prob.variables_of(theta0), ftol=ftol, max_iter=iters,
                       max_solves=max_evaluations)
        last = yield from s.steps(run.steps(), i)
        if last is not None:
            ends.append((run.cost, i, run.state.x.copy(), last.theta))
    if starts > 1:
        ends.sort(key=lambda e: e[0])
        for _, i, x0, _ in ends[:N_REFINE]:
            if prob.n_solves >= max_evaluations:
                break
            run = prob.run(x0, ftol=FTOL, max_iter=MAX_ITER, max_solves=max_evaluations)
            last = yield from s.steps(run.steps(), i, skip_first=True)
            if last is not None:
                ends.append((run.cost, i, run.state.x.copy(), last.theta))
    # the final choice, on the true residual of the full data: the best few ends of the
    # search, the start knots (``knots0`` or equidistant) and the caller's seeds
    cands = _distinct([e[3] for e in sorted(ends, key=lambda e: e[0])], N_CANDIDATES)
    extra = [*seeds, (start_knots, None)]
    if not rational:
        yield from _final_bspline(s, starts, cands, extra, [] if coarse else [start_knots])
    else:
        yield from _final_nurbs(s, starts, cands, extra, 1 if coarse else N_JOINT)


def _final_bspline(s: _Search, start: int, cands: list, extra: list, visited: list
                   ) -> Iterator[Record]:
    """Fit the knots the search did not visit on all the points (its rss is the true one)."""
    done = list(visited)
    for th, _ in extra:
        if any(_same(th, c) for c in [*cands, *done]):
            continue
        done.append(th)
        try:
            y, rss = C.finish(s.fixed(th))
        except ValueError:  # singular on these knots
            continue
        yield s.record(start, th, y, rss)


def _final_nurbs(s: _Search, start: int, cands: list, extra: list, n_joint: int
                 ) -> Iterator[Record]:
    """A NURBS: every candidate fitted with fixed knots, the best refined jointly."""
    pool = []
    for th, hint in [*((c, None) for c in cands), *extra]:
        if hint is None and any(_same(th, q[0]) for q in pool):
            continue
        try:
            y, rss = yield from s.chunks(s.fixed(th, hint), start)
        except ValueError:  # singular on these knots
            continue
        pool.append((th, y, rss))
    pool.sort(key=lambda e: e[2])
    # the search used Elsässer's solution; finish on the true residual, knots, control points
    # and weights together: a few steps from each of the best candidates, then the best of
    # those to convergence
    n_joint = min(n_joint, len(pool))
    scouts = []
    for i, (th, y, rss) in enumerate(pool):
        if i >= n_joint:
            yield s.record(start, th, y, rss)
            continue
        steps = s.joint_refine(th, y, JOINT_SCOUT if n_joint > 1 else JOINT_ITER)
        last = yield from s.steps(steps, start)
        if last is not None:
            scouts.append(last)
    if n_joint > 1 and scouts:
        best = min(scouts, key=lambda r: r.rss)
        steps = s.joint_refine(best.theta, best.coef, JOINT_ITER - JOINT_SCOUT)
        yield from s.steps(steps, start, skip_first=True)
