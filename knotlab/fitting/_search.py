"""The global free-knot search of a curve fit, as a stream of :class:`Record`.

Private; :mod:`knotlab.fitting.curve` turns the records into :class:`~.curve.FitState`.

* ``strategy="multistart"``: first the fixed-knot fits (true residual) of the start knots
  (``knots0`` or equidistant) and of the seeds, so the fit is never worse than those whatever
  the budget. Then Levenberg-Marquardt in Jupp's log-gap variables on the B-spline's residual
  (variable projection) from the start knots (``knots0``; equidistant knots come after the
  seeds, as a scout), the seeds, and ``n_starts - 1`` more starts:
  random knots (Dirichlet gaps) for the first :data:`FIRST_RANDOM` and every other one,
  *hops* in between (one of the :data:`N_HOP_TOP` best optima so far, its log gaps jittered
  by ``N(0, HOP_SIGMA^2)`` or, a curve, one or two knots moved anywhere: basin hopping). A
  scout runs with a loose tolerance and goes on to convergence if it ends within
  :data:`REFINE_WITHIN` of the best cost so far (the equidistant knots' scout after the
  seeds for that reason: searched first it had nothing to compare with and always ran to
  convergence, most of the work of a count at 13-20 knots, on Doppler 2-3 times the seed's
  cost). A NURBS scouts every other start on
  Elsässer's linearised residual (exact on NURBS data), and every end is fitted on its knots
  on the *true* residual (the better of Elsässer's solution and the B-spline, polished), then
  refined on knots, control points and weights together (:data:`JOINT_ITER` steps): its
  optima are ranked on the true residual. Every decision depends only on what came before
  it and the budget (``max_evaluations``) only cuts the stream, so the records of a smaller
  ``n_starts`` or budget are a prefix of a larger one's: more effort is never worse. Above
  :data:`SUBSAMPLE` points the search runs on an evenly thinned copy (records with
  ``n_points < m``) and :data:`MAX_ITER_FINE` LM steps on all points finish it (cost linear
  in the points), then the true-residual finish of a NURBS.
* ``strategy="equidistant"``: the paper's method, LM on the knots themselves from equidistant
  knots, the order kept by the penalty alone (a NURBS on Elsässer's residual, then the
  true-residual finish).

The fit is the best record (:mod:`.curve`).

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
MAX_ITER_SCOUT = 30
REFINE_WITHIN = 0.05  # a scout within this fraction of the best optimum's cost is refined
FIRST_RANDOM = 4  # the first starts after the start knots and seeds are random ...
N_HOP_TOP, HOP_SIGMA = 3, 0.3  # ... then random and hops (from the best optima) alternate
JOINT_ITER = 50  # LM steps on knots, control points and weights of a NURBS
FTOL = 1e-6  # relative cost decrease that ends a converging run
MAX_ITER = 100
SUBSAMPLE = 10000  # above this many points the multi-start search runs on a thinned copy
FTOL_FINE, MAX_ITER_FINE = 1e-6, 3  # then LM on all points from its knots
HARD_ALPHA = 1e15  # the order penalty's weight when an end closer than eps is searched again
MAX_STARTS = 30  # the most starts of the default search
WORK = 4e5  # default budget of the multi-start search, in units of m * n_knots * q^2 * 25


class Record(NamedTuple):
    """One step of the search (normalised units).

    Attributes
    ----------
    start : int
        The start it belongs to (0: the start knots, then the seeds, random starts, hops).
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
    """Starts of the multi-start search: ``WORK / (m n_knots q^2 25)`` clipped to
    ``[1, MAX_STARTS]``.

    One LM run of ~25 iterations costs about ``m n_knots q^2 25`` (``q`` unknowns per basis
    function); titanium (m=49, B-spline) gets the maximum, 30 starts, up to 10 knots (a NURBS
    up to 2), and 5 knots of a NURBS 16. ``WORK`` was 2e5 before issue 13's benchmark set
    showed that the searches at 9-20 knots were starved (HeaviSine 9 knots: 6 starts).
    """
    return int(np.clip(WORK / (m * max(n_knots, 1) * q * q * 25), 1, MAX_STARTS))


#: a gap counts as ``eps`` wide down to this relative shortfall (rounding of the projection)
GAP_RTOL = 1e-9


def separated(theta: np.ndarray, eps: float) -> bool:
    """Whether the unit-interval interior knots ``theta`` increase strictly and every gap
    (the ends of ``[0, 1]`` included) is at least ``eps`` (to :data:`GAP_RTOL`): an admissible
    fit's knots. The penalty ``Tail`` of the knot search is soft, so its iterates can come
    closer; such knots are :func:`separate`-d and re-fitted, never a result."""
    if theta.shape[0] == 0:
        return True
    low = eps * (1 - GAP_RTOL)
    first, last = float(theta[0]), 1.0 - float(theta[-1])
    if not (first > 0 and last > 0 and first >= low and last >= low):
        return False
    if theta.shape[0] == 1:
        return True
    g = float((theta[1:] - theta[:-1]).min())
    return g > 0 and g >= low


def room(eps: float) -> int:
    """The most interior knots that fit ``eps`` apart (ends included) in ``[0, 1]``."""
    return 10**9 if eps <= 0 else int(np.floor((1 + GAP_RTOL) / eps)) - 1


def check_separation(name: str, theta: np.ndarray, n_knots: int, eps: float) -> None:
    """Raise ``ValueError`` if ``n_knots`` knots cannot be ``eps`` apart, or if the start
    knots ``theta`` (unit interval, ``None``: none given) named ``name`` are closer."""
    if n_knots > room(eps):
        raise ValueError(f"n_knots={n_knots} knots cannot be eps={eps} of the domain apart "
                         f"(ends included): at most {room(eps)}")
    if theta is not None and not separated(theta, eps):
        g = np.diff(np.concatenate([[0.0], theta, [1.0]]))
        raise ValueError(f"{name} must be at least eps={eps} of the domain apart (ends "
                         f"included); its least gap is {g.min():.3g} of the domain")


def separate(theta: np.ndarray, eps: float) -> np.ndarray:
    """The nearest (least squares) knots to ``theta`` whose gaps are all at least ``eps``
    (ends included; needs ``(n + 1) eps <= 1``): with ``phi_j = theta_j - j eps`` the gaps are
    ``eps`` plus those of ``phi``, so it is the isotonic regression of ``phi`` (pool adjacent
    violators) clipped to ``[0, 1 - (n + 1) eps]``, plus ``j eps`` back."""
    n = theta.shape[0]
    j = np.arange(1, n + 1)
    phi = np.asarray(theta, dtype=float) - j * eps
    means: list[float] = []
    sizes: list[int] = []
    for v in phi:
        means.append(float(v))
        sizes.append(1)
        while len(means) > 1 and means[-2] > means[-1]:
            w = sizes[-2] + sizes[-1]
            means[-2] = (means[-2] * sizes[-2] + means[-1] * sizes[-1]) / w
            sizes[-2] = w
            del means[-1], sizes[-1]
    iso = np.repeat(means, sizes)
    return np.clip(iso, 0.0, max(1.0 - (n + 1) * eps, 0.0)) + j * eps


def random_start(rng: np.random.Generator, n_knots: int, eps: float) -> np.ndarray:
    """Interior knots with Dirichlet(2) gaps, all wider than ``2 eps`` (equidistant if none)."""
    for _ in range(100):
        g = rng.dirichlet(np.full(n_knots + 1, 2.0))
        if g.min() > 2 * eps:
            return np.cumsum(g)[:-1]
    return np.arange(1, n_knots + 1) / (n_knots + 1)


class CurveKind:
    """What the search needs of a curve fit: start knots, the knot problem, the fits."""

    #: every end of a NURBS search is fitted on the true residual and refined jointly (cheap
    #: for a curve); a kind without this fits only an end that beats the best knot-problem
    #: cost so far, and refines it jointly only if its fit beats every true fit so far
    every_end = True

    @staticmethod
    def equidistant(n_knots: int) -> np.ndarray:
        return np.arange(1, n_knots + 1) / (n_knots + 1)

    @staticmethod
    def parts(theta: np.ndarray, n_knots: int) -> tuple[np.ndarray, ...]:
        """The knot vectors whose gaps are kept ``eps`` apart: a curve's one."""
        return (theta,)

    @staticmethod
    def random_start(rng: np.random.Generator, n_knots: int, eps: float) -> np.ndarray:
        return random_start(rng, n_knots, eps)

    @staticmethod
    def relocate(rng: np.random.Generator, theta: np.ndarray, eps: float) -> np.ndarray:
        """A hop's move: one or two of the knots ``theta`` moved anywhere (gaps > ``2 eps``)."""
        for _ in range(100):
            th = theta.copy()
            k = min(th.shape[0], int(rng.integers(1, 3)))
            th[rng.choice(th.shape[0], size=k, replace=False)] = rng.uniform(0, 1, k)
            th.sort()
            if np.diff(np.concatenate([[0.0], th, [1.0]])).min() > 2 * eps:
                return th
        return theta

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

    def separated(self, theta: np.ndarray) -> bool:
        """Whether the free knots ``theta`` are admissible: :func:`separated` in each part."""
        return all(separated(t, self.eps) for t in self.kind.parts(theta, self.n_knots))

    def separate(self, theta: np.ndarray) -> np.ndarray:
        """``theta`` with each part :func:`separate`-d (unchanged if already separated)."""
        if self.separated(theta):
            return theta
        return np.concatenate([separate(t, self.eps)
                               for t in self.kind.parts(theta, self.n_knots)])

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

    def steps(self, steps: Iterator[C.Step | None], start: int, skip_first: bool = False,
              bspline: bool = False) -> Generator[Record, None, C.Step | None]:
        """Records of a run's steps; returns its last step (``None`` if it had none).
        ``bspline``: the run is a B-spline's in a NURBS search (its coefficients recorded as
        homogeneous ones, unit weights)."""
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
            coef = C.homogeneous(s.coef, self.data.dim) if bspline else s.coef
            yield Record(start, s.theta, coef, s.rss, s.n_solves, s.work, self.data.m)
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
    coefficients on them (``coef`` ``None`` for a B-spline), fitted first and searched from
    first. ``kind``: :class:`CurveKind` or a surface's (module docstring).

    Every decision depends only on what came before it, and the budget only cuts the stream:
    the records of a smaller ``n_starts`` or ``max_evaluations`` are a prefix of a larger
    one's, so the best record can only improve with more effort.
    """
    cnt = C.counter() if cnt is None else cnt
    s = _Search(data, n_knots, degree, rational, alpha, eps, rng, strategy, n_starts,
                max_evaluations, cnt, kind)
    equi = kind.equidistant(n_knots)
    if equi.size == 0:
        y, rss = yield from s.chunks(s.fixed(equi), 0)
        yield s.record(0, equi, y, rss)
        return
    start_knots = equi if knots0 is None else knots0
    best = _Best()
    if strategy == "multistart" and data.m > SUBSAMPLE:
        yield from _coarse(s, start_knots, best)
        return
    if strategy == "equidistant":  # the paper: LM on the knots from the start knots
        yield from _true_fit(s, 0, start_knots, None, best, joint=False)
        prob = kind.problem(data, n_knots, degree, rational, alpha, eps, "raw", cnt)
        end = yield from _local(s, prob, 0, prob.variables_of(start_knots), FTOL, MAX_ITER)
        if end is not None and (rational or not s.separated(end[2])):
            yield from _true_fit(s, 0, end[2], None, best)
        return
    # the knots are searched on the B-spline's residual (cheap, and the same ranking as a
    # NURBS's true one far more often than Elsasser's linearised residual); a NURBS is then
    # fitted on each end's knots on its true residual and refined jointly (knots, control
    # points, weights): the optima are ranked on that true residual
    probs = [kind.problem(data, n_knots, degree, False, alpha, eps, "jupp", cnt)]
    if rational:  # Elsasser's linearised residual: exact on NURBS data, so searched too
        probs.append(kind.problem(data, n_knots, degree, True, alpha, eps, "jupp", cnt))
    every = getattr(kind, "every_end", False)
    firsts = [start_knots, *(th for th, _ in seeds)]
    hints = [None, *(h for _, h in seeds)]
    for i in range(len(firsts)):  # the start knots and the seeds: fitted, then searched from
        yield from _true_fit(s, i, firsts[i], hints[i], best, joint=False)
    order = list(range(len(firsts) + n_starts - 1))
    if knots0 is None:  # the seeds (the fit with a knot fewer, plus one) are searched before
        order[: len(firsts)] = [*range(1, len(firsts)), 0]  # the equidistant knots' scout
    for i in order:
        k = i % len(probs)
        prob = probs[k]
        if prob.n_solves >= max_evaluations:
            return
        if i < len(firsts):
            x0, ftol, iters = prob.variables_of(firsts[i]), FTOL, MAX_ITER
            if i == 0 and knots0 is None:  # equidistant knots: a scout like a random start
                ftol, iters = FTOL_SCOUT, MAX_ITER_SCOUT
        else:
            x0 = _next_start(s, prob, best, i - len(firsts) + 1)
            ftol, iters = FTOL_SCOUT, MAX_ITER_SCOUT
        end = yield from _local(s, prob, i, x0, ftol, iters)
        if prob.n_solves >= max_evaluations:
            return  # cut by the budget: nothing after it (a larger budget continues it)
        if end is None:  # no step (a start whose cost is not finite): the next start
            continue
        if ftol == FTOL_SCOUT and end[0] <= (1 + REFINE_WITHIN) * best.cost[k]:
            # a promising scout, to convergence (decided on what came before only)
            refined = yield from _local(s, prob, i, end[1], FTOL, MAX_ITER, skip_first=True)
            end = end if refined is None else refined
            if prob.n_solves >= max_evaluations:
                return
        improved = end[0] < best.cost[k]
        best.cost[k] = min(best.cost[k], end[0])
        if not s.separated(end[2]):
            # the soft penalty let knots come closer than eps (no admissible fit): searched
            # again from the nearest separated knots under a hard penalty
            end = yield from _hard(s, prob, i, end)
            if prob.n_solves >= max_evaluations:
                return
        if not rational:
            if s.separated(end[2]):
                best.optimum(end[0], end[1], end[2])
                continue
            got = yield from _true_fit(s, i, end[2], None, best)  # fitted, separated
            if got is not None:
                best.optimum(got[0], prob.variables_of(got[1]), got[1])
            continue
        if not (every or improved):  # a kind whose true fits cost much: the best ends only
            continue
        got = yield from _true_fit(s, i, end[2], None, best)
        if got is not None:
            best.optimum(got[0], prob.variables_of(got[1]), got[1])


class _Best:
    """The search's running best: the optima hops start from ``(score, x, theta)`` (score:
    the knot problem's cost for a B-spline, the true rss for a NURBS), the least cost of the
    ends of each knot problem, and the least true rss of the fits (normalised units)."""

    def __init__(self) -> None:
        self.optima: list[tuple[float, np.ndarray, np.ndarray]] = []
        self.cost = [np.inf, np.inf]  # per knot problem (B-spline, Elsasser's)
        self.true = np.inf

    def optimum(self, score: float, x: np.ndarray, theta: np.ndarray) -> None:
        if not any(_same(theta, o[2]) for o in self.optima):
            self.optima.append((score, x, theta))
            self.optima.sort(key=lambda e: e[0])
            del self.optima[N_HOP_TOP:]


def _local(s: _Search, prob: Any, start: int, x0: np.ndarray, ftol: float, iters: int,
           skip_first: bool = False) -> Generator[Record, None, tuple | None]:
    """One LM run of the knot problem from ``x0``: its records; returns ``(cost, x, theta)``
    of its end (``None`` if it made no step)."""
    run = prob.run(x0, ftol=ftol, max_iter=iters, max_solves=s.max_evaluations)
    last = yield from s.steps(run.steps(), start, skip_first, s.rational and not prob.rational)
    if last is None:
        return None
    return run.cost, run.state.x.copy(), last.theta


def _hard(s: _Search, prob: Any, start: int, end: tuple) -> Generator[Record, None, tuple]:
    """An end whose knots are closer than ``eps``: LM again from the nearest separated knots
    with the order penalty weighted :data:`HARD_ALPHA` (gaps then short of ``eps`` by a
    fraction of a percent at most, which :func:`_true_fit` separates); returns its end (the
    separated knots themselves if it made no step)."""
    theta = s.separate(end[2])
    hard = s.kind.problem(s.data, s.n_knots, s.degree, prob.rational, max(s.alpha, HARD_ALPHA),
                          s.eps, "jupp", s.cnt)
    got = yield from _local(s, hard, start, hard.variables_of(theta), FTOL, MAX_ITER)
    return got if got is not None else (end[0], hard.variables_of(theta), theta)


def _next_start(s: _Search, prob: Any, best: _Best, j: int) -> np.ndarray:
    """Variables of the ``j``-th start after the first ones: random knots (Dirichlet gaps) for
    the first :data:`FIRST_RANDOM` and every odd one, otherwise a hop from one of the best
    :data:`N_HOP_TOP` optima so far: Jupp's log gaps jittered by ``N(0, HOP_SIGMA^2)``, or
    (a curve) one or two knots moved anywhere."""
    rng = s.rng
    if j <= FIRST_RANDOM or j % 2 or not best.optima:
        return prob.variables_of(s.kind.random_start(rng, s.n_knots, s.eps))
    _, x, theta = best.optima[int(rng.integers(len(best.optima)))]
    relocate = getattr(s.kind, "relocate", None)
    if relocate is None or rng.random() < 0.5:
        return x + rng.normal(0.0, HOP_SIGMA, x.shape[0])
    return prob.variables_of(relocate(rng, theta, s.eps))


def _true_fit(s: _Search, start: int, theta: np.ndarray, hint: np.ndarray | None, best: _Best,
              joint: bool = True) -> Generator[Record, None, tuple | None]:
    """The fixed-knot fit on ``theta`` on the true residual (a NURBS: Elsässer's solve, then
    the polish; ``hint`` polished too) and, a NURBS with ``joint``, LM on knots, control points
    and weights together from it (for a kind without ``every_end`` only if the fit beats every
    true fit so far). Knots closer than ``eps`` (the knot search's or the joint refinement's
    soft penalty) are :func:`separate`-d first, so every fit it records is admissible.
    Returns ``(rss, theta)`` of the end (``None`` if singular)."""
    if not s.separated(theta):
        theta, hint = s.separate(theta), None
    try:
        if s.rational and best.true == np.inf:
            # the search's first record comes at once: the B-spline on these knots (a NURBS
            # with unit weights), before the polish (long on many points)
            yb, rb = C.finish(s.kind.fixed(s.data, s.n_knots, theta, s.degree, False, s.cnt))
            best.true = rb
            yield s.record(start, theta, C.homogeneous(yb, s.data.dim), rb)
        y, rss = yield from s.chunks(s.fixed(theta, hint), start)
    except ValueError:  # singular on these knots
        return None
    yield s.record(start, theta, y, rss)
    if joint and s.rational and (getattr(s.kind, "every_end", False) or rss < best.true):
        last = yield from s.steps(s.joint_refine(theta, y, JOINT_ITER), start,
                                  skip_first=True)
        if last is not None and last.rss < rss:
            if s.separated(last.theta):
                rss, theta = last.rss, last.theta
            else:  # its knots refitted, separated
                got = yield from _true_fit(s, start, last.theta, None, best, joint=False)
                if got is not None and got[0] < rss:
                    rss, theta = got
    best.true = min(best.true, rss)
    return rss, theta


def _coarse(s: _Search, start_knots: np.ndarray, best: _Best) -> Iterator[Record]:
    """Coarse to fine, above :data:`SUBSAMPLE` points: the global search on an evenly thinned
    copy of the data, then :data:`MAX_ITER_FINE` LM steps on all the data from its best knots
    (cost linear in ``m`` with a small constant) and, a NURBS, the true-residual finish."""
    data, first, best_rss = s.data, start_knots, np.inf
    for rec in search(data.subsample(SUBSAMPLE), s.n_knots, s.degree, s.rational, s.alpha,
                      s.eps, s.rng, s.strategy, s.n_starts, s.max_evaluations, start_knots, (),
                      s.cnt, s.kind):
        yield rec
        if not rec.progress and rec.rss < best_rss:
            first, best_rss = rec.theta, rec.rss
    yield from _true_fit(s, 0, start_knots, None, best, joint=False)
    if s.cnt[0] >= s.max_evaluations:
        return
    prob = s.kind.problem(data, s.n_knots, s.degree, False, s.alpha, s.eps, "jupp", s.cnt)
    end = yield from _local(s, prob, 0, prob.variables_of(first), FTOL_FINE, MAX_ITER_FINE)
    if end is not None and (s.rational or not s.separated(end[2])) \
            and s.cnt[0] < s.max_evaluations:
        yield from _true_fit(s, 0, end[2], None, best)
