"""Least-squares NURBS and B-spline surfaces with free knots (issue 15).

The free-knot paper (Randrianarivony & Brunnett) ends with surfaces as future work; this is
its method on tensor-product patches, built from the curve fit's parts (:mod:`.curve`):

* **Fixed knots**: for a pair of knot vectors, a B-spline by its normal equations, a NURBS by
  the surface analogue of Elsässer's system ``(A + lambda B) y = lambda r`` (positive weights;
  per-point blocks ``Z_i`` as for curves), then the polish on the true residual
  ``sum |S(u_i, v_i) - z_i|^2``, started from the better of that solution and the B-spline fit.
  Gridded data use the Kronecker structure: the basis is evaluated on the two axes only and
  the normal equations are summed per grid row before the u basis spreads them (no
  ``(mu mv) x (nu nv)`` matrix, dense or sparse, is ever formed); scattered data the same
  sums over the points' sparse tensor-product rows.
* **Free knots**: variable projection over both knot vectors, Levenberg-Marquardt (the one
  engine, :mod:`._lm`) on the residuals ``S_i + alpha (Tail_u + Tail_v)``: the order penalty
  (eq. 17/18) with ``eps`` separation in each direction, Jupp's log gaps per direction,
  forward-difference knot Jacobian (one solve per knot). The global search of the curve fit
  (:mod:`._search`: the start knots, random starts, the best refined, the final choice of a
  NURBS on its true residual with a joint refinement of knots, control points and weights).
* ``n_knots="auto"`` walks the pairs from ``(0, 0)``, each step adding a knot in u or in v
  (both tried, each with one start: the previous fit with one knot inserted where the
  residual is largest; no random start, so the walk is the same for every seed) and keeping
  the better by the curve's criterion (BIC, AIC or GCV); it stops once the criterion has not
  improved on the pair chosen (:func:`._run.improves`: by more than :data:`._run.AUTO_GAIN`
  for AIC/BIC) for :data:`~.curve.AUTO_PATIENCE` steps, and picks the pair
  :func:`._run.pick` chooses (forward selection over the pairs in the order fitted). That
  pair then gets the default fit (exactly ``fit_surface(n_knots=pair)``), unless the walk's
  own fit of it is better.

:func:`fit_surface_states` returns the run as a :class:`SurfaceFitRun` (an iterator of
:class:`SurfaceFitState` with ``result()``); :func:`fit_surface` is that run exhausted. States
come after bounded work (at most about :data:`~._core.CHUNK_WORK` units plus one linear solve)
and the chunking never changes the result.

Units: ``alpha`` and ``eps`` act on the parameter domain mapped to the unit square and on the
values shifted to zero mean and scaled to unit RMS.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from .. import _checks
from ..geometry.nurbs import NurbsCurve, NurbsSurface
from . import _core as C
from . import _run as R
from . import _search as S
from . import _surface_core as SC
from . import _surface_kernels as K
from .curve import ALPHA_MAX, AUTO_PATIENCE, CRITERIA

__all__ = ["SurfaceFitResult", "SurfaceFitRun", "SurfaceFitState", "fit_surface",
           "fit_surface_states"]

Pair = tuple[int, int]
#: default number of starts is this budget of work units over one LM run's estimate
START_WORK = 6e8
#: the largest count ``n_knots="auto"`` tries in a direction (unless ``max_knots``)
AUTO_MAX = 12


@dataclass(frozen=True)
class SurfaceFitState(R.KnotState):
    """One state of the free-knot surface fit (what a dashboard draws live): the fields of
    :class:`._run.KnotState` (``iteration``, ``rss``, ``free_knots`` (u-interior then
    v-interior knots, ``(n_knots[0] + n_knots[1],)``), ``n_evaluations``, ``start``,
    ``best_rss``, ``n_knots`` (the pair ``(u, v)``), ``n_points``, ``work``) and

    Attributes
    ----------
    free_knots_u, free_knots_v : ndarray
        The u- and v-interior knots of this iterate (caller's units).
    surface : NurbsSurface
        The surface of this iterate (built on first access).
    """

    @property
    def free_knots_u(self) -> np.ndarray:
        """The u-interior knots."""
        return self.free_knots[: self.n_knots[0]]

    @property
    def free_knots_v(self) -> np.ndarray:
        """The v-interior knots."""
        return self.free_knots[self.n_knots[0]:]

    @property
    def surface(self) -> NurbsSurface:
        """The surface of this iterate (built on first access)."""
        return R.built(self)


@dataclass(frozen=True)
class SurfaceFitResult:
    """The result of :func:`fit_surface` (and of :meth:`SurfaceFitRun.result`).

    Attributes
    ----------
    surface : NurbsSurface
        The fitted surface (weights all ones for ``rational=False``), on the data's domain.
    rss : float
        ``sum_i |surface(u_i, v_i) - z_i|^2`` over all data points.
    n_evaluations : int
        Linear solves done by the run.
    trace : dict
        Equal-length arrays ``iteration``, ``rss``, ``n_evaluations``, ``start``, ``best_rss``,
        ``n_points``, ``work`` and ``n_knots`` (shape ``(n_states, 2)``), one entry per state,
        and ``free_knots``, the list of their free knots (u then v).
    aic, bic : float
        As for curves (:class:`~.curve.FitResult`), ``N = m dim`` observations and ``p`` =
        control-point coordinates + free weights + free knots.
    n_knots : tuple of int
        ``(u, v)`` interior knot counts.
    grid : bool
        Whether the data were gridded.
    criterion : dict or None
        For ``n_knots="auto"``: arrays ``n_knots`` ``(n, 2)``, ``rss`` and the criterion's
        values (key: its name) of every pair the walk fitted to its end (one start each, the
        same for every seed), and ``name``.
    seconds : float
        Wall time spent computing the states.
    """

    surface: NurbsSurface
    rss: float
    n_evaluations: int
    trace: dict = field(repr=False)
    aic: float
    bic: float
    n_knots: Pair = (0, 0)
    grid: bool = True
    criterion: dict | None = field(default=None, repr=False)
    seconds: float = 0.0

    @property
    def free_knots(self) -> np.ndarray:
        """The fitted surface's interior knots, u then v."""
        ku, kv = self.surface.interior_knots
        return np.concatenate([ku, kv])

    @property
    def free_knots_u(self) -> np.ndarray:
        return self.surface.interior_knots[0]

    @property
    def free_knots_v(self) -> np.ndarray:
        return self.surface.interior_knots[1]


# --------------------------------------------------------------------------------------------
# boundary checks
# --------------------------------------------------------------------------------------------
class _Settings(NamedTuple):
    n_knots: Pair | str
    degree: Pair
    rational: bool
    alpha: float
    eps: float
    n_starts: int | None
    max_evaluations: int | None
    criterion: str
    max_knots: Pair | None


def _pair(name: str, value: Any, low: int) -> Pair:
    """An int or a ``(u, v)`` pair of ints, each ``>= low``, as a pair."""
    if isinstance(value, tuple | list | np.ndarray) and not isinstance(value, str):
        if len(value) != 2:
            raise ValueError(f"{name} must be an integer or a (u, v) pair, got {value!r}")
        return (_checks.integer(f"{name}[0]", value[0], low=low),
                _checks.integer(f"{name}[1]", value[1], low=low))
    n = _checks.integer(name, value, low=low)
    return n, n


def _settings(n_knots: Any, degree: Any, rational: Any, alpha: Any, eps: Any, n_starts: Any,
              max_evaluations: Any, criterion: Any, max_knots: Any) -> _Settings:
    if isinstance(n_knots, str):
        if n_knots != "auto":
            raise ValueError(f"n_knots must be an integer, a (u, v) pair or 'auto', "
                             f"got {n_knots!r}")
    else:
        n_knots = _pair("n_knots", n_knots, 0)
    return _Settings(
        n_knots,
        _pair("degree", degree, 1),
        _checks.boolean("rational", rational),
        _checks.number("alpha", alpha, low=0.0, high=ALPHA_MAX),
        _checks.number("eps", eps, low=0.0, high=0.5, high_open=True),
        None if n_starts is None else _checks.integer("n_starts", n_starts, low=1),
        None if max_evaluations is None else _checks.integer("max_evaluations",
                                                               max_evaluations, low=1),
        _checks.choice("criterion", criterion, CRITERIA),
        None if max_knots is None else _pair("max_knots", max_knots, 0),
    )


def _axis(name: str, value: Any) -> np.ndarray:
    a = _checks.real_array(name, value, ndim=1)
    if a.shape[0] < 2:
        raise ValueError(f"{name} needs at least 2 values, got {a.shape[0]}")
    C.check_span(f"{name} values", a)
    return a


def _layout(u: np.ndarray, v: np.ndarray, z: np.ndarray, grid: bool | None) -> bool:
    """Whether ``(u, v, z)`` are gridded; raises for shapes that are neither."""
    mu, mv = u.shape[0], v.shape[0]
    as_grid = z.ndim in (2, 3) and z.shape[:2] == (mu, mv)
    as_scattered = z.ndim in (1, 2) and mu == mv == z.shape[0]
    if grid is None:
        if as_grid and as_scattered:  # z (m, m): a square grid if u and v increase
            for name, a in (("u", u), ("v", v)):
                if not np.all(np.diff(a) > 0):
                    raise ValueError(
                        f"ambiguous data: z of shape {z.shape} is a {mu} x {mv} grid, but "
                        f"{name} does not increase strictly as a grid's axis must; pass "
                        f"grid=False for {mu} scattered points of dimension {z.shape[1]}")
            return True
        if not (as_grid or as_scattered):
            raise ValueError(
                f"u, v and z do not fit together: gridded data need z of shape (len(u), "
                f"len(v)[, dim]) = ({mu}, {mv}[, dim]), scattered data u, v and z of one first "
                f"length; got u {u.shape}, v {v.shape}, z {z.shape}")
        return as_grid
    if grid and not as_grid:
        raise ValueError(f"grid=True needs z of shape (len(u), len(v)[, dim]) = ({mu}, {mv}"
                         f"[, dim]), got z {z.shape}")
    if not grid and not as_scattered:
        raise ValueError(f"grid=False needs u, v and z of one first length (z of shape (m,) "
                         f"or (m, dim)), got u {u.shape}, v {v.shape}, z {z.shape}")
    return grid


def _prepare(u: Any, v: Any, z: Any, grid: Any) -> SC.SurfaceData:
    """Checked data (every check at the boundary) as :class:`._surface_core.SurfaceData`."""
    if grid is not None:
        grid = _checks.boolean("grid", grid)
    u = _axis("u", u)
    v = _axis("v", v)
    z = _checks.real_array("z", z, ndim=(1, 2, 3))
    if _layout(u, v, z, grid):
        _checks.strictly_increasing("u", u)
        _checks.strictly_increasing("v", v)
        p = z.reshape(u.shape[0] * v.shape[0], -1)
        is_grid = True
    else:
        p = z.reshape(z.shape[0], -1)
        is_grid = False
    if p.shape[1] < 1:
        raise ValueError(f"z must have at least one coordinate, got shape {z.shape}")
    C.check_squares("z values are", p, "z")
    return SC.SurfaceData(u, v, p, is_grid)


def _check_count(data: SC.SurfaceData, n_knots: Pair, degree: Pair) -> None:
    """Enough distinct parameters per direction, and points, for the basis."""
    for name, k, p, distinct in (("u", n_knots[0], degree[0], data.shape[0]),
                                 ("v", n_knots[1], degree[1], data.shape[1])):
        n_basis = k + p + 1
        if distinct < n_basis:
            raise ValueError(
                f"too few distinct {name} values for the knots: {distinct} < n_basis = "
                f"n_knots + degree + 1 = {n_basis} in {name} (Schoenberg-Whitney); use fewer "
                f"knots or a lower degree")
    n_coef = (n_knots[0] + degree[0] + 1) * (n_knots[1] + degree[1] + 1)
    if data.m < n_coef:
        raise ValueError(f"too few points for the knots: {data.m} points < {n_coef} control "
                         f"points ({n_knots[0] + degree[0] + 1} x {n_knots[1] + degree[1] + 1})")


def _start_knots(knots0: Any, data: SC.SurfaceData, n_knots: Pair, eps: float
                 ) -> np.ndarray | None:
    if knots0 is None:
        for d in (0, 1):
            S.check_separation(f"knots0[{d}]", None, n_knots[d], eps)
        return None
    if not (isinstance(knots0, tuple | list | np.ndarray) and len(knots0) == 2):
        raise TypeError(f"knots0 must be a pair (ku0, kv0) of interior knot arrays, "
                        f"got {knots0!r:.80}")
    out = []
    for d, (name, kk) in enumerate((("knots0[0]", knots0[0]), ("knots0[1]", knots0[1]))):
        k = _checks.real_array(name, kk, ndim=(0, 1)).ravel()
        if k.shape != (n_knots[d],):
            raise ValueError(f"{name} must have n_knots[{d}]={n_knots[d]} values, "
                             f"got {k.shape[0]}")
        th = (k - data.a[d]) / data.width[d]
        if not (np.all(np.diff(th) > 0) and (th.size == 0 or (th.min() > 0 and th.max() < 1))):
            lo, hi = data.a[d], data.a[d] + data.width[d]
            raise ValueError(f"{name} must increase strictly inside the data's domain "
                             f"({lo}, {hi}), got {k}")
        S.check_separation(name, th, n_knots[d], eps)
        out.append(th)
    return np.concatenate(out)


# --------------------------------------------------------------------------------------------
# the run
# --------------------------------------------------------------------------------------------
def _n_par(data: SC.SurfaceData, n_knots: Pair, degree: Pair, rational: bool) -> int:
    n_basis = (n_knots[0] + degree[0] + 1) * (n_knots[1] + degree[1] + 1)
    return n_basis * data.dim + (n_basis - 1 if rational else 0) + sum(n_knots)


def default_starts(data: SC.SurfaceData, n_knots: Pair, degree: Pair, rational: bool) -> int:
    """Starts of the multi-start search: :data:`START_WORK` over the estimated work of one LM
    run (25 steps of one solve per knot), clipped to ``[1, 8]``."""
    w = SC.work(data, n_knots, degree, rational)
    run = 25 * ((sum(n_knots) + 1) * w.solve + w.normal)
    return int(np.clip(START_WORK / max(run, 1), 1, 8))


def _insert_seed(data: SC.SurfaceData, best: SurfaceFitState, direction: int, eps: float,
                 degree: Pair, rational: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """The free knots of ``best`` plus one in ``direction`` (0: u, 1: v), and (NURBS) its
    surface's coefficients on them (knot insertion leaves the surface unchanged).

    The new knot goes mid-span of the knot span (ends included) with the largest residual sum
    of squares among spans wider than ``4 eps``.
    """
    theta, coef = best._build.args[:2]
    nk = best.n_knots
    parts = list(data.split(theta, nk))
    res = np.empty_like(data.y)
    ku, kv = data.full_knots(theta, nk, degree)
    K.surface_residuals(ku, degree[0], kv, degree[1], data.layout, data.y, coef, rational, res)
    r2 = np.sum(res**2, axis=1)
    lay = data.layout
    t = lay.ut[lay.iu] if direction == 0 else lay.vt[lay.iv]
    edges = np.concatenate([[0.0], parts[direction], [1.0]])
    span = np.clip(np.searchsorted(edges, t, side="right") - 1, 0, edges.size - 2)
    ss = np.bincount(span, weights=r2, minlength=edges.size - 1)
    ss[np.diff(edges) <= 4 * eps] = -1.0
    j = int(np.argmax(ss))
    new = 0.5 * (edges[j] + edges[j + 1])
    parts[direction] = np.sort(np.append(parts[direction], new))
    th = np.concatenate(parts)
    if not rational:
        return th, None
    q = data.dim + 1
    net = coef.reshape(ku.shape[0] - degree[0] - 1, kv.shape[0] - degree[1] - 1, q)
    if direction == 1:
        net = net.transpose(1, 0, 2)
    kn = ku if direction == 0 else kv
    curve = NurbsCurve._trusted(net.reshape(net.shape[0], -1), np.ones(net.shape[0]), kn,
                                degree[direction])
    ins = curve.insert_knot(new).control_points.reshape(net.shape[0] + 1, net.shape[1], q)
    if direction == 1:
        ins = ins.transpose(1, 0, 2)
    return th, np.ascontiguousarray(ins).ravel()


class SurfaceFitRun(R.KnotRun):
    """A free-knot surface fit as a run: an iterator of :class:`SurfaceFitState` with
    :meth:`result` (the curve's run, :class:`._run.KnotRun`, with surface states).

    Returned by :func:`fit_surface_states` (the arguments are checked there). Iterating computes
    the fit state by state; stopping is just not asking for the next one. :meth:`result`
    builds the :class:`SurfaceFitResult` from the states consumed so far; after the last state
    it is exactly :func:`fit_surface`'s result, and the last state is the fit's surface.
    """

    _kind = SC.SurfaceKind
    _strategy = "multistart"

    def _check_count(self, n_knots: Pair) -> None:
        _check_count(self._data, n_knots, self._s.degree)

    def _default_starts(self, n_knots: Pair) -> int:
        return default_starts(self._data, n_knots, self._s.degree, self._s.rational)

    def _n_par(self, n_knots: Pair) -> int:
        return _n_par(self._data, n_knots, self._s.degree, self._s.rational)

    # -- the stream -----------------------------------------------------------------------
    def _stream_counts(self) -> Iterator[SurfaceFitState]:
        s = self._s
        if s.n_knots != "auto":
            yield from self._fit_count(s.n_knots, self._knots0, ())
        else:
            yield from self._auto()
            if self._picked is not None:
                yield from self._fit_count(self._picked.n_knots, None, ())

    def _auto(self) -> Iterator[SurfaceFitState]:
        """The greedy walk over pairs of counts, one start each and no random draw (module
        docstring); sets ``self._picked``."""
        s, data = self._s, self._data
        top = tuple(data.shape[d] - s.degree[d] - 1 for d in (0, 1))
        if min(top) < 0:
            _check_count(data, (0, 0), s.degree)
        cap = s.max_knots or (AUTO_MAX, AUTO_MAX)
        kmax = tuple(min(cap[d], top[d], S.room(s.eps)) for d in (0, 1))
        yield from self._fit_count((0, 0), None, (), select=True)
        here = self._scan[-1]
        forward = R.Forward(s.criterion)
        forward.add(here)
        while forward.since < AUTO_PATIENCE:
            tried = []
            for d in (0, 1):
                nk = tuple(here.n_knots[e] + (e == d) for e in (0, 1))
                if nk[d] > kmax[d] or here.best is None:
                    continue
                try:
                    _check_count(data, nk, s.degree)
                except ValueError:
                    continue
                seed = _insert_seed(data, here.best, d, s.eps, s.degree, s.rational)
                yield from self._fit_count(nk, seed[0], () if seed[1] is None else (seed,),
                                           select=True)
                tried.append(self._scan[-1])
            if not tried:
                break
            here = min(tried, key=lambda c: c.value)
            forward.add(here)
        self._picked = forward.picked

    def _make_state(self, rec: S.Record, count: R.Count, rss: float, best_rss: float
                    ) -> SurfaceFitState:
        data, s = self._data, self._s
        build = functools.partial(data.surface, rec.theta, rec.coef, count.n_knots, s.degree,
                                  s.rational)
        return SurfaceFitState(self._iteration, rss, data.knots_units(rec.theta, count.n_knots),
                               rec.n_solves, rec.start, best_rss, count.n_knots, rec.n_points,
                               int(self._cnt[1]), build)

    def _admissible(self, state: SurfaceFitState, rec: S.Record, count: R.Count) -> bool:
        # knots increasing, every gap (ends included) at least eps in both directions
        return all(S.separated(t, self._s.eps)
                   for t in self._data.split(rec.theta, count.n_knots))

    # -- the result -----------------------------------------------------------------------
    def result(self) -> SurfaceFitResult:
        """The fit from the states consumed so far (:func:`fit_surface`'s once exhausted).

        Raises
        ------
        ValueError
            If no state has been consumed yet.
        """
        data, s = self._data, self._s

        def rss_all(state: SurfaceFitState) -> float:  # stopped in the coarse stage
            theta, coef = state._build.args[:2]
            return data.rss_units(data.rss_of(theta, coef, state.n_knots, s.degree, s.rational))

        chosen, rss, aic, bic, trace, criterion = self._summary(rss_all)
        return SurfaceFitResult(chosen.surface, rss, int(self._states[-1].n_evaluations), trace,
                                aic, bic, chosen.n_knots, data.grid, criterion, self._seconds)


def fit_surface_states(u: Any, v: Any, z: Any, *, n_knots: Any, degree: Any = 3,
                       rational: bool = True, alpha: float = 1e9, eps: float = 1e-3,
                       rng: Any = None, knots0: Any = None, n_starts: int | None = None,
                       grid: bool | None = None, max_evaluations: int | None = None,
                       criterion: str = "bic", max_knots: Any = None) -> SurfaceFitRun:
    """The free-knot surface fit as a run of :class:`SurfaceFitState` (:func:`fit_surface` is
    this run exhausted).

    Same arguments as :func:`fit_surface`, all checked here, before the first state. The
    states: every accepted Levenberg-Marquardt iterate of every start (of every pair tried, for
    ``n_knots="auto"``), the fixed-knot fits and joint refinements of the search's ends
    (:mod:`._search`), and a progress state (the last iterate again, with the work so
    far) after a chunk of about :data:`~._core.CHUNK_WORK` work units without a new iterate.
    The last state is the fit.

    Returns
    -------
    SurfaceFitRun
        Iterate it for the states; ``result()`` gives the :class:`SurfaceFitResult` so far.
    """
    s = _settings(n_knots, degree, rational, alpha, eps, n_starts, max_evaluations, criterion,
                  max_knots)
    gen = np.random.default_rng(rng)
    data = _prepare(u, v, z, grid)
    theta0 = R.start_knots(s, knots0, lambda n: _check_count(data, n, s.degree),
                           lambda k: _start_knots(k, data, s.n_knots, s.eps))
    return SurfaceFitRun(data, s, gen, theta0)


def fit_surface(u: Any, v: Any, z: Any, *, n_knots: Any, degree: Any = 3,
                rational: bool = True, alpha: float = 1e9, eps: float = 1e-3, rng: Any = None,
                knots0: Any = None, n_starts: int | None = None, grid: bool | None = None,
                max_evaluations: int | None = None, criterion: str = "bic",
                max_knots: Any = None) -> SurfaceFitResult:
    """Least-squares NURBS (or B-spline) surface with free knots in u and v.

    Exactly ``run = fit_surface_states(...); exhaust run; return run.result()``.

    Parameters
    ----------
    u, v : array_like
        Gridded data: the axes, shapes ``(mu,)`` and ``(mv,)``, strictly increasing.
        Scattered data: the parameters of the points, shape ``(m,)`` each.
    z : array_like
        Gridded: ``(mu, mv)`` or ``(mu, mv, dim)``; scattered: ``(m,)`` or ``(m, dim)``.
        Finite; their squared distances to their mean must add up to at most ``1e300``.
    n_knots : int, (int, int) or "auto"
        Interior knots in u and v (an int: the same in both); ``"auto"``: the pair chosen by
        ``criterion`` in a walk with one start per pair and no random draw (the same for
        every ``rng``), then fitted as that pair (module docstring).
    degree : int or (int, int), optional
        Degrees in u and v (default 3, bicubic).
    rational : bool, optional
        NURBS (default) or B-spline (``False``).
    alpha : float, optional
        Weight of the order penalty ``Tail_u + Tail_v`` (eq. 17), default ``1e9``, at most
        ``1e100``.
    eps : float, optional
        Minimum gap between neighbouring knots (and to the ends) of each direction, as a
        fraction of its domain (eq. 18), in ``[0, 0.5)``, default ``1e-3``.
    rng : numpy.random.Generator, int or None
        Random starts of the multi-start search.
    knots0 : (array_like, array_like), optional
        Interior start knots ``(ku0, kv0)`` (caller's units) instead of the equidistant ones.
        The fit is never worse than the fixed-knot fit on the first start.
    n_starts : int, optional
        Starts of the multi-start search (the first from ``knots0`` or equidistant knots, the
        others random); default: a work budget over one run's cost, in ``[1, 8]``.
    grid : bool, optional
        Settles the ambiguous case: ``z`` of shape ``(m, m)`` with ``len(u) == len(v) == m``
        is a square grid of values or ``m`` scattered points of dimension ``m``; without
        ``grid`` it is taken as a grid (``u`` and ``v`` must then increase strictly; if they
        do not, the ``ValueError`` asks for ``grid=False``).
    max_evaluations : int, optional
        Budget of linear solves of the knot search (for ``"auto"``, of the pair picked, not
        of the walk); default unlimited.
    criterion : {"bic", "aic", "gcv"}
        For ``n_knots="auto"``.
    max_knots : int or (int, int), optional
        The largest counts ``"auto"`` tries (default: 12, and at most the data allow).

    Returns
    -------
    SurfaceFitResult

    Raises
    ------
    TypeError
        A setting or data of the wrong type (strings, bools, a ``knots0`` that is no pair).
    ValueError
        Non-finite or ragged data, u or v not increasing on a grid, lengths that do not fit
        together, ambiguous data without ``grid``, too few distinct values or points for the
        knots, bad settings.
    """
    run = fit_surface_states(u, v, z, n_knots=n_knots, degree=degree, rational=rational,
                             alpha=alpha, eps=eps, rng=rng, knots0=knots0, n_starts=n_starts,
                             grid=grid, max_evaluations=max_evaluations, criterion=criterion,
                             max_knots=max_knots)
    for _ in run:
        pass
    return run.result()
