"""Least-squares approximation by NURBS and B-splines with free knots.

The second paper in ``seeds/`` (Randrianarivony & Brunnett, *Approximation by NURBS with free
knots*), completed:

* **Fixed knots** (:func:`fixed_knot_fit`): a B-spline by banded normal equations on the basis
  of the data; a NURBS by Elsässer's linear system ``(A + lambda B) y = lambda r`` (eq. 6-12;
  ``F`` and ``c`` computed once per data set, banded assembly, ``lambda`` raised tenfold until
  every weight is positive), then polished by Levenberg-Marquardt on ``(P, log w)`` against the
  true residual ``sum |X(t_i) - M_i|^2``, started from the better of that solution and the
  B-spline fit, so a NURBS never fits worse than a B-spline on the same knots.
* **Free knots** (:func:`fit`): variable projection, the knots are the only unknowns; the
  residuals are ``S_i + alpha * Tail(T)`` (eq. 17) with ``Tail = sum R(gap - eps)`` (eq. 18),
  ``R(x) = (-x)^3`` for ``x <= 0``, gaps to the domain ends included. Levenberg-Marquardt
  (compiled; Marquardt scaling, Nielsen's damping; one engine, :mod:`._lm`, for the knot
  search, the polish and the joint refinement) with a *forward-difference* Jacobian in the
  knots: step ``1e-7`` of the domain; each column re-solves the band system updated only on the
  support window of the moved knot; ``J^T J`` is accumulated without storing ``J`` (for a
  B-spline through ``J = N Delta + E``, touching only the window entries). The Jacobian agrees
  with central differences to ~1e-4 (tested). The global search and the final choice of a
  NURBS on its true residual are described in :mod:`._search`; the fit is the best iterate of
  the search (on all the data, knots strictly increasing), so it is never worse than
  :func:`fixed_knot_fit` on its start knots (tested), and data sampled from a NURBS with as
  many knots are reproduced to rounding error.
* **Coarse to fine over the count** (``strategy="multistart"``, up to 10 000 points): a fit
  with ``n`` knots fits every count ``0, 1, ..., n`` in turn; from the second count on, the
  first starts are the previous count's fit with one knot inserted (mid-span where the residual
  is largest; for a NURBS its coefficients, the same curve, are polished too). Every count
  below ``n`` gets the default search, so it is exactly the default fit with that many knots,
  and the rss of the default call never increases with the count (by construction: the
  inserted knot leaves the curve unchanged).
* ``n_knots="auto"`` first *selects* the count, then fits it. The selection scan fits the
  counts ``0, 1, ...`` in turn with one start each (the previous count's fit plus one
  inserted knot, then the equidistant knots' scout; no random start, no hop): it draws
  nothing from ``rng``, so the count it picks is the same for every seed, by construction. A
  count is taken over the one chosen before it only if its criterion (BIC, AIC or GCV) is
  lower by more than :data:`._run.AUTO_GAIN` (2, AIC/BIC) or the fraction
  :data:`._run.AUTO_TOL` (GCV), and the scan stops after :data:`AUTO_PATIENCE` (2) counts in
  a row that are not (forward selection with a look-ahead of two counts: a jump of a linear
  spline needs two knots). Then the count picked gets the default fit with that many knots
  (exactly ``fit(n_knots=n)`` with the same ``rng``, ``n_starts`` and ``max_evaluations``),
  unless the scan's own fit of that count is better (then that is the fit). The criterion
  reported is the scan's; the fit's rss is at most the scan's at that count. When the scan
  searched every count with the default multi-start search instead, the count depended on
  the seed where the criterion is flat (titanium NURBS 3, 3, 4, 3, 4; Doppler 14, 14, 14,
  11, 11 over ``rng=0..4``).

:func:`fit_states` returns the run as a :class:`FitRun`: an iterator of :class:`FitState` whose
``result()`` builds the :class:`FitResult` from the states consumed so far; :func:`fit` is that
run exhausted, so the function, the stream and the dashboard never disagree. A state comes at
least every :data:`~._core.CHUNK_WORK` work units (about 0.02 s of CPU) plus one step, whatever
the data size, and the chunking never changes the computation.

Units: ``alpha`` and ``eps`` act on the parameter domain mapped to ``[0, 1]`` (the paper's
Remark 1) and on the points shifted to zero mean and scaled to unit RMS.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .. import _checks
from ..geometry.nurbs import NurbsCurve
from . import _core as C
from . import _run as R
from . import _search as S
from .params import METHODS, parametrize

__all__ = ["FitResult", "FitRun", "FitState", "check_settings", "fit", "fit_states",
           "fixed_knot_fit"]

STRATEGIES = ("multistart", "equidistant")
CRITERIA = ("bic", "aic", "gcv")
#: the largest ``alpha``: above it the penalised cost ``n (alpha Tail)^2`` can overflow
ALPHA_MAX = 1e100
#: the largest coefficient (normalised units: the points have unit RMS) of an admissible fit
COEF_MAX = 1e6
#: ``n_knots="auto"`` stops once this many counts in a row did not improve on the chosen one
#: (:func:`._run.improves`): forward selection with a look-ahead of two counts, since some
#: features need two knots before the criterion drops (a jump of a linear spline: HeaviSine
#: picks 8 knots with a look-ahead of one, 10 with two; mcycle 0 and 4). A longer look-ahead
#: reaches counts where the criterion is flat (4: Doppler 19 knots instead of 14, the least
#: BIC of the scan to 20 knots)
AUTO_PATIENCE = 2


@dataclass(frozen=True)
class FitState(R.KnotState):
    """One state of the free-knot fit (the dashboard animates these): the fields of
    :class:`._run.KnotState` (``iteration``, ``rss``, ``free_knots`` (the interior knots,
    ``(n_knots,)``), ``n_evaluations``, ``start``, ``best_rss``, ``n_knots`` (an int),
    ``n_points``, ``work``) and

    Attributes
    ----------
    curve : NurbsCurve
        The curve of this iterate (built on first access).
    """

    @property
    def curve(self) -> NurbsCurve:
        """The curve of this iterate (built on first access)."""
        return R.built(self)


@dataclass(frozen=True)
class FitResult:
    """The result of :func:`fit` (and of :meth:`FitRun.result`).

    Attributes
    ----------
    curve : NurbsCurve
        The fitted curve (weights all ones for ``rational=False``).
    rss : float
        ``sum_i |curve(t_i) - M_i|^2``.
    n_evaluations : int
        Linear solves done by the run.
    trace : dict
        Equal-length arrays ``iteration``, ``rss``, ``n_evaluations``, ``start``, ``best_rss``,
        ``n_knots``, ``n_points``, ``work``, one entry per state, and ``free_knots``, the list
        of their interior knots.
    aic, bic : float
        ``N log(rss/N) + 2 p`` and ``N log(rss/N) + p log N`` with ``N = m * dim``
        observations and ``p`` = control-point coordinates + free weights + free knots.
    params : ndarray, shape (m,)
        The data parameters used (computed ones for ``params="chord"`` etc.).
    n_knots : int
        Number of interior knots.
    criterion : dict or None
        For ``n_knots="auto"``: arrays ``n_knots``, ``rss`` and the criterion's values (key is
        its name) of every count the selection scan fitted to its end (one start each, the
        same for every seed), and ``name``.
    seconds : float
        Wall time spent computing the states.
    """

    curve: NurbsCurve
    rss: float
    n_evaluations: int
    trace: dict = field(repr=False)
    aic: float
    bic: float
    params: np.ndarray = field(repr=False)
    n_knots: int = 0
    criterion: dict | None = field(default=None, repr=False)
    seconds: float = 0.0

    @property
    def free_knots(self) -> np.ndarray:
        """Interior knots of the fitted curve."""
        return self.curve.interior_knots


# --------------------------------------------------------------------------------------------
# boundary checks
# --------------------------------------------------------------------------------------------
class _Settings(NamedTuple):
    n_knots: int | str
    degree: int
    rational: bool
    alpha: float
    eps: float
    strategy: str
    n_starts: int | None
    max_evaluations: int | None
    criterion: str
    max_knots: int | None


def _optional_count(name: str, value: Any, low: int) -> int | None:
    return None if value is None else _checks.integer(name, value, low=low)


def _settings(n_knots: Any, degree: Any, rational: Any, alpha: Any, eps: Any, strategy: Any,
              n_starts: Any, max_evaluations: Any, criterion: Any, max_knots: Any) -> _Settings:
    if isinstance(n_knots, str):
        if n_knots != "auto":
            raise ValueError(f"n_knots must be an integer >= 0 or 'auto', got {n_knots!r}")
    else:
        n_knots = _checks.integer("n_knots", n_knots, low=0)
    return _Settings(
        n_knots,
        _checks.integer("degree", degree, low=1),
        _checks.boolean("rational", rational),
        _checks.number("alpha", alpha, low=0.0, high=ALPHA_MAX),
        _checks.number("eps", eps, low=0.0, high=0.5, high_open=True),
        _checks.choice("strategy", strategy, STRATEGIES),
        _optional_count("n_starts", n_starts, 1),
        _optional_count("max_evaluations", max_evaluations, 1),
        _checks.choice("criterion", criterion, CRITERIA),
        _optional_count("max_knots", max_knots, 0),
    )


def check_settings(*, n_knots: Any = "auto", degree: Any = 3, rational: Any = True,
                   alpha: Any = 1e9, eps: Any = 1e-3, strategy: Any = "multistart",
                   n_starts: Any = None, max_evaluations: Any = None, criterion: Any = "bic",
                   max_knots: Any = None) -> None:
    """Check the settings of :func:`fit` that need no data: the very checks :func:`fit` makes
    first (a sweep calls it for every configuration before it runs any).

    Raises
    ------
    TypeError
        A setting of the wrong type (``max_knots=2.5``, ``alpha="1e9"``, ``rational="no"``).
    ValueError
        A setting out of range (``alpha`` must lie in ``[0, ALPHA_MAX]``, ``eps`` in
        ``[0, 0.5)``, counts ``>= 0`` or ``>= 1``, a strategy or criterion not known).
    """
    _settings(n_knots, degree, rational, alpha, eps, strategy, n_starts, max_evaluations,
              criterion, max_knots)


def _prepare(params: Any, points: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(params, str):
        if params not in METHODS:
            raise ValueError(f"params must be an array or one of {METHODS}, got {params!r}")
        _, p = C.check_data(np.arange(np.asarray(points).shape[0] if np.ndim(points) else 0,
                                      dtype=float), points)
        return C.check_data(parametrize(p, params), p)
    return C.check_data(params, points)


def _check_count(data: C.Data, n_knots: int, degree: int) -> None:
    n_basis = n_knots + degree + 1
    distinct = np.unique(data.u).shape[0]
    if distinct < n_basis:
        raise ValueError(
            f"too few distinct parameters: {distinct} < n_basis = n_knots + degree + 1 = "
            f"{n_basis} (Schoenberg-Whitney); use fewer knots or a lower degree"
        )


def _interior0(knots0: Any, data: C.Data, n_knots: int, eps: float) -> np.ndarray | None:
    if knots0 is None:
        S.check_separation("knots0", None, n_knots, eps)
        return None
    try:
        k = np.array(knots0, dtype=float).ravel()
    except (TypeError, ValueError):
        raise TypeError(f"knots0 must be an array of numbers, got {knots0!r}") from None
    if k.shape != (n_knots,):
        raise ValueError(f"knots0 must have n_knots={n_knots} values, got {k.shape[0]}")
    th = (k - data.a) / data.width
    if not (np.all(np.isfinite(th)) and np.all(np.diff(th) > 0) and (th.size == 0 or (
            th.min() > 0 and th.max() < 1))):
        raise ValueError(f"knots0 must increase strictly inside the data's domain, got {k}")
    S.check_separation("knots0", th, n_knots, eps)
    return th


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
def fixed_knot_fit(params: Any, points: Any, knots: Any, degree: int = 3,
                   rational: bool = True) -> NurbsCurve:
    """Least-squares NURBS (or B-spline) on given knots.

    Parameters
    ----------
    params : array_like, shape (m,) or {"uniform", "chord", "centripetal"}
        Parameters ``t_i`` of the data, or how to compute them from the points.
    points : array_like, shape (m, dim) or (m,)
    knots : array_like
        Either the interior knots ``(n_knots,)`` (the domain is then ``[min t, max t]``) or a
        full clamped knot vector ``(n_basis + degree + 1,)`` whose domain covers the data.
    degree : int, optional
    rational : bool, optional
        ``True``: NURBS (Elsässer's solve and the B-spline fit, each polished on the true
        residual when Elsässer's is the better start, the better polish kept); ``False``:
        B-spline.

    Returns
    -------
    NurbsCurve

    Raises
    ------
    ValueError
        Non-finite data, lengths that differ, knots out of order or outside the data, or
        knots that violate the Schoenberg-Whitney condition for the data (the message quotes
        the knots in the caller's units).
    TypeError
        ``degree`` not an integer, ``rational`` not a bool, data not numbers.
    """
    degree = _checks.integer("degree", degree, low=1)
    rational = _checks.boolean("rational", rational)
    t, p = _prepare(params, points)
    k = np.array(knots, dtype=float).ravel()
    if not np.isfinite(k).all():
        i = int(np.argmax(~np.isfinite(k)))
        raise ValueError(f"knots must be finite; knots[{i}]={k[i]}")
    full = (k.size >= 2 * degree + 2 and np.all(k[: degree + 1] == k[0])
            and np.all(k[-degree - 1:] == k[-1]))
    if full:
        a, b = float(k[0]), float(k[-1])
        if not (a <= t.min() and t.max() <= b):
            raise ValueError(
                f"knots: the domain [{a}, {b}] must contain every parameter, got "
                f"[{t.min()}, {t.max()}]"
            )
        interior = k[degree + 1: -degree - 1]
        data = C.Data(t, p, (a, b))
    else:
        interior = k
        data = C.Data(t, p)
        a, b = data.a, data.a + data.width
        out = (interior <= a) | (interior >= b)
        if out.any():
            i = int(np.argmax(out))
            raise ValueError(
                f"interior knots must lie strictly inside ({a}, {b}); knots[{i}]={interior[i]}"
            )
    from ..geometry.nurbs import validate_knots

    user_knots = np.concatenate([np.full(degree + 1, a), interior, np.full(degree + 1, b)])
    validate_knots(user_knots, user_knots.size - degree - 1, degree)
    C.check_schoenberg_whitney(data.t, user_knots, degree)
    theta = (interior - data.a) / data.width
    y, _ = C.finish(C.fixed(data, theta, degree, rational, C.counter(), both=True))
    return data.curve(theta, y, degree, rational)


# --------------------------------------------------------------------------------------------
# free knots: the run
# --------------------------------------------------------------------------------------------
def _n_par(data: C.Data, n_knots: int, degree: int, rational: bool) -> int:
    """Parameters of a fit: control-point coordinates, free weights, free knots."""
    n_basis = n_knots + degree + 1
    return n_basis * data.dim + (n_basis - 1 if rational else 0) + n_knots


def _insert_seed(data: C.Data, best: FitState, eps: float, rational: bool
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """The knots of ``best`` plus one, and (NURBS) its curve's coefficients on them.

    The new knot goes to the middle of the knot span (domain ends included) with the largest
    residual sum of squares among spans wider than ``4 eps``; inserting a knot (Boehm) leaves
    the curve unchanged, so the fit on the seed can only be as good or better.
    """
    theta = (best.free_knots - data.a) / data.width
    edges = np.concatenate([[0.0], theta, [1.0]])
    r2 = C.squared_residuals(data, theta, best.curve)
    span = np.clip(np.searchsorted(edges, data.u, side="right") - 1, 0, edges.size - 2)
    ss = np.bincount(span, weights=r2, minlength=edges.size - 1)
    ss[np.diff(edges) <= 4 * eps] = -1.0
    j = int(np.argmax(ss))
    new = 0.5 * (edges[j] + edges[j + 1])
    th = np.sort(np.append(theta, new))
    if not rational:
        return th, None
    c = best.curve.insert_knot(data.knots_units(new))
    w = c.weights
    pts = (c.control_points - data.center) / data.scale
    return th, np.hstack([pts * w[:, None], w[:, None]]).ravel()


class FitRun(R.KnotRun):
    """A free-knot fit as a run: an iterator of :class:`FitState` with :meth:`result`.

    Returned by :func:`fit_states` (the arguments are checked there, before the first state).
    Iterating computes the fit state by state; stopping is just not asking for the next one.
    :meth:`result` builds the :class:`FitResult` from the states consumed so far; after the
    last state it is exactly :func:`fit`'s result, and the last state is the fit's curve. The
    run's machinery is :class:`._run.KnotRun`, shared with surfaces.
    """

    def __init__(self, t: np.ndarray, data: C.Data, s: _Settings, rng: np.random.Generator,
                 knots0: np.ndarray | None):
        self._t = t
        super().__init__(data, s, rng, knots0)

    @property
    def _strategy(self) -> str:
        return self._s.strategy

    def _check_count(self, n_knots: int) -> None:
        _check_count(self._data, n_knots, self._s.degree)

    def _default_starts(self, n_knots: int) -> int:
        q = self._data.dim + (1 if self._s.rational else 0)
        return S.default_starts(min(self._data.m, S.SUBSAMPLE), n_knots, q)

    def _n_par(self, n_knots: int) -> int:
        return _n_par(self._data, n_knots, self._s.degree, self._s.rational)

    # -- the stream -----------------------------------------------------------------------
    def _stream_counts(self) -> Iterator[FitState]:
        s = self._s
        if s.n_knots != "auto":
            yield from self._fit(s.n_knots)
            return
        yield from self._select()
        if self._picked is not None and s.strategy == "multistart":
            yield from self._fit(self._picked.n_knots)

    def _fit(self, n_knots: int) -> Iterator[FitState]:
        """The states of the fit with ``n_knots`` (what ``fit(n_knots=n_knots)`` streams)."""
        s, data = self._s, self._data
        if s.strategy != "multistart" or data.m > S.SUBSAMPLE:
            yield from self._fit_count(n_knots, self._knots0, ())
            return
        # coarse to fine: every count 0 .. n_knots, each seeded with the previous one's fit
        # plus one inserted knot (the default search at every count below n_knots, so that
        # part is exactly the default fit with fewer knots: rss(n + 1) <= rss(n))
        for n in range(n_knots + 1):
            seed = self._seed(self._counts)
            theta0 = self._knots0 if n == n_knots else None
            yield from self._fit_count(n, theta0, seed, n == n_knots)

    def _seed(self, counts: list[R.Count]) -> tuple:
        """The seeds of the next count after ``counts``: the last one's fit plus one knot."""
        if not counts or counts[-1].best is None:
            return ()
        return (_insert_seed(self._data, counts[-1].best, self._s.eps, self._s.rational),)

    def _select(self) -> Iterator[FitState]:
        """``n_knots="auto"``'s scan (module docstring): the counts ``0, 1, ...`` with one
        start each, no random draw, by forward selection; sets ``self._picked``."""
        s, data = self._s, self._data
        top = np.unique(data.u).shape[0] - s.degree - 1
        if top < 0:
            _check_count(data, 0, s.degree)
        kmax = min(30, max(top - 1, 0)) if s.max_knots is None else min(s.max_knots, top)
        kmax = min(kmax, S.room(s.eps))
        forward = R.Forward(s.criterion)
        for n in range(kmax + 1):
            yield from self._fit_count(n, None, self._seed(self._scan), select=True)
            forward.add(self._scan[-1])
            if forward.since >= AUTO_PATIENCE:
                break
        self._picked = forward.picked

    def _make_state(self, rec: S.Record, count: R.Count, rss: float, best_rss: float
                    ) -> FitState:
        data, s = self._data, self._s
        build = functools.partial(data.curve, rec.theta, rec.coef, s.degree, s.rational)
        return FitState(self._iteration, rss, data.knots_units(rec.theta), rec.n_solves,
                        rec.start, best_rss, count.n_knots, rec.n_points, int(self._cnt[1]),
                        build)

    def _admissible(self, state: FitState, rec: S.Record, count: R.Count) -> bool:
        # knots strictly increasing inside the domain, every gap (ends included) at least eps
        # of it (the search's penalty is soft: its iterates may come closer, never a result),
        # and coefficients within COEF_MAX of the data's scale (larger ones cancel: their
        # residual is not the curve's to rounding)
        fk, data = state.free_knots, self._data
        if not np.max(np.abs(rec.coef), initial=0.0) <= COEF_MAX:
            return False
        return S.separated(rec.theta, self._s.eps) and (fk.size == 0 or (
            bool(np.all(fk[1:] > fk[:-1])) and fk[0] > data.a and fk[-1] < data.a + data.width))

    # -- the result -----------------------------------------------------------------------
    def result(self) -> FitResult:
        """The fit from the states consumed so far (:func:`fit`'s result once exhausted).

        Raises
        ------
        ValueError
            If no state has been consumed yet.
        """
        data = self._data

        def rss_all(state: FitState) -> float:  # stopped in the coarse stage: all points
            return float(np.sum((state.curve.evaluate(data.t) - data.p) ** 2))

        chosen, rss, aic, bic, trace, criterion = self._summary(rss_all)
        return FitResult(chosen.curve, rss, int(self._states[-1].n_evaluations), trace, aic,
                         bic, self._t, chosen.n_knots, criterion, self._seconds)


def fit_states(params: Any, points: Any, *, n_knots: int | str, degree: int = 3,
               rational: bool = True, alpha: float = 1e9, eps: float = 1e-3, rng: Any = None,
               strategy: str = "multistart", n_starts: int | None = None,
               max_evaluations: int | None = None, knots0: Any = None,
               criterion: str = "bic", max_knots: int | None = None) -> FitRun:
    """The free-knot fit as a run of :class:`FitState` (:func:`fit` is this run exhausted).

    Same arguments as :func:`fit`, checked here, before the first state. The states: every
    accepted Levenberg-Marquardt iterate of every start and every fixed-knot fit and joint
    refinement of its end (of every count fitted on the way, ``FitState.n_knots`` telling
    which: the counts ``0 .. n_knots`` of the coarse-to-fine scan, or those ``"auto"``
    scanned), and a progress state (the last iterate again,
    with the evaluations so far) after any chunk of about :data:`~._core.CHUNK_WORK` work
    units without a new iterate, so a state comes about every 0.02 s of CPU at the latest.
    Above 10 000 points the search first runs on a thinned copy of the data
    (``n_points < m``). The last state is the fit.

    Returns
    -------
    FitRun
        Iterate it for the states; ``result()`` gives the :class:`FitResult` so far.
    """
    s = _settings(n_knots, degree, rational, alpha, eps, strategy, n_starts, max_evaluations,
                  criterion, max_knots)
    gen = np.random.default_rng(rng)
    t, p = _prepare(params, points)
    data = C.Data(t, p)
    th0 = R.start_knots(s, knots0, lambda n: _check_count(data, n, s.degree),
                        lambda k: _interior0(k, data, s.n_knots, s.eps))
    return FitRun(t, data, s, gen, th0)


def fit(params: Any, points: Any, *, n_knots: int | str, degree: int = 3,
        rational: bool = True, alpha: float = 1e9, eps: float = 1e-3, rng: Any = None,
        strategy: str = "multistart", n_starts: int | None = None,
        max_evaluations: int | None = None, knots0: Any = None, criterion: str = "bic",
        max_knots: int | None = None) -> FitResult:
    """Least-squares NURBS (or B-spline) approximation with free knots.

    Exactly ``run = fit_states(...); exhaust run; return run.result()``.

    Parameters
    ----------
    params : array_like, shape (m,) or {"uniform", "chord", "centripetal"}
        Parameters ``t_i`` of the data, or how to compute them from an ordered point cloud.
    points : array_like, shape (m, dim) or (m,)
        The data ``M_i``; their squared distances to their mean must add up to at most
        ``1e300`` (so every residual sum of squares is a finite float).
    n_knots : int or "auto"
        Number of free interior knots; ``"auto"`` scans ``0, 1, ...`` with one start per
        count and no random draw (the count is the same for every ``rng``), keeps the last
        count whose ``criterion`` is lower than the count kept before it by more than
        :data:`._run.AUTO_GAIN` (AIC, BIC; GCV: the fraction :data:`._run.AUTO_TOL`),
        stopping after :data:`AUTO_PATIENCE` (2) counts in a row that are not (or at
        ``max_knots``): forward selection with a look-ahead of two counts; then fits that
        count as ``n_knots=n`` would (module docstring).
    degree : int, optional
        Polynomial degree (default 3, cubic).
    rational : bool, optional
        NURBS (default) or B-spline (``False``).
    alpha : float, optional
        Weight of the order penalty ``Tail`` (eq. 17), default ``1e9``, at most ``1e100``.
    eps : float, optional
        Minimum gap between neighbouring knots (and to the ends) as a fraction of the domain
        (eq. 18), in ``[0, 0.5)``, default ``1e-3``. The search's penalty is soft (its
        iterates may come closer); a fit's knots are always at least ``eps`` apart: an end
        closer than that is searched again from the nearest separated knots under a hard
        penalty and refitted on separated knots, never returned as it is.
    rng : numpy.random.Generator, int or None
        Random starts and hops of the multi-start search.
    strategy : {"multistart", "equidistant"}
        ``"multistart"`` (default): per count of knots (0 up to ``n_knots``, see the module
        docstring), Levenberg-Marquardt in Jupp's log-gap variables on the B-spline's
        residual (variable projection) from, in this order, ``knots0`` (if given), the
        previous count's fit plus one knot, the equidistant knots, random knots (Dirichlet gaps;
        the first 4, then every other start) and hops (one of the 3 best optima so far with
        its log gaps jittered, or one or two knots moved anywhere); each scout runs with a
        loose tolerance and goes on to convergence if it comes within 5 % of the best cost
        so far. A NURBS also scouts every other start on Elsässer's linearised residual,
        and every end is fitted on its knots on the *true* residual (Elsässer's solve or the
        B-spline, polished), then refined on knots, control points and weights together
        (50 LM steps); the optima are ranked, and the fit chosen, on that true residual.
        Every decision depends only on what came before it, so a larger ``n_starts`` or
        ``max_evaluations`` only appends to the search: the fit never gets worse with more
        effort (same ``rng``). ``"equidistant"``: the paper's method, LM on the knots from
        equidistant knots (one count, no scan).
    n_starts : int, optional
        Starts of the search at the count ``n_knots`` (for ``"auto"``, the count picked): the
        start knots and ``n_starts - 1`` random starts and hops (the previous count's seed
        comes on top; the counts below ``n_knots`` always get the default). Default
        ``WORK / (m n_knots q^2 25)`` clipped to ``[1, 30]``, ``WORK = 4e5``, ``q`` =
        unknowns per control point (``dim``, or ``dim + 1`` for a NURBS), ``m`` at most
        10 000: about the same work at every count, so the default call costs about
        ``n_knots + 1`` times one count's search. On this project's 2-core machine that is
        0.1-1.5 s of CPU per fit on the benchmark set of ``bench/fit_cases`` (49-256 points,
        up to 20 knots; ``bench/bench_fit.py --cases`` prints the figures).
    max_evaluations : int, optional
        Budget of linear solves of the search at the count ``n_knots`` (each Jacobian column
        is one; for ``n_knots="auto"`` at the count picked, not in the selection scan);
        default unlimited. The search stops where
        the budget ends (what it found so far is kept).
    knots0 : array_like, shape (n_knots,), optional
        First start instead of the equidistant knots, at least ``eps`` of the domain apart
        (ends included). The fit is never worse than :func:`fixed_knot_fit` on the first
        start.
    criterion : {"bic", "aic", "gcv"}
        For ``n_knots="auto"``.
    max_knots : int, optional
        Largest count tried by ``n_knots="auto"`` (default: ``min(30, m_distinct - degree - 2)``);
        the scan also stops once the criterion has not improved for :data:`AUTO_PATIENCE` (2)
        counts.

    Returns
    -------
    FitResult

    Raises
    ------
    TypeError
        A setting of the wrong type (see :func:`check_settings`), data that are not numbers.
    ValueError
        Non-finite or too large data, differing lengths, all parameters equal, bad settings,
        fewer distinct parameters than basis functions (Schoenberg-Whitney), more knots than
        fit ``eps`` apart, ``knots0`` closer than ``eps``.
    """
    run = fit_states(params, points, n_knots=n_knots, degree=degree, rational=rational,
                     alpha=alpha, eps=eps, rng=rng, strategy=strategy, n_starts=n_starts,
                     max_evaluations=max_evaluations, knots0=knots0, criterion=criterion,
                     max_knots=max_knots)
    for _ in run:
        pass
    return run.result()
