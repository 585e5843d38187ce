"""The one Levenberg-Marquardt engine of the fits, and the one builder of their normal equations.

Private, compiled (numba), shared by every least-squares problem of :mod:`knotlab.fitting`: the
knot search (variable projection), the NURBS polish on ``(P, log w)`` and the joint refinement
of knots, control points and weights; a surface fit plugs in the same way.

Reverse communication
---------------------
The engine never calls a problem. Its whole state lives in an :class:`LMState` of arrays, so a
run can stop after any step and resume bit for bit (a run cut into chunks of bounded work
computes exactly what an uncut run computes). A problem supplies a small compiled *pump* that
asks the state what it needs next and answers::

    while work < budget:
        need = st.i[STATUS]
        if need == NEED_COST:       # evaluate the trial point st.trial (after projecting it)
            cost, rss = ...         # penalised cost and plain rss at st.trial
            if lm_take_cost(st, cost, rss):
                ...                 # accepted: st.x is the new iterate; record it
        elif need == NEED_NORMAL:   # Jacobian products at st.x (the last point evaluated)
            cost = normal_equations(st, jtj, jtr, colsum, ressum, rss, n_res, dmat, tl,
                                    tgrad, alpha)
            lm_take_normal(st)
        else:
            break                   # CONVERGED, STALLED, MAX_ITER, FAILED or BUDGET

The first request is the cost at the start point (``st.trial = x0``); the normal equations
are always asked for at the point whose cost was evaluated last, so a pump may keep that
point's basis, coefficients and residuals in its workspace. :class:`knotlab.fitting._core.LMRun`
drives a pump from Python in chunks of bounded work.

The method
----------
Marquardt's scaling ``(H + mu D) dx = -g``, ``D = diag(H)`` floored at ``1e-12 max diag(H)``,
solved by a dense Cholesky factorisation; a matrix that is not positive definite or a step
that is not finite counts as a rejected step. Nielsen's damping update: on acceptance
``mu *= max(1/3, 1 - (2 rho - 1)^3)`` with the gain ratio ``rho``, ``nu = 2``; on rejection
``mu *= nu, nu *= 2``; the run stalls when ``nu`` reaches ``2**40``. A run converges when the
relative decrease of the cost is at most ``ftol``, the step at most ``xtol (1 + max |x|)``, or
the rss at most ``rss_floor``.

Normal equations with the order penalty
---------------------------------------
The penalised residuals of eq. 17 are ``r_i = S_i + alpha Tail``, so with ``J`` the Jacobian of
``S`` (``n_res`` rows) and ``t = grad Tail``::

    cost = rss + 2 alpha Tail sum(S) + n_res (alpha Tail)^2
    H    = J^T J + alpha (c t^T + t c^T) + n_res alpha^2 t t^T,   c = J^T 1
    g    = J^T S + alpha Tail c + alpha sum(S) t + n_res alpha^2 Tail t

:func:`normal_equations` forms them from ``J^T J``, ``J^T S`` and ``c`` taken with respect to the
*knots*, applying the chain rule ``d knots / d variables`` (Jupp's log gaps) to the leading knot
block; ``alpha = 0`` and no knot block give the plain Gauss-Newton system (the polish).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

__all__ = [
    "BUDGET",
    "CONVERGED",
    "FAILED",
    "MAX_ITER",
    "NEED_COST",
    "NEED_NORMAL",
    "STALLED",
    "LMState",
    "finite",
    "jupp_chain",
    "jupp_to_knots",
    "lm_next",
    "lm_state",
    "lm_take_cost",
    "lm_take_normal",
    "normal_equations",
    "penalised_cost",
    "raw_chain",
    "tail",
]

#: the curve's kernels and the engine never allocate an array, so they are compiled without
#: numba's reference counting (``_nrt=False``): no incref/decref of every array they receive,
#: view or pass on, which was about a tenth of their compile time (the arrays are the caller's,
#: alive for the whole call)
_OPTS = {"cache": True, "nogil": True, "error_model": "numpy", "_nrt": False}
_INLINE = {**_OPTS, "inline": "always"}
#: functions only compiled code calls: no CPython or C wrapper (compiled, never called, each
#: costs compile time; most for a function of many arrays)
_HELPER = {**_OPTS, "no_cpython_wrapper": True, "no_cfunc_wrapper": True}
#: entry points called from Python: no C wrapper
_ENTRY = {**_OPTS, "no_cfunc_wrapper": True}
#: the same three for kernels that allocate arrays (the surface's), with reference counting;
#: a function without an explicit ``_nrt`` inherits its caller's, so these set it
_INLINE_NRT = {**_INLINE, "_nrt": True}
_HELPER_NRT = {**_HELPER, "_nrt": True}
_ENTRY_NRT = {**_ENTRY, "_nrt": True}

# what the engine needs next (st.i[STATUS]); the last five end the run
NEED_COST, NEED_NORMAL, CONVERGED, STALLED, MAX_ITER, FAILED, BUDGET = range(7)
# st.f entries
COST, RSS, MU, NU, PRED, NIELSEN, MU_MIN, FTOL, XTOL, RSS_FLOOR = range(10)
# st.i entries
STATUS, N_ITER, MAX_ITERS, DONE_NEXT, STARTED = range(5)
_NU_MAX = 2.0**40


class LMState(NamedTuple):
    """The whole state of one Levenberg-Marquardt run (arrays, so compiled code updates it).

    Attributes
    ----------
    x : ndarray, shape (n,)
        The current iterate (the best point so far).
    trial : ndarray, shape (n,)
        The point whose cost the engine asks for (``NEED_COST``).
    h : ndarray, shape (n, n)
        Penalised normal matrix at ``x`` (written by the pump through :func:`normal_equations`).
    g : ndarray, shape (n,)
        Gradient (``J^T r``) at ``x``.
    diag : ndarray, shape (n,)
        Marquardt's scaling at ``x``.
    low : ndarray, shape (n, n)
        Scratch for the Cholesky factor.
    step : ndarray, shape (n,)
        The last step.
    jd : ndarray, shape (n, n)
        Scratch of :func:`normal_equations`.
    cs, tv : ndarray, shape (n,)
        Scratch of :func:`normal_equations`.
    f : ndarray, shape (10,)
        Floats: cost, rss, mu, nu, predicted decrease, Nielsen's update (1) or not (0),
        the smallest mu, ftol, xtol, rss_floor.
    i : ndarray, shape (5,)
        Integers: status, accepted steps, max_iter, (unused), started.
    """

    x: np.ndarray
    trial: np.ndarray
    h: np.ndarray
    g: np.ndarray
    diag: np.ndarray
    low: np.ndarray
    step: np.ndarray
    jd: np.ndarray
    cs: np.ndarray
    tv: np.ndarray
    f: np.ndarray
    i: np.ndarray


def lm_state(x0: np.ndarray, *, ftol: float, max_iter: int, xtol: float = 1e-9,
             rss_floor: float = 0.0, mu0: float = 1e-3, nielsen: bool = True) -> LMState:
    """A fresh run from ``x0`` (the first request is the cost at ``x0``).

    Parameters
    ----------
    x0 : ndarray, shape (n,)
    ftol : float
        Converged when the relative decrease of the cost is at most this.
    max_iter : int
        Accepted steps at most.
    xtol : float
        Converged when ``max |dx| <= xtol (1 + max |x|)``.
    rss_floor : float
        Converged when the rss is at most this (an exact fit).
    mu0 : float
        Initial damping (relative to Marquardt's scaling).
    nielsen : bool
        Nielsen's update of the damping after an accepted step (from the gain ratio); else
        ``mu = max(mu / 3, 1e-12)``.
    """
    x0 = np.ascontiguousarray(x0, dtype=float)
    n = x0.shape[0]
    f = np.zeros(10)
    f[COST] = f[RSS] = np.inf
    f[MU], f[NU], f[FTOL], f[XTOL], f[RSS_FLOOR] = mu0, 2.0, ftol, xtol, rss_floor
    f[NIELSEN], f[MU_MIN] = float(nielsen), 1e-12
    i = np.zeros(5, dtype=np.int64)
    i[STATUS], i[MAX_ITERS] = NEED_COST, max_iter
    return LMState(x0.copy(), x0.copy(), np.zeros((n, n)), np.zeros(n), np.ones(n),
                   np.zeros((n, n)), np.zeros(n), np.zeros((n, n)), np.zeros(n), np.zeros(n),
                   f, i)


@njit(**_HELPER)
def _lm_next(x, trial, h, g, diag, low, step, f, i, cost, rss):
    """:func:`lm_next` on the state's arrays (compiled helpers take arrays, not records).

    ``NEED_NORMAL`` answered (the pump wrote ``st.h``, ``st.g`` at ``st.x``; ``cost``, ``rss``
    unused): set the scaling, propose a step. ``NEED_COST`` answered with the penalised
    ``cost`` and the ``rss`` at ``st.trial``: accept it (returns ``True``) or reject it and
    propose a more damped step. The first cost (the start point) is always accepted when
    finite; a start point with a non-finite cost ends the run (``FAILED``).
    """
    n = x.shape[0]
    if i[STATUS] == NEED_NORMAL:
        dmax = 0.0
        for r in range(n):
            if h[r, r] > dmax:
                dmax = h[r, r]
        floor = 1e-12 * (1e-300 if 1e-300 > dmax else dmax)  # (no max(): see _kernels)
        for r in range(n):
            v = h[r, r]
            diag[r] = v if v > floor else floor
        if not math.isfinite(dmax):
            i[STATUS] = STALLED
            return False
    else:  # NEED_COST answered
        if i[STARTED] == 0:
            i[STARTED] = 1
            if not math.isfinite(cost):
                i[STATUS] = FAILED
                return False
            for r in range(n):
                x[r] = trial[r]
            f[COST], f[RSS] = cost, rss
            i[STATUS] = NEED_NORMAL if i[MAX_ITERS] > 0 and rss > f[RSS_FLOOR] else CONVERGED
            return True
        old = f[COST]
        if math.isfinite(cost) and cost < old:
            if f[NIELSEN] > 0:
                pred = f[PRED]
                rho = (old - cost) / pred if pred > 0 else 0.0
                e = 1.0 - (2.0 * rho - 1.0) ** 3
                f[MU] *= e if e > 1.0 / 3.0 else 1.0 / 3.0
            else:
                mu = f[MU] / 3.0
                f[MU] = f[MU_MIN] if f[MU_MIN] > mu else mu
            f[NU] = 2.0
            big = 0.0
            dx = 0.0
            for r in range(n):
                a = abs(x[r])
                if a > big:
                    big = a
                a = abs(trial[r] - x[r])
                if a > dx:
                    dx = a
            done = old - cost <= f[FTOL] * old or dx <= f[XTOL] * (1.0 + big) \
                or rss <= f[RSS_FLOOR]
            for r in range(n):
                x[r] = trial[r]
            f[COST], f[RSS] = cost, rss
            i[N_ITER] += 1
            if done:
                i[STATUS] = CONVERGED
            elif i[N_ITER] >= i[MAX_ITERS]:
                i[STATUS] = MAX_ITER
            else:
                i[STATUS] = NEED_NORMAL
            return True
        f[MU] *= f[NU]
        f[NU] *= 2.0
    # then a (more damped) step: solve (H + mu D) dx = -g for the next trial point, raising mu
    # until it works (here, not in a helper of its own: one compiled function less, about
    # 0.5 s of a cold start)
    while f[NU] < _NU_MAX:
        mu = f[MU]
        ok = np.bool_(True)  # (not ``True``: a literal retypes the function once more)
        for r in range(n):  # Cholesky of H + mu D, lower triangle
            for c in range(r + 1):
                s = h[r, c]
                if r == c:
                    s += mu * diag[r]
                for k in range(c):
                    s -= low[r, k] * low[c, k]
                if r == c:
                    if not s > 0.0:  # also catches NaN
                        ok = False
                        break
                    low[r, r] = math.sqrt(s)
                else:
                    low[r, c] = s / low[c, c]
            if not ok:
                break
        if ok:
            for r in range(n):
                s = -g[r]
                for k in range(r):
                    s -= low[r, k] * step[k]
                step[r] = s / low[r, r]
            for r in range(n - 1, -1, -1):
                s = step[r]
                for k in range(r + 1, n):
                    s -= low[k, r] * step[k]
                step[r] = s / low[r, r]
            pred = 0.0
            for r in range(n):
                hs = 0.0
                for c in range(n):
                    hs += h[r, c] * step[c]
                pred -= step[r] * (2.0 * g[r] + hs)
                if not math.isfinite(step[r]):
                    ok = False
            if ok:
                for r in range(n):
                    trial[r] = x[r] + step[r]
                f[PRED] = pred
                i[STATUS] = NEED_COST
                return False
        f[MU] = mu * f[NU]
        f[NU] *= 2.0
    i[STATUS] = STALLED
    return False


@njit(**_INLINE)
def lm_next(st, cost, rss):
    """The pump has answered the engine's request: advance the state machine.

    ``NEED_NORMAL`` answered (the pump wrote ``st.h``, ``st.g`` at ``st.x``; ``cost``, ``rss``
    unused): set the scaling, propose a step. ``NEED_COST`` answered with the penalised
    ``cost`` and the ``rss`` at ``st.trial``: accept it (returns ``True``) or reject it and
    propose a more damped step. The first cost (the start point) is always accepted when
    finite; a start point with a non-finite cost ends the run (``FAILED``).
    """
    return _lm_next(st.x, st.trial, st.h, st.g, st.diag, st.low, st.step, st.f, st.i, cost,
                    rss)


@njit(**_INLINE)
def lm_take_normal(st):
    """The pump has written ``st.h`` and ``st.g`` at ``st.x``: set the scaling, propose a step."""
    lm_next(st, 0.0, 0.0)


@njit(**_INLINE)
def lm_take_cost(st, cost, rss):
    """The pump has evaluated ``st.trial``: accept (``True``) or reject it."""
    return lm_next(st, cost, rss)


@njit(**_INLINE)
def penalised_cost(rss, ressum, n_res, tl, alpha):
    """``sum (S_i + alpha Tail)^2`` from ``rss = sum S_i^2`` and ``ressum = sum S_i``."""
    return rss + 2.0 * alpha * tl * ressum + n_res * (alpha * tl) ** 2


@njit(**_INLINE)
def normal_equations(st, jtj, jtr, colsum, ressum, rss, n_res, dmat, tl, tgrad, alpha):
    """The penalised Gauss-Newton system in the LM variables; returns the penalised cost.

    Parameters
    ----------
    st : LMState
        Receives ``st.h`` (``D^T J^T J D`` plus the penalty terms, module docstring) and
        ``st.g`` (the gradient); ``st.jd``, ``st.cs``, ``st.tv`` are scratch.
    jtj : ndarray, shape (nv, nv)
        ``J^T J`` of the residuals ``S`` with respect to the model unknowns, whose first
        ``nk = dmat.shape[0]`` are knots (any number, also 0), the rest linear unknowns.
    jtr, colsum : ndarray, shape (nv,)
        ``J^T S`` and ``J^T 1``.
    ressum, rss : float
        ``sum S_i`` and ``sum S_i^2``; ``n_res`` the number of residuals.
    dmat : ndarray, shape (nk, nk)
        ``d knots / d variables`` of the knot block (Jupp's transform; identity-like for the
        paper's raw knots).
    tl : float
        ``Tail`` at the current knots.
    tgrad : ndarray, shape (nk,)
        ``d Tail / d variables`` (already in the LM variables).
    alpha : float
        Penalty weight (0: no penalty).
    """
    return _normal_equations(st.h, st.g, st.jd, st.cs, st.tv, jtj, jtr, colsum, ressum, rss,
                             n_res, dmat, tl, tgrad, alpha)


@njit(**_HELPER)
def _normal_equations(h, g, jd, cs, tv, jtj, jtr, colsum, ressum, rss, n_res, dmat, tl, tgrad,
                      alpha):
    """:func:`normal_equations` on the state's arrays."""
    nv = jtr.shape[0]
    nk = dmat.shape[0]
    # chain rule on the knot block: column a < nk of J becomes sum_j J_j dmat[j, a]
    for a in range(nv):  # jd = (J^T J)[:, :nk] dmat
        for b in range(nk):
            s = 0.0
            for c in range(nk):
                s += jtj[a, c] * dmat[c, b]
            jd[a, b] = s
    for a in range(nv):
        for b in range(a + 1):
            if a < nk:  # then b < nk too
                s = 0.0
                for r in range(nk):
                    s += dmat[r, a] * jd[r, b]
                h[a, b] = s
            elif b < nk:
                h[a, b] = jd[a, b]
            else:
                h[a, b] = jtj[a, b]
    for a in range(nv):  # cs = J^T 1 and tv = grad Tail in the variables (0 beyond the knots)
        tv[a] = 0.0
        if a < nk:
            sg = 0.0
            sc = 0.0
            for r in range(nk):
                sg += dmat[r, a] * jtr[r]
                sc += dmat[r, a] * colsum[r]
            g[a] = sg
            cs[a] = sc
            tv[a] = tgrad[a]
        else:
            g[a] = jtr[a]
            cs[a] = colsum[a]
    n2 = n_res * alpha * alpha
    for a in range(nv):
        g[a] += alpha * tl * cs[a] + (alpha * ressum + n2 * tl) * tv[a]
        for b in range(a + 1):
            h[a, b] += alpha * (cs[a] * tv[b] + tv[a] * cs[b]) + n2 * tv[a] * tv[b]
    for a in range(nv):
        for b in range(a + 1, nv):
            h[a, b] = h[b, a]
    return penalised_cost(rss, ressum, n_res, tl, alpha)


# --------------------------------------------------------------------------------------------
# knot variables: the order penalty and Jupp's log gaps
# --------------------------------------------------------------------------------------------
@njit(**_ENTRY)
def tail(raw, eps, grad):
    """``Tail`` (eq. 18) of the interior knots ``raw`` with the ends 0, 1; gradient into ``grad``.

    ``Tail = sum_j R(gap_j - eps)`` over the ``n + 1`` gaps (domain ends included),
    ``R(x) = (-x)^3`` for ``x <= 0``.
    """
    k = raw.shape[0]
    total = 0.0
    prev = 0.0
    dprev = 0.0
    for j in range(k + 1):
        cur = raw[j] if j < k else 1.0
        gap = cur - prev - eps
        v = -gap if gap < 0 else 0.0
        total += v * v * v
        d = -3.0 * v * v
        if j > 0:
            grad[j - 1] = dprev - d
        dprev = d
        prev = cur
    return total


#: Jupp's gaps never fall below this fraction of the domain (knots stay strictly inside)
GAP_MIN = 1e-12


@njit(**_ENTRY)
def jupp_to_knots(z, out, gaps):
    """Interior knots in (0, 1) into ``out`` from Jupp's log gaps ``z_j = log(g_j / g_{j-1})``.

    ``gaps`` ``(n + 1,)`` receives the normalised gaps (for :func:`jupp_chain`). Gaps that
    would fall below :data:`GAP_MIN` (exp underflow for large ``|z|``) are raised to it, so
    the knots increase strictly and stay inside (0, 1); non-finite ``z`` give NaN knots.
    """
    k = z.shape[0]
    gaps[0] = 0.0
    top = 0.0
    for j in range(k):
        gaps[j + 1] = gaps[j] + z[j]
        if gaps[j + 1] > top:
            top = gaps[j + 1]
    total = 0.0
    for j in range(k + 1):
        gaps[j] = math.exp(gaps[j] - top)
        total += gaps[j]
    small = np.int64(0)
    rest = 0.0
    for j in range(k + 1):
        gaps[j] /= total
        if gaps[j] < GAP_MIN:
            small += 1
        else:
            rest += gaps[j]
    if small > 0:  # rare: only far outside the region any penalty allows
        scale = (1.0 - small * GAP_MIN) / rest
        for j in range(k + 1):
            gaps[j] = GAP_MIN if gaps[j] < GAP_MIN else gaps[j] * scale
    acc = 0.0
    for j in range(k):
        acc += gaps[j]
        out[j] = acc


@njit(**_INLINE)
def finite(a):
    """Whether every entry of the 1-d array ``a`` is finite."""
    for v in a:
        if not math.isfinite(v):
            return False
    return True


@njit(**_ENTRY)
def jupp_chain(gaps, tgrad_knots, dmat, tgrad_vars):
    """``d theta / d z`` into ``dmat`` ``(n, n)`` and ``d Tail / d z`` into ``tgrad_vars``.

    ``gaps`` from :func:`jupp_to_knots`; ``tgrad_knots`` the gradient of ``Tail`` in the knots.
    ``d g_i / d z_l = g_i ([i > l] - sum_{r > l} g_r)`` and ``theta_j = sum_{i <= j} g_i``.
    """
    k = gaps.shape[0] - 1
    for ll in range(k):
        above = 0.0
        for r in range(ll + 1, k + 1):
            above += gaps[r]
        acc = 0.0
        for j in range(k):
            acc += gaps[j] * ((1.0 if j > ll else 0.0) - above)
            dmat[j, ll] = acc
    for ll in range(k):
        s = 0.0
        for j in range(k):
            s += dmat[j, ll] * tgrad_knots[j]
        tgrad_vars[ll] = s


@njit(**_INLINE)
def raw_knots(x, out):
    """The paper's raw variables as basis knots: ``x`` clipped to [0, 1] and sorted into ``out``.

    Returns nothing; :func:`raw_chain` gives the matching ``d knots / d x``.
    """
    k = x.shape[0]
    for j in range(k):
        v = 0.0 if 0.0 > x[j] else x[j]
        out[j] = 1.0 if 1.0 < v else v
    for j in range(1, k):  # insertion sort (a handful of knots)
        v = out[j]
        r = j - 1
        while r >= 0 and out[r] > v:
            out[r + 1] = out[r]
            r -= 1
        out[r + 1] = v


@njit(**_INLINE)
def raw_chain(x, dmat):
    """``d sorted(clip(x)) / d x``: a permutation, zero where ``x`` is clipped (ties: by index)."""
    k = x.shape[0]
    for r in range(k):
        for c in range(k):
            dmat[r, c] = 0.0
    for c in range(k):
        rank = np.int64(0)
        for j in range(k):
            if x[j] < x[c] or (x[j] == x[c] and j < c):
                rank += 1
        if 0.0 < x[c] < 1.0:
            dmat[rank, c] = 1.0
