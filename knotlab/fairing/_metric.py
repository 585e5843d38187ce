"""The interface between compiled energies and the compiled samplers (numba), private.

Every fairness metric is one *record*, a :class:`typing.NamedTuple` of arrays and scalars (numba
types each record class separately), built by :func:`knotlab.fairing.energy.build_record`. It
holds the shape's working knot vector(s), the fixed data (control points, tessellation grid,
Gauss nodes) and the metric's caches: the contribution of every chord, facet pair, knot span or
patch cell to the energy, so that a single-knot move recomputes only what the move changes.

A record class registers six compiled functions with :func:`register`; the samplers call them
through the generic names below, which numba resolves at compile time by the record's class, so
a sampler compiled for one metric contains that metric's code only (nothing is compiled for the
metrics a program does not use).

``full(M) -> float``
    Recompute every cache from the working knots; the exact energy.
``resum(M) -> float``
    The energy as the sum of the stored contributions (equal to ``full(M)`` while the caches are
    current), used to resynchronise a running sum.
``delta(M, j, v) -> float``
    Move free knot ``j`` to ``v`` in the working knots and return the energy change; the changed
    contributions go to the record's pending buffers, the caches are untouched.
``accept(M)``
    Commit the pending buffers of the last :func:`delta`.
``reject(M, j, v_old)``
    Put free knot ``j`` back to ``v_old`` after a :func:`delta`.
``set_free(M, x)``
    Write all free knots ``x`` into the working knot vector(s) (the caches become stale).

The math helpers shared by the metrics (angles between chords and normals) live here too.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.extending import overload

__all__ = ["accept", "angle_deg", "chord_angle", "delta", "full", "helper", "register",
           "reject", "resum", "set_free", "value_accept", "value_resum", "window"]

DEG = 180.0 / math.pi

#: The decorator of every compiled function that only compiled code calls (all but the entry
#: points of :mod:`knotlab.fairing._kernels`): cached like the others, but without the wrappers
#: that make a function callable from Python and C (``no_cpython_wrapper``,
#: ``no_cfunc_wrapper``). A wrapper nobody calls still costs its compile time, most for a
#: function taking a record, whose every field it would unbox (about 0.1 s each).
helper = njit(cache=True, nogil=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)
inlined = njit(cache=True, nogil=True, inline="always")

_IMPLEMENTATIONS: dict[type, dict[str, object]] = {}
_NAMES = ("full", "resum", "delta", "accept", "reject", "set_free")


def register(cls: type, **functions: object) -> None:
    """Register the compiled functions of a record class (all six names of :data:`_NAMES`)."""
    missing = set(_NAMES) - set(functions)
    if missing:
        raise TypeError(f"{cls.__name__}: missing {sorted(missing)}")
    _IMPLEMENTATIONS[cls] = dict(functions)


def _impl(M, name):
    """The Python source of the record class's implementation: an overload compiles it in place
    (a wrapper calling the dispatcher would be one more compilation per name)."""
    table = _IMPLEMENTATIONS.get(getattr(M, "instance_class", None))
    return None if table is None else table[name].py_func


# the generic names: plain Python stubs, resolved by ``@overload`` inside compiled code only
def full(M):  # pragma: no cover - compiled only
    raise NotImplementedError


def resum(M):  # pragma: no cover
    raise NotImplementedError


def delta(M, j, v):  # pragma: no cover
    raise NotImplementedError


def accept(M):  # pragma: no cover
    raise NotImplementedError


def reject(M, j, v_old):  # pragma: no cover
    raise NotImplementedError


def set_free(M, x):  # pragma: no cover
    raise NotImplementedError


@overload(full)
def _ov_full(M):
    return _impl(M, "full")


@overload(resum)
def _ov_resum(M):
    return _impl(M, "resum")


@overload(delta)
def _ov_delta(M, j, v):
    return _impl(M, "delta")


@overload(accept)
def _ov_accept(M):
    return _impl(M, "accept")


@overload(reject)
def _ov_reject(M, j, v_old):
    return _impl(M, "reject")


@overload(set_free)
def _ov_set_free(M, x):
    return _impl(M, "set_free")


# --------------------------------------------------------------------------------------------
# helpers
#
# Note on literals: numba compiles a separate specialisation of a function for every literal
# argument (``f(x, 0)`` and ``f(x, i)`` are two compilations), so calls between compiled
# functions pass ``np.int64(0)`` rather than ``0`` where other calls pass variables. Builtins
# such as ``min`` and ``max`` are compiled once per calling context (a helper's and an entry
# point's compile flags differ), so the kernels write ``a if a < b else b`` instead.
# --------------------------------------------------------------------------------------------
@inlined
def window(grid, lo, hi):
    """Indices ``i0, i1`` of the points of the sorted ``grid`` strictly inside ``(lo, hi)``
    (``i0 > i1`` if there are none), by bisection.

    A knot ``t_K`` changes a curve on the open interval ``(t_{K-p}, t_{K+p})`` only; at its ends
    the curve is continuous, so a point there moves by rounding at most (it is recomputed with
    its next move) and is left out.
    """
    a = np.int64(0)
    b = np.int64(grid.shape[0])
    while a < b:
        mid = (a + b) // 2
        if grid[mid] <= lo:
            a = mid + 1
        else:
            b = mid
    i0 = a
    b = np.int64(grid.shape[0])
    while a < b:
        mid = (a + b) // 2
        if grid[mid] < hi:
            a = mid + 1
        else:
            b = mid
    return i0, a - 1


@helper
def value_resum(M):
    """``resum`` of a metric without per-span contributions (a minimum): ``M.value[0]`` is the
    energy now, ``M.value[1]`` the pending one."""
    return M.value[0]


@helper
def value_accept(M):
    """``accept`` of a metric without per-span contributions: the pending energy becomes
    current."""
    M.value[0] = M.value[1]


# --------------------------------------------------------------------------------------------
# angles
# --------------------------------------------------------------------------------------------
@inlined
def atan2p(y, x):
    """``atan2(y, x)`` for ``y >= 0``; small angles (``y < x / 8``, under 7.2 degrees) by the
    odd Taylor series of ``atan`` to ``r**17`` (truncation error below ``r**19 / 19 < 1e-18``),
    which is 2-3x faster than the libm call and as accurate; ``atan2`` otherwise."""
    if x > 0.0 and y < 0.125 * x:
        r = y / x
        r2 = r * r
        t = 1.0 / 17.0
        t = 1.0 / 15.0 - r2 * t
        t = 1.0 / 13.0 - r2 * t
        t = 1.0 / 11.0 - r2 * t
        t = 1.0 / 9.0 - r2 * t
        t = 1.0 / 7.0 - r2 * t
        t = 1.0 / 5.0 - r2 * t
        t = 1.0 / 3.0 - r2 * t
        t = 1.0 - r2 * t
        return r * t
    return math.atan2(y, x)


@inlined
def chord_angle(px, py, pz, dx, dy, dz, planar):
    """Angle between two vectors in radians (planar: without the 3-D cross product); 0 if either
    is zero (``atan2(0, 0) = 0``)."""
    if planar:
        return atan2p(abs(px * dy - py * dx), px * dx + py * dy)
    cx = py * dz - pz * dy
    cy = pz * dx - px * dz
    cz = px * dy - py * dx
    return atan2p(math.sqrt(cx * cx + cy * cy + cz * cz), px * dx + py * dy + pz * dz)


@helper
def angle_deg(ax, ay, az, bx, by, bz):
    """Angle between two 3-D vectors in degrees (0 if either is zero)."""
    return chord_angle(ax, ay, az, bx, by, bz, False) * DEG
