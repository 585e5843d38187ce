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
  (compiled; Marquardt scaling, Nielsen's damping) with a *forward-difference* Jacobian in the
  knots: step ``1e-7`` of the domain; each column re-solves the band system updated only on the
  support window of the moved knot; ``J^T J`` is accumulated without storing ``J`` (for a
  B-spline through ``J = N Delta + E``, touching only the window entries). The Jacobian agrees
  with central differences to ~1e-4 (tested). For a NURBS the search uses Elsässer's solution,
  whose ranking of knot vectors can differ from the true residual's (titanium: the knots it
  prefers polish to rss 0.0017, FITPACK's evenly spread knots to 0.0012); so the final choice
  is made on the true residual: the best four ends of the search, the start knots (``knots0``
  or equidistant) and any seed are each fitted with their knots fixed (Elsässer, then the
  polish), the best two of these get eight steps of LM on knots, control points and weights
  together, and the better continues to convergence (above 10 000 points only the best is
  refined); the fit is the best of all these. A fit
  is therefore never worse than :func:`fixed_knot_fit` on its start knots (tested), and data
  sampled from a NURBS with as many knots are reproduced to rounding error.
* **Global search** (``strategy="multistart"``, the default): LM in Jupp's log-gap variables
  (knots always ordered) from the equidistant knots and from random starts (Dirichlet gaps),
  each with a loose tolerance, then the best three to convergence; above 10 000 points the
  search runs on an evenly thinned copy and three LM steps on all points finish it (cost linear
  in the points). ``strategy="equidistant"`` is the paper's method (LM on the knots themselves
  from equidistant knots, the order kept by the penalty alone).
* ``n_knots="auto"`` picks the number of interior knots by BIC (or GCV) and returns the curve of
  the criterion. From the second count on, the first start is the previous count's fit with one
  knot inserted (mid-span where the residual is largest; for a NURBS its coefficients, the same
  curve, are a candidate too), so the rss never increases with the count.

Units: ``alpha`` and ``eps`` act on the parameter domain mapped to ``[0, 1]`` (the paper's
Remark 1) and on the points shifted to zero mean and scaled to unit RMS.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, _check_degree
from . import _core as C
from .params import METHODS, parametrize

__all__ = ["FitResult", "FitState", "check_settings", "fit", "fit_states", "fixed_knot_fit"]

STRATEGIES = ("multistart", "equidistant")
_FTOL_SCOUT = 1e-4  # relative cost decrease that ends a scouting start
_N_REFINE = 3  # best scouting starts refined to convergence
_MAX_ITER_SCOUT = 60
_N_CANDIDATES = 4  # best ends of the search compared on the true residual (NURBS)
_N_JOINT = 2  # best candidates refined jointly (knots, control points, weights) ...
_JOINT_SCOUT, _JOINT_ITER = 8, 50  # ... for a few steps each, then the best to convergence
_FTOL = 1e-6  # relative cost decrease that ends a converging run
_MAX_ITER = 100
_SUBSAMPLE = 10000  # above this many points the multi-start search runs on a thinned copy
_FTOL_FINE, _MAX_ITER_FINE = 1e-6, 3  # then LM on all points from its knots
CRITERIA = ("bic", "aic", "gcv")


@dataclass(frozen=True)
class FitState:
    """One Levenberg-Marquardt iterate of the free-knot search (the dashboard animates these).

    Attributes
    ----------
    iteration : int
        Running count of iterates over all starts.
    rss : float
        Residual sum of squares of this iterate (caller's units; for a NURBS, of Elsässer's
        solution, before the final polish).
    knots : ndarray, shape (n_knots,)
        Interior knots of this iterate (caller's parameter units).
    n_evaluations : int
        Linear solves so far (each Jacobian column is one).
    curve : NurbsCurve
        The curve of this iterate.
    start : int
        Which start of the multi-start search this iterate belongs to.
    best_rss : float
        Best rss seen so far.
    """

    iteration: int
    rss: float
    knots: np.ndarray
    n_evaluations: int
    curve: NurbsCurve
    start: int = 0
    best_rss: float = np.inf


@dataclass(frozen=True)
class FitResult:
    """The result of :func:`fit`.

    Attributes
    ----------
    curve : NurbsCurve
        The fitted curve (weights all ones for ``rational=False``).
    rss : float
        ``sum_i |curve(t_i) - M_i|^2``.
    n_evaluations : int
        Linear solves done by the search.
    trace : dict
        Equal-length arrays ``iteration``, ``rss``, ``n_evaluations``, ``start``, ``best_rss``,
        one entry per LM iterate, and ``knots``, the list of their interior knots.
    aic, bic : float
        ``N log(rss/N) + 2k`` and ``N log(rss/N) + k log N`` with ``N = m * dim`` observations
        and ``k`` = control-point coordinates + free weights + free knots.
    params : ndarray, shape (m,)
        The data parameters used (computed ones for ``params="chord"`` etc.).
    n_knots : int
        Number of interior knots.
    criterion : dict or None
        For ``n_knots="auto"``: arrays ``n_knots``, ``rss`` and the criterion's values (key is
        its name).
    seconds : float
        Wall time of the fit.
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
    def knots(self) -> np.ndarray:
        """Interior knots of the fitted curve."""
        return self.curve.interior_knots


# --------------------------------------------------------------------------------------------
# boundary checks
# --------------------------------------------------------------------------------------------
def _prepare(params: Any, points: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(params, str):
        if params not in METHODS:
            raise ValueError(f"params must be an array or one of {METHODS}, got {params!r}")
        _, p = C.check_data(np.arange(np.asarray(points).shape[0] if np.ndim(points) else 0,
                                      dtype=float), points)
        return C.check_data(parametrize(p, params), p)
    return C.check_data(params, points)


def _check_n_knots(n_knots: Any, allow_auto: bool = True) -> int | str:
    if isinstance(n_knots, str):
        if allow_auto and n_knots == "auto":
            return n_knots
        raise ValueError(f"n_knots must be an integer >= 0 or 'auto', got {n_knots!r}")
    if isinstance(n_knots, bool) or not isinstance(n_knots, int | np.integer):
        raise TypeError(f"n_knots must be an integer >= 0 or 'auto', got {n_knots!r}")
    if n_knots < 0:
        raise ValueError(f"n_knots must be >= 0, got {n_knots}")
    return int(n_knots)


def _check_positive(value: Any, name: str, allow_zero: bool = True) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a number, got {value!r}") from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        op = ">=" if allow_zero else ">"
        raise ValueError(f"{name} must be finite and {op} 0, got {value!r}")
    return v


def _check_count(data: C.Data, n_knots: int, degree: int) -> None:
    n_basis = n_knots + degree + 1
    distinct = np.unique(data.u).shape[0]
    if distinct < n_basis:
        raise ValueError(
            f"too few distinct parameters: {distinct} < n_basis = n_knots + degree + 1 = "
            f"{n_basis} (Schoenberg-Whitney); use fewer knots or a lower degree"
        )


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
def _fixed(data: C.Data, theta: np.ndarray, degree: int, rational: bool
           ) -> tuple[np.ndarray, float]:
    """Best coefficients on unit-interval interior knots ``theta`` and their rss (normalised)."""
    kn = data.full_knots(theta, degree)
    yb, rb, spans, vals = C.solve_fixed(data, kn, degree, False)
    if not rational:
        return yb, rb
    hb = np.hstack([yb.reshape(-1, data.dim), np.ones((yb.size // data.dim, 1))]).ravel()
    try:
        ye, re, _, _ = C.solve_fixed(data, kn, degree, True)
    except ValueError:
        ye, re = hb, rb
    y0 = ye if re < rb else hb
    return C.polish(data, kn, degree, y0, spans, vals)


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
        ``True``: NURBS (Elsässer's solve, then the polish on the true residual);
        ``False``: B-spline.

    Returns
    -------
    NurbsCurve

    Raises
    ------
    ValueError
        Non-finite data, lengths that differ, knots out of order or outside the data, or
        knots that violate the Schoenberg-Whitney condition for the data.
    """
    degree = _check_degree(degree)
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
    theta = (interior - data.a) / data.width
    kn = data.full_knots(theta, degree)
    from ..geometry.nurbs import validate_knots

    validate_knots(kn * data.width + data.a, kn.size - degree - 1, degree)
    C.check_schoenberg_whitney(data.u, kn, degree)
    y, _ = _fixed(data, theta, degree, bool(rational))
    return data.curve(theta, y, degree, bool(rational))


# --------------------------------------------------------------------------------------------
# free knots
# --------------------------------------------------------------------------------------------
def _random_start(rng: np.random.Generator, k: int, eps: float) -> np.ndarray:
    for _ in range(100):
        g = rng.dirichlet(np.full(k + 1, 2.0))
        if g.min() > 2 * eps:
            return np.cumsum(g)[:-1]
    return np.arange(1, k + 1) / (k + 1)


def _search(data: C.Data, n_knots: int, degree: int, rational: bool, alpha: float, eps: float,
            rng: np.random.Generator, strategy: str, n_starts: int, max_evaluations: int,
            knots0: np.ndarray | None, seeds: tuple = ()) -> Iterator[tuple]:
    """Yields ``(start, theta, rss, n_solves, best_rss, coef)`` per LM iterate (normalised).

    ``coef`` is ``None`` during the search over the knots (the coefficients follow from the
    knots), and the homogeneous coefficients in the final choice of a NURBS, whose records
    carry ``start = n_starts`` and whose last record is the best (true residual). ``seeds``:
    ``(theta, coef)`` pairs, knots with homogeneous NURBS coefficients on them, that are
    candidates of the final choice. The start knots (``knots0`` or equidistant) are always
    fitted on all the data, so the best record is never worse than them.
    """
    if n_knots == 0:
        y, rss = _fixed(data, np.empty(0), degree, rational)
        yield 0, np.empty(0), rss, 1, rss, (y if rational else None)
        return
    equi = np.arange(1, n_knots + 1) / (n_knots + 1)
    first = start_knots = equi if knots0 is None else knots0
    mode = "raw" if strategy == "equidistant" else "jupp"
    starts = 1 if strategy == "equidistant" else n_starts
    offset = 0
    if strategy == "multistart" and data.m > _SUBSAMPLE:
        # coarse to fine: the global search on an evenly thinned copy of the data, then LM on
        # all the data from its best knots (cost linear in m with a small constant)
        sub = data.subsample(_SUBSAMPLE)
        best_sub, best_rss = equi, np.inf
        for rec in _search(sub, n_knots, degree, rational, alpha, eps, rng, strategy,
                           n_starts, max_evaluations, knots0):
            offset = rec[3]
            if rec[5] is not None or rec[2] < best_rss:
                best_sub, best_rss = rec[1], (-np.inf if rec[5] is not None else rec[2])
        first, starts = best_sub, 1
        max_evaluations -= offset
    prob = C.KnotProblem(data, n_knots, degree, rational, alpha, eps, mode)
    prob.n_solves = offset
    best = np.inf
    ends: list[tuple[float, int, np.ndarray]] = []
    # phase 1: every start with a loose tolerance; phase 2: the best few to convergence
    for s in range(starts):
        left = max_evaluations + offset - prob.n_solves
        if left <= 0:
            return
        theta0 = first if s == 0 else _random_start(rng, n_knots, eps)
        if offset:  # the fine stage of coarse to fine: a few steps on all the data
            ftol, iters = _FTOL_FINE, _MAX_ITER_FINE
        elif starts == 1:
            ftol, iters = _FTOL, _MAX_ITER
        else:
            ftol, iters = _FTOL_SCOUT, _MAX_ITER_SCOUT
        xs, costs, rss, solves = prob.run(prob.variables_of(theta0), ftol=ftol,
                                          max_iter=iters, max_solves=left)
        for i in range(xs.shape[0]):
            best = min(best, rss[i])
            yield s, prob.knots_of(xs[i]), float(rss[i]), int(solves[i]), best, None
        if xs.shape[0]:
            ends.append((float(costs[-1]), s, xs[-1]))
    if starts > 1:
        ends.sort(key=lambda e: e[0])
        for _, s, x0 in ends[:_N_REFINE]:
            left = max_evaluations + offset - prob.n_solves
            if left <= 0:
                break
            xs, costs, rss, solves = prob.run(x0, ftol=_FTOL, max_iter=_MAX_ITER,
                                              max_solves=left)
            for i in range(1, xs.shape[0]):
                best = min(best, rss[i])
                yield s, prob.knots_of(xs[i]), float(rss[i]), int(solves[i]), best, None
            if xs.shape[0]:
                ends.append((float(costs[-1]), s, xs[-1]))
    # the final choice, on the true residual of the full data: the best few ends of the
    # search, the start knots (``knots0`` or equidistant) and the caller's seeds
    cands = _distinct([prob.knots_of(x) for _, _, x in sorted(ends, key=lambda e: e[0])],
                      _N_CANDIDATES)
    extra = [*seeds, (start_knots, None)]
    if not rational:
        # the search's rss is already the true one; only what it did not visit on all points
        done = [] if offset else [start_knots]
        for th, _ in extra:
            if not any(_same(th, c) for c in [*cands, *done]):
                done.append(th)
                try:
                    y, rss = _fixed(data, th, degree, False)
                except ValueError:  # singular on these knots
                    continue
                best = min(best, rss)
                yield starts, th, rss, prob.n_solves, best, None
        return
    pool = []
    for th, hint in [*((c, None) for c in cands), *extra]:
        if hint is None and any(_same(th, q[0]) for q in pool):
            continue
        try:
            y, rss = _fixed(data, th, degree, True)
        except ValueError:  # singular on these knots
            continue
        if hint is not None:  # coefficients on these knots (a knot inserted), polished
            kn = data.full_knots(th, degree)
            spans = np.empty(data.m, dtype=np.int64)
            vals = np.empty((data.m, degree + 1))
            C.FK.basis_rows(kn, degree, data.u, spans, vals)
            yh, rh = C.polish(data, kn, degree, hint, spans, vals)
            if rh < rss:
                y, rss = yh, rh
        pool.append((th, y, rss))
    pool.sort(key=lambda e: e[2])
    # a NURBS: the search used Elsässer's solution; finish on the true residual, knots,
    # control points and weights together: a few steps from each of the best candidates,
    # then the best of those to convergence; the fit is the best record of all
    n0 = prob.n_solves
    top, last, scouts = None, None, []
    n_joint = 1 if offset else min(_N_JOINT, len(pool))  # large data: only the best
    for i, (th, y, rss) in enumerate(pool):
        if i >= n_joint:
            steps = [(th, y, rss, 0)]
        else:
            steps = C.joint_refine(data, th, y, degree, alpha, eps,
                                   max_iter=_JOINT_SCOUT if n_joint > 1 else _JOINT_ITER)
        for th_, y_, rss_, ne in steps:
            best = min(best, rss_)
            last = (starts, th_, rss_, n0 + ne, best, y_)
            yield last
            if top is None or rss_ < top[2]:
                top = last
        if i < n_joint and last is not None:
            scouts.append(last)
        n0 = last[3] if last is not None else n0
    if n_joint > 1 and scouts:
        _, th, _, _, _, y = min(scouts, key=lambda r: r[2])
        for j, (th_, y_, rss_, ne) in enumerate(C.joint_refine(
                data, th, y, degree, alpha, eps, max_iter=_JOINT_ITER - _JOINT_SCOUT)):
            if j == 0:
                continue  # the scout's last record
            best = min(best, rss_)
            last = (starts, th_, rss_, n0 + ne, best, y_)
            yield last
            if rss_ < top[2]:
                top = last
    if top is not None and top is not last:
        yield (*top[:3], last[3], best, top[5])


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


_WORK = 2e5  # default budget of the multi-start search, in units of m * n_knots * q^2 * 25


def _default_starts(m: int, n_knots: int, q: int) -> int:
    # one LM run of ~25 iterations costs about m * n_knots * q^2 * 25 (q unknowns per basis
    # function); titanium (m=49, 5 knots, B-spline) gets the maximum, 30 starts
    return int(np.clip(_WORK / (m * max(n_knots, 1) * q * q * 25), 1, 30))


def _information(data: C.Data, rss: float, n_knots: int, degree: int, rational: bool
                 ) -> tuple[float, float, float]:
    n_obs = data.m * data.dim
    n_basis = n_knots + degree + 1
    k = n_basis * data.dim + (n_basis - 1 if rational else 0) + n_knots
    r = max(rss, 1e-300) / n_obs
    aic = n_obs * np.log(r) + 2 * k
    bic = n_obs * np.log(r) + k * np.log(n_obs)
    gcv = n_obs * rss / (n_obs - k) ** 2 if n_obs > k else np.inf
    return float(aic), float(bic), float(gcv)


def _options(degree, rational, alpha, eps, strategy, n_starts, max_evaluations, rng):
    degree = _check_degree(degree)
    alpha = _check_positive(alpha, "alpha")
    eps = _check_positive(eps, "eps")
    if eps >= 0.5:
        raise ValueError(f"eps must be < 0.5 (a fraction of the domain), got {eps}")
    if strategy not in STRATEGIES:
        raise ValueError(f"strategy must be one of {STRATEGIES}, got {strategy!r}")
    if n_starts is not None and (isinstance(n_starts, bool) or not isinstance(
            n_starts, int | np.integer) or n_starts < 1):
        raise ValueError(f"n_starts must be an integer >= 1 or None, got {n_starts!r}")
    if max_evaluations is not None and (isinstance(max_evaluations, bool) or not isinstance(
            max_evaluations, int | np.integer) or max_evaluations < 1):
        raise ValueError(f"max_evaluations must be an integer >= 1 or None, got "
                         f"{max_evaluations!r}")
    return degree, bool(rational), alpha, eps, np.random.default_rng(rng)


def check_settings(*, n_knots: Any = "auto", degree: Any = 3, rational: Any = True,
                   alpha: Any = 1e9, eps: Any = 1e-3, strategy: Any = "multistart",
                   n_starts: Any = None, max_evaluations: Any = None, criterion: Any = "bic",
                   max_knots: Any = None) -> None:
    """Check the settings of :func:`fit` that need no data (the checks :func:`fit` makes first).

    A sweep calls it for every configuration before it runs any.

    Raises
    ------
    TypeError, ValueError
        Naming the setting and its bad value.
    """
    _options(degree, rational, alpha, eps, strategy, n_starts, max_evaluations, None)
    _check_n_knots(n_knots)
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")


def _interior0(knots0: Any, data: C.Data, n_knots: int) -> np.ndarray | None:
    if knots0 is None:
        return None
    k = np.array(knots0, dtype=float).ravel()
    if k.shape != (n_knots,):
        raise ValueError(f"knots0 must have n_knots={n_knots} values, got {k.shape[0]}")
    th = (k - data.a) / data.width
    if not (np.all(np.diff(th) > 0) and th.min() > 0 and th.max() < 1):
        raise ValueError(f"knots0 must increase strictly inside the data's domain, got {k}")
    return th


def fit_states(params: Any, points: Any, *, n_knots: int | str, degree: int = 3,
               rational: bool = True, alpha: float = 1e9, eps: float = 1e-3, rng: Any = None,
               strategy: str = "multistart", n_starts: int | None = None,
               max_evaluations: int | None = None, knots0: Any = None,
               criterion: str = "bic", max_knots: int | None = None) -> Iterator[FitState]:
    """The free-knot search as a generator of :class:`FitState` (one per LM iterate).

    Same arguments as :func:`fit`. For ``n_knots="auto"`` the count is chosen first (see
    :func:`fit`), then its search is streamed. For a NURBS the stream ends with the final
    choice on the true residual (``start == n_starts``: the candidates' fixed-knot fits and
    their joint refinement of knots, control points and weights), whose last state is
    :func:`fit`'s curve. Above 10 000 points the search on the thinned copy is not streamed,
    only the LM steps on all the points.
    """
    degree, rational, alpha, eps, gen = _options(degree, rational, alpha, eps, strategy,
                                                 n_starts, max_evaluations, rng)
    t, p = _prepare(params, points)
    data = C.Data(t, p)
    n_knots = _check_n_knots(n_knots)
    if n_knots == "auto":
        res = fit(t, p, n_knots="auto", degree=degree, rational=rational, alpha=alpha, eps=eps,
                  rng=gen, strategy=strategy, n_starts=n_starts,
                  max_evaluations=max_evaluations, criterion=criterion, max_knots=max_knots)
        n_knots = res.n_knots
    _check_count(data, n_knots, degree)
    q = data.dim + (1 if rational else 0)
    ns = _default_starts(min(data.m, _SUBSAMPLE), n_knots, q) if n_starts is None else int(n_starts)
    budget = int(max_evaluations) if max_evaluations is not None else 10**9
    th0 = _interior0(knots0, data, n_knots)
    for i, (s, theta, rss, nsol, best, y) in enumerate(
            _search(data, n_knots, degree, rational, alpha, eps, gen, strategy, ns, budget, th0)):
        if y is None:
            y = C.solve_fixed(data, data.full_knots(theta, degree), degree, rational)[0]
        yield FitState(i, data.rss_units(rss), theta * data.width + data.a, nsol,
                       data.curve(theta, y, degree, rational), s, data.rss_units(best))


def fit(params: Any, points: Any, *, n_knots: int | str, degree: int = 3,
        rational: bool = True, alpha: float = 1e9, eps: float = 1e-3, rng: Any = None,
        strategy: str = "multistart", n_starts: int | None = None,
        max_evaluations: int | None = None, knots0: Any = None, criterion: str = "bic",
        max_knots: int | None = None) -> FitResult:
    """Least-squares NURBS (or B-spline) approximation with free knots.

    Parameters
    ----------
    params : array_like, shape (m,) or {"uniform", "chord", "centripetal"}
        Parameters ``t_i`` of the data, or how to compute them from an ordered point cloud.
    points : array_like, shape (m, dim) or (m,)
        The data ``M_i``.
    n_knots : int or "auto"
        Number of free interior knots; ``"auto"`` tries ``0 .. max_knots`` (each with a third
        of the default starts unless ``n_starts`` is given) and keeps the count with the least
        ``criterion``.
    degree : int, optional
        Polynomial degree (default 3, cubic).
    rational : bool, optional
        NURBS (default) or B-spline (``False``).
    alpha : float, optional
        Weight of the order penalty ``Tail`` (eq. 17), default ``1e9``.
    eps : float, optional
        Minimum gap between neighbouring knots (and to the ends) as a fraction of the domain
        (eq. 18), default ``1e-3``.
    rng : numpy.random.Generator, int or None
        Random starts of the multi-start search.
    strategy : {"multistart", "equidistant"}
        ``"multistart"``: LM in Jupp's log-gap variables from the equidistant knots, then from
        random knots (Dirichlet gaps), keeping the best. ``"equidistant"``: the paper's method,
        LM on the knots from equidistant knots.
    n_starts : int, optional
        Starts of the multi-start search; default ``8000 / (m n_knots q^2)`` clipped to
        ``[1, 30]``, ``q`` = unknowns per control point (``dim``, or ``dim + 1`` for a NURBS),
        ``m`` at most 10 000 (the thinned copy): 30 for titanium, 2 for the W-form NURBS, 1 for
        large data sets.
    max_evaluations : int, optional
        Budget of linear solves (each Jacobian column is one); default unlimited.
    knots0 : array_like, shape (n_knots,), optional
        First start instead of the equidistant knots. The fit is never worse than
        :func:`fixed_knot_fit` on the first start.
    criterion : {"bic", "aic", "gcv"}
        For ``n_knots="auto"``.
    max_knots : int, optional
        Largest count tried by ``n_knots="auto"`` (default: ``min(30, m_distinct - degree - 2)``);
        the scan also stops once the criterion has not improved for 4 counts.

    Returns
    -------
    FitResult

    Raises
    ------
    ValueError
        Non-finite data, differing lengths, all parameters equal, ``n_knots < 0``, fewer
        distinct parameters than basis functions (Schoenberg-Whitney), bad options.
    """
    t0 = time.perf_counter()
    degree, rational, alpha, eps, gen = _options(degree, rational, alpha, eps, strategy,
                                                 n_starts, max_evaluations, rng)
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {CRITERIA}, got {criterion!r}")
    t, p = _prepare(params, points)
    data = C.Data(t, p)
    n_knots = _check_n_knots(n_knots)
    if n_knots == "auto":
        return _fit_auto(t, p, data, degree, rational, alpha, eps, gen, strategy, n_starts,
                         max_evaluations, criterion, max_knots, t0)
    _check_count(data, n_knots, degree)
    th0 = _interior0(knots0, data, n_knots)
    return _fit_n(t, data, n_knots, degree, rational, alpha, eps, gen, strategy, n_starts,
                  max_evaluations, th0, (), t0)


def _fit_n(t, data, n_knots, degree, rational, alpha, eps, gen, strategy, n_starts,
           max_evaluations, th0, seeds, t0) -> FitResult:
    """:func:`fit` for one count of knots (checked arguments; ``seeds`` see :func:`_search`)."""
    q = data.dim + (1 if rational else 0)
    ns = _default_starts(min(data.m, _SUBSAMPLE), n_knots, q) if n_starts is None else int(n_starts)
    budget = int(max_evaluations) if max_evaluations is not None else 10**9
    rows: list[tuple] = []
    best_theta, best_rss, final = None, np.inf, None
    for rec in _search(data, n_knots, degree, rational, alpha, eps, gen, strategy, ns, budget,
                       th0, seeds):
        rows.append(rec)
        if rec[5] is not None:
            final = rec  # the final choice of a NURBS: its last record is the fit
        elif rec[2] < best_rss:
            best_rss, best_theta = rec[2], rec[1]
    if final is not None:
        best_theta, y, rss = final[1], final[5], final[2]
    elif best_theta is None:
        raise ValueError("the search found no admissible knot vector (singular system)")
    else:
        y, rss = _fixed(data, best_theta, degree, rational)
    curve = data.curve(best_theta, y, degree, rational)
    rss_u = data.rss_units(rss)
    aic, bic, _ = _information(data, rss_u, n_knots, degree, rational)
    trace = {
        "iteration": np.arange(len(rows)),
        "rss": np.array([data.rss_units(r[2]) for r in rows]),
        "n_evaluations": np.array([r[3] for r in rows], dtype=np.int64),
        "start": np.array([r[0] for r in rows], dtype=np.int64),
        "best_rss": np.array([data.rss_units(r[4]) for r in rows]),
        "knots": [r[1] * data.width + data.a for r in rows],
    }
    return FitResult(curve, rss_u, int(rows[-1][3]), trace, aic, bic, t, n_knots, None,
                     time.perf_counter() - t0)


def _insert_seed(data: C.Data, res: FitResult, eps: float, rational: bool
                 ) -> tuple[np.ndarray, np.ndarray | None]:
    """The knots of ``res`` plus one, and (NURBS) its curve's coefficients on them.

    The new knot goes to the middle of the knot span (domain ends included) with the largest
    residual sum of squares among spans wider than ``4 eps``; inserting a knot (Boehm) leaves
    the curve unchanged, so the fit on the seed can only be as good or better.
    """
    theta = (res.knots - data.a) / data.width
    edges = np.concatenate([[0.0], theta, [1.0]])
    r2 = np.sum((res.curve.evaluate(data.t) - data.p) ** 2, axis=1)
    span = np.clip(np.searchsorted(edges, data.u, side="right") - 1, 0, edges.size - 2)
    ss = np.bincount(span, weights=r2, minlength=edges.size - 1)
    ss[np.diff(edges) <= 4 * eps] = -1.0
    j = int(np.argmax(ss))
    new = 0.5 * (edges[j] + edges[j + 1])
    th = np.sort(np.append(theta, new))
    if not rational:
        return th, None
    c = res.curve.insert_knot(new * data.width + data.a)
    w = c.weights
    pts = (c.control_points - data.center) / data.scale
    return th, np.hstack([pts * w[:, None], w[:, None]]).ravel()


def _fit_auto(t, p, data, degree, rational, alpha, eps, gen, strategy, n_starts,
              max_evaluations, criterion, max_knots, t0) -> FitResult:
    distinct = np.unique(data.u).shape[0]
    top = distinct - degree - 1
    if top < 0:
        _check_count(data, 0, degree)
    kmax = min(30, max(top - 1, 0)) if max_knots is None else min(int(max_knots), top)
    if kmax < 0:
        raise ValueError(f"max_knots must be >= 0, got {max_knots}")
    counts, rss_l, crit_l, results = [], [], [], []
    best_i, since = 0, 0
    q = data.dim + (1 if rational else 0)
    for k in range(kmax + 1):
        # each count gets a third of the default starts
        m_eff = min(data.m, _SUBSAMPLE)
        ns = n_starts if n_starts is not None else max(1, _default_starts(m_eff, k, q) // 3)
        # from the second count on, the previous fit with one knot inserted is the first
        # start and a candidate, so the rss cannot increase with the count
        seed = _insert_seed(data, results[-1], eps, rational) if results else None
        r = _fit_n(t, data, k, degree, rational, alpha, eps, gen, strategy, ns,
                   max_evaluations, None if seed is None else seed[0],
                   () if seed is None or seed[1] is None else (seed,), time.perf_counter())
        aic, bic, gcv = _information(data, r.rss, k, degree, rational)
        value = {"bic": bic, "aic": aic, "gcv": gcv}[criterion]
        counts.append(k)
        rss_l.append(r.rss)
        crit_l.append(value)
        results.append(r)
        if value < crit_l[best_i]:
            best_i, since = len(crit_l) - 1, 0
        else:
            since += 1
            if since >= 4:
                break
    best = results[best_i]
    crit = {"n_knots": np.array(counts), "rss": np.array(rss_l), criterion: np.array(crit_l),
            "name": criterion}
    n_eval = sum(r.n_evaluations for r in results)
    return FitResult(best.curve, best.rss, n_eval, best.trace, best.aic, best.bic, best.params,
                     best.n_knots, crit, time.perf_counter() - t0)
