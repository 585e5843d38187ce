"""Compiled Metropolis chunks and batch energies over any metric record (numba), private.

Every function here takes a metric record ``M`` (:mod:`knotlab.fairing._metric`); numba
compiles it once per record class, so a program that fairs curves by their curvature compiles
the curvature code only. The knot box and order are passed as plain arrays:

* ``lower``, ``upper`` ``(n,)`` the box of each free knot;
* ``n_free_u`` how many free knots belong to u (all of a curve's);
* ``ends`` ``(4,)`` the domain ``u0, u1, v0, v1`` (a curve repeats ``u0, u1``): the knots must
  be strictly increasing within each direction, ends included.

A single-knot move is checked against its neighbours only and evaluated incrementally
(:func:`knotlab.fairing._metric.delta`); the running energy is resynchronised with the stored
contributions every ``resync`` proposals, counted over the whole run, so the result does not
depend on how the run is cut into chunks. An all-knot move is a full evaluation.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ._metric import accept, delta, full, helper, inlined, reject, resum, set_free

#: The entry points, called from Python: no C wrapper (``no_cfunc_wrapper``), which only a
#: ``cfunc`` caller would use.
entry = njit(cache=True, nogil=True, no_cfunc_wrapper=True)


class Chunk(NamedTuple):
    """What a compiled chunk of iterations returns."""

    energy: float
    best_energy: float
    n_accepted: int
    n_proposed: int
    n_evaluations: int
    status: int  # 0 fine, 1 the energy was NaN (the state is the one before the proposal)


@inlined
def _copy(dst, src):
    """``dst[:] = src`` for 1-D arrays as a loop (an array slice assignment compiles numba's
    shape-error formatting: seconds of compile time)."""
    for i in range(src.shape[0]):
        dst[i] = src[i]


@helper
def feasible(x, lower, upper, n_free_u, ends):
    """Inside the box and strictly increasing within each direction (ends included)."""
    n = x.shape[0]
    for i in range(n):
        if not (lower[i] <= x[i] <= upper[i]):
            return False
    prev = ends[0]
    for i in range(n):
        if i == n_free_u:
            if not ends[1] > prev:
                return False
            prev = ends[2]
        if not x[i] > prev:
            return False
        prev = x[i]
    return (ends[1] if n_free_u >= n else ends[3]) > prev


@inlined
def _fits(x, j, v, lower, upper, n_free_u, ends):
    """Whether knot ``j`` of the feasible ``x`` may move to ``v`` (box and neighbours)."""
    if not (lower[j] <= v <= upper[j]):
        return False
    first = j == 0 or j == n_free_u
    last = j == x.shape[0] - 1 or j == n_free_u - 1
    left = (ends[0] if j < n_free_u else ends[2]) if first else x[j - 1]
    right = (ends[1] if j < n_free_u else ends[3]) if last else x[j + 1]
    return left < v < right


@entry
def full_energy(M):
    """The energy of the record's working knots as they are; fills its caches."""
    return full(M)


@entry
def energy_rows(M, X, lower, upper, n_free_u, ends):
    """Full energies of the rows of ``X`` ``(m, n)``; ``inf`` for infeasible rows."""
    out = np.empty(X.shape[0])
    for r in range(X.shape[0]):
        x = X[r]
        if not feasible(x, lower, upper, n_free_u, ends):
            out[r] = np.inf
            continue
        set_free(M, x)
        out[r] = full(M)
    return out


@inlined
def _best_from_log(best_x, x, log_j, log_v, n_log):
    """``best_x`` = ``x`` with the logged moves since the best undone (newest first)."""
    _copy(best_x, x)
    for q in range(n_log - 1, -1, -1):
        best_x[log_j[q]] = log_v[q]


@entry
def anneal_single(M, x, e, best_x, best_e, lower, upper, n_free_u, ends, temps, kb, draws,
                  sweeps, steps, members, offsets, it0, block_iterations, resync, log_j, log_v):
    """``len(temps)`` iterations of ``sweeps`` single-knot Metropolis steps each, in place.

    ``draws`` ``(len(temps) * sweeps, 3)``: which knot, the displacement (uniform in
    ``[-steps[j], steps[j]]``) and the acceptance test. ``M`` holds the caches of ``x``;
    iterations ``it0, it0 + 1, ...`` of the run (for the blocks and the resynchronisation).

    The best knots are tracked lazily (a new best costs O(1), not a copy of all ``n`` knots):
    after a new best the accepted moves are logged, and ``best_x`` is rebuilt from ``x`` and
    the log when the log is full or the chunk ends; ``log_j`` (int64) and ``log_v`` (float64),
    ``(n,)`` each, are its scratch (passed in: an allocation here would compile ``np.empty``
    twice more).
    """
    n = x.shape[0]
    n_blocks = offsets.shape[0] - 1
    n_log = np.int64(0)  # not 0: a literal argument is a second compilation
    tracking = False  # True: the best is x with the logged moves undone
    n_acc = 0
    n_prop = 0
    n_eval = 0
    status = 0
    row = 0
    for it in range(temps.shape[0]):
        kt = kb * temps[it]
        blk = ((it0 + it) // block_iterations) % n_blocks
        lo = offsets[blk]
        size = offsets[blk + 1] - lo
        for sw in range(sweeps):
            d = draws[row]
            row += 1
            n_prop += 1
            q = int(d[0] * size)
            j = members[lo + (q if q < size else size - 1)]  # no min(): one compilation less
            v = x[j] + steps[j] * (2.0 * d[1] - 1.0)
            if _fits(x, j, v, lower, upper, n_free_u, ends):
                de = delta(M, j, v)
                n_eval += 1
                # a NaN fails both tests: it is rejected, and the chunk ends (one exit: less
                # code to compile)
                if de <= 0.0 or d[2] < math.exp(-de / kt):
                    accept(M)
                    if tracking:
                        if n_log == n:
                            _best_from_log(best_x, x, log_j, log_v, n_log)
                            tracking = False
                        else:
                            log_j[n_log] = j
                            log_v[n_log] = x[j]
                            n_log += 1
                    x[j] = v
                    e = e + de
                    n_acc += 1
                    if e < best_e:
                        best_e = e
                        tracking = True
                        n_log = np.int64(0)
                else:
                    reject(M, j, x[j])
                    if math.isnan(de):
                        status = 1
                        break
            if ((it0 + it) * sweeps + sw + 1) % resync == 0:
                e = resum(M)
        if status:
            break
    if tracking:
        _best_from_log(best_x, x, log_j, log_v, n_log)
    return Chunk(e, best_e, n_acc, n_prop, n_eval, status)


@entry
def anneal_all(M, x, e, best_x, best_e, lower, upper, n_free_u, ends, temps, kb, draws,
               sweeps, steps, members, offsets, it0, block_iterations):
    """As :func:`anneal_single` with moves of every knot of the active block at once
    (``draws[:, j]`` moves knot ``j``, the last column is the acceptance test); full
    evaluations."""
    n = x.shape[0]
    xn = np.empty(n)
    n_blocks = offsets.shape[0] - 1
    acc_col = draws.shape[1] - 1
    n_acc = 0
    n_prop = 0
    n_eval = 0
    row = 0
    for it in range(temps.shape[0]):
        kt = kb * temps[it]
        blk = ((it0 + it) // block_iterations) % n_blocks
        lo = offsets[blk]
        for _ in range(sweeps):
            d = draws[row]
            row += 1
            n_prop += 1
            _copy(xn, x)
            for q in range(lo, offsets[blk + 1]):
                j = members[q]
                xn[j] = x[j] + steps[j] * (2.0 * d[j] - 1.0)
            if not feasible(xn, lower, upper, n_free_u, ends):
                continue
            set_free(M, xn)
            en = full(M)
            n_eval += 1
            if math.isnan(en):
                set_free(M, x)
                return Chunk(e, best_e, n_acc, n_prop, n_eval, 1)
            de = en - e
            if de <= 0.0 or d[acc_col] < math.exp(-de / kt):
                _copy(x, xn)
                e = en
                n_acc += 1
                if en < best_e:
                    best_e = en
                    _copy(best_x, xn)
    set_free(M, x)
    return Chunk(e, best_e, n_acc, n_prop, n_eval, 0)
