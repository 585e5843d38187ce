"""A fairing problem: an energy over the free (interior) knots of a curve or patch.

The control points and weights are fixed; the state ``x`` holds the interior knots (for a patch:
u-interior then v-interior, concatenated). Each knot stays within ``bound`` of its starting
value (the shape's own interior knots, by default the unit-spaced default knot vector).

Knot order
----------
The box is ``x0 - bound <= x <= x0 + bound``, intersected with the domain. With unit-spaced
knots and ``bound <= 0.5`` (the paper's setting) the box alone keeps the knots in order; a
larger ``bound`` lets boxes overlap, and then **states whose knots are not strictly increasing
(within each direction, ends included) are infeasible**: :meth:`FairingProblem.in_bounds` is
False, :meth:`FairingProblem.energy` returns ``inf`` and the samplers reject such proposals
without evaluating them. Nothing is clipped or reordered.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface
from . import _kernels as FK
from .energy import _check_shape, call_user, check_metric, compile_problem, free_knots

__all__ = ["FairingProblem"]


def private_copy(P: tuple) -> tuple:
    """The problem tuple with its own working knot vectors.

    The kernels write the free knots into ``P[7]``/``P[8]`` in place; every call and every run
    works on its own copy, so threads sharing a problem do not race.
    """
    return (*P[:7], P[7].copy(), P[8].copy(), *P[9:])


def check_bound(bound: Any) -> float:
    """``bound`` as a float; a ``TypeError``/``ValueError`` unless it is a finite number > 0."""
    if isinstance(bound, bool) or not isinstance(bound, int | float | np.integer | np.floating):
        raise TypeError(f"bound must be a number, got {bound!r}")
    if not np.isfinite(bound) or bound <= 0:
        raise ValueError(f"bound must be finite and > 0, got {bound!r}")
    return float(bound)


class FairingProblem:
    """Energy of a curve or patch as a function of its free knots.

    Parameters
    ----------
    shape : NurbsCurve or NurbsSurface
        The shape; its interior knots are the starting point ``x0``.
    metric : str or callable, optional
        A metric of :mod:`knotlab.fairing.energy` (default ``"curvature"``) or ``f(shape) ->
        float``.
    bound : float, optional
        Each knot stays within ``bound`` of ``x0`` (default 0.5, the paper's); ``> 0``.
    **metric_options
        Passed to the metric (``dt``, ``tessellation``, ``point``, ...).

    Attributes
    ----------
    shape : NurbsCurve or NurbsSurface
    metric : str or callable
    bound : float
    x0 : ndarray, shape (n,)
    lower, upper : ndarray, shape (n,)
        The box (see the module docstring for the order constraint).
    ndim : int
        ``n``, the number of free knots.
    n_free_u : int
        How many of the free knots belong to u (all of them for a curve).
    compiled : bool
        Whether the energy runs in compiled code (False for a callable metric).
    """

    def __init__(self, shape: NurbsCurve | NurbsSurface, metric: str | Callable = "curvature",
                 bound: float = 0.5, **metric_options: Any) -> None:
        self.shape = _check_shape(shape)
        self.metric = check_metric(metric, shape)
        self.bound = check_bound(bound)
        self.metric_options = dict(metric_options)
        x0 = free_knots(shape)
        if x0.shape[0] == 0:
            raise ValueError(f"shape has no interior knots to move: {shape!r}")
        self.x0 = x0
        if isinstance(shape, NurbsCurve):
            self.n_free_u = x0.shape[0]
            lo, hi = shape.domain
            dom_lo = np.full(x0.shape[0], lo)
            dom_hi = np.full(x0.shape[0], hi)
        else:
            self.n_free_u = shape.interior_knots[0].shape[0]
            (u0, u1), (v0, v1) = shape.domain
            nu = self.n_free_u
            dom_lo = np.where(np.arange(x0.shape[0]) < nu, u0, v0)
            dom_hi = np.where(np.arange(x0.shape[0]) < nu, u1, v1)
        self.lower = np.maximum(x0 - self.bound, dom_lo)
        self.upper = np.minimum(x0 + self.bound, dom_hi)
        for a in (self.x0, self.lower, self.upper):
            a.setflags(write=False)
        self.ndim = int(x0.shape[0])
        if callable(self.metric):
            if metric_options:
                raise TypeError(
                    f"a callable metric takes no options, got {sorted(metric_options)}"
                )
            self.compiled = False
            # a problem tuple for the order checks only (the metric code is never used)
            self._P = compile_problem(shape, "length", {})
        else:
            self.compiled = True
            self._P = compile_problem(shape, self.metric, self.metric_options)

    # ------------------------------------------------------------------------------------
    def _as_x(self, x: Any, name: str = "x") -> np.ndarray:
        a = np.ascontiguousarray(np.asarray(x, dtype=float))
        if a.shape != (self.ndim,):
            raise ValueError(f"{name} must have shape ({self.ndim},), got {a.shape}")
        return a

    def in_bounds(self, x: Any) -> bool:
        """Whether ``x`` is in the box and its knots are strictly increasing."""
        a = self._as_x(x)
        if not np.isfinite(a).all():
            return False
        return bool(FK.feasible(self._P, a, self.lower, self.upper))

    def energy(self, x: Any) -> float:
        """The energy at ``x`` ``(n,)``; ``inf`` outside the feasible set."""
        a = self._as_x(x)
        if not self.in_bounds(a):
            return float("inf")
        if self.compiled:
            return float(FK.energy_batch(private_copy(self._P), a[None, :], self.lower,
                                         self.upper)[0])
        return call_user(self.metric, self.shape_at(a))

    def energy_batch(self, X: Any) -> np.ndarray:
        """Energies of the rows of ``X`` ``(m, n)`` -> ``(m,)`` (one compiled loop).

        Infeasible rows give ``inf``. A callable metric is evaluated row by row in Python.
        """
        A = np.ascontiguousarray(np.asarray(X, dtype=float))
        if A.ndim != 2 or A.shape[1] != self.ndim:
            raise ValueError(f"X must have shape (m, {self.ndim}), got {A.shape}")
        if self.compiled:
            A = np.where(np.isfinite(A), A, np.nan)  # NaN fails every comparison: infeasible
            return FK.energy_batch(private_copy(self._P), A, self.lower, self.upper)
        return np.array([self.energy(row) for row in A])

    def shape_at(self, x: Any) -> NurbsCurve | NurbsSurface:
        """The shape with the free knots ``x`` (validated: knots must be non-decreasing)."""
        a = self._as_x(x)
        s = self.shape
        if isinstance(s, NurbsCurve):
            return s.with_interior_knots(a)
        nu = self.n_free_u
        ku = np.concatenate([s.knots_u[: s.degree_u + 1], a[:nu],
                             s.knots_u[s.shape[0]:]])
        kv = np.concatenate([s.knots_v[: s.degree_v + 1], a[nu:],
                             s.knots_v[s.shape[1]:]])
        return s.with_knots(ku, kv)

    def __repr__(self) -> str:
        m = self.metric if isinstance(self.metric, str) else getattr(self.metric, "__name__",
                                                                    "callable")
        return f"FairingProblem({self.shape!r}, metric={m!r}, bound={self.bound}, ndim={self.ndim})"
