"""A fairing problem: an energy over the free (interior) knots of a curve or patch.

The control points and weights are fixed; the state ``x`` holds the interior knots (for a patch:
u-interior then v-interior, concatenated), starting from the shape's own interior knots ``x0``
(for the paper's curves the unit-spaced default knots; for a CAD curve its chord-length knots).

The bound
---------
``bound`` is a fraction of the neighbouring knot spans: knot ``i`` stays in
``[x0_i - bound * (x0_i - x0_{i-1}), x0_i + bound * (x0_{i+1} - x0_i)]`` (neighbours in the full
knot vector of its direction, the domain's ends included), intersected with the domain. On
unit-spaced knots that is the paper's ``x0 +- bound`` (default 0.5); it maps with the knots under
``t -> a t + b``, so a remapped shape is faired exactly like the original.

Knot order
----------
With ``bound <= 0.5`` the boxes do not overlap and the box alone keeps the knots in order; a
larger ``bound`` lets boxes overlap, and then **states whose knots are not strictly increasing
(within each direction, ends included) are infeasible**: :meth:`FairingProblem.in_bounds` is
False, :meth:`FairingProblem.energy` returns ``inf`` and the samplers reject such proposals
without evaluating them. Nothing is clipped or reordered.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .. import _checks
from ..geometry.nurbs import NurbsCurve, NurbsSurface
from ._kernels import energy_rows, full_energy
from .energy import (
    _check_shape,
    build_record,
    call_user,
    check_metric,
    copy_record,
    domain_ends,
    free_knots,
)

__all__ = ["FairingProblem"]


def _neighbours(knots: np.ndarray, degree: int, n_basis: int) -> tuple[np.ndarray, np.ndarray]:
    """The knots left and right of each interior knot in the full vector (ends included)."""
    t = np.asarray(knots, dtype=float)
    return t[degree: n_basis - 1], t[degree + 2: n_basis + 1]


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
        Each knot stays within ``bound`` times its neighbouring spans of ``x0`` (default 0.5,
        the paper's; see the module docstring); ``> 0``.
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
    spans : ndarray, shape (n,)
        The mean of the two knot spans beside each free knot of ``x0``, the unit of the
        samplers' steps (1 on unit-spaced knots).
    ndim : int
        ``n``, the number of free knots.
    n_free_u : int
        How many of the free knots belong to u (all of them for a curve).
    ends : ndarray, shape (4,)
        The domain ``(u0, u1, v0, v1)`` (a curve repeats ``u0, u1``).
    compiled : bool
        Whether the energy runs in compiled code (False for a callable metric).
    """

    def __init__(self, shape: NurbsCurve | NurbsSurface, metric: str | Callable = "curvature",
                 bound: float = 0.5, **metric_options: Any) -> None:
        self.shape = _check_shape(shape)
        self.metric = check_metric(metric, shape)
        self.bound = _checks.positive("bound", bound)
        self.metric_options = dict(metric_options)
        x0 = free_knots(shape)
        if x0.shape[0] == 0:
            raise ValueError(f"shape has no interior knots to move: {shape!r}")
        self.x0 = x0
        self.ends = domain_ends(shape)
        if isinstance(shape, NurbsCurve):
            self.n_free_u = x0.shape[0]
            left, right = _neighbours(shape.knots, shape.degree, shape.n_basis)
            dom_lo = np.full(x0.shape[0], self.ends[0])
            dom_hi = np.full(x0.shape[0], self.ends[1])
        else:
            nu, nv = shape.shape
            self.n_free_u = nu - shape.degree_u - 1
            lu, ru = _neighbours(shape.knots_u, shape.degree_u, nu)
            lv, rv = _neighbours(shape.knots_v, shape.degree_v, nv)
            left, right = np.concatenate([lu, lv]), np.concatenate([ru, rv])
            is_u = np.arange(x0.shape[0]) < self.n_free_u
            dom_lo = np.where(is_u, self.ends[0], self.ends[2])
            dom_hi = np.where(is_u, self.ends[1], self.ends[3])
        self.lower = np.maximum(x0 - self.bound * (x0 - left), dom_lo)
        self.upper = np.minimum(x0 + self.bound * (right - x0), dom_hi)
        self.spans = 0.5 * (right - left)
        for a in (self.x0, self.lower, self.upper, self.spans, self.ends):
            a.setflags(write=False)
        self.ndim = int(x0.shape[0])
        if callable(self.metric):
            if metric_options:
                raise TypeError(
                    f"a callable metric takes no options, got {sorted(metric_options)}"
                )
            self.compiled = False
            self._record = None
        else:
            self.compiled = True
            self._record = build_record(shape, self.metric, self.metric_options)

    # ------------------------------------------------------------------------------------
    def record(self, x: np.ndarray | None = None) -> tuple:
        """A private copy of the compiled metric's record (caches not filled), for one run;
        with the free knots ``x`` ``(n,)`` written into it (default ``x0``).

        Raises
        ------
        TypeError
            For a callable metric (nothing compiled).
        """
        if self._record is None:
            raise TypeError("a callable metric has no compiled record")
        M = copy_record(self._record)
        if x is not None:
            vector, index = self.knot_slot(M)
            for j, v in enumerate(np.asarray(x, dtype=float).tolist()):
                vector(j)[index(j)] = v
        return M

    def knot_slot(self, M: tuple) -> tuple[Callable, Callable]:
        """Where free knot ``j`` lives in the record ``M``: ``(vector(j), index(j))``, the
        working knot vector and the position in it."""
        nu = self.n_free_u
        if isinstance(self.shape, NurbsCurve):
            return (lambda j: M.knots), (lambda j: M.degree + 1 + j)
        return ((lambda j: M.knots_u if j < nu else M.knots_v),
                (lambda j: M.degree_u + 1 + j if j < nu else M.degree_v + 1 + j - nu))

    def kernel_args(self) -> tuple:
        """``(lower, upper, n_free_u, ends)`` as the compiled kernels take them."""
        return (np.ascontiguousarray(self.lower), np.ascontiguousarray(self.upper),
                self.n_free_u, np.ascontiguousarray(self.ends))

    def _as_x(self, x: Any, name: str = "x") -> np.ndarray:
        a = np.ascontiguousarray(np.asarray(x, dtype=float))
        if a.shape != (self.ndim,):
            raise ValueError(f"{name} must have shape ({self.ndim},), got {a.shape}")
        return a

    def in_bounds(self, x: Any) -> bool:
        """Whether ``x`` is in the box and its knots are strictly increasing."""
        a = self._as_x(x)
        if not np.isfinite(a).all() or np.any(a < self.lower) or np.any(a > self.upper):
            return False
        u0, u1, v0, v1 = self.ends
        nu = self.n_free_u
        if np.any(np.diff(np.concatenate([[u0], a[:nu], [u1]])) <= 0):
            return False
        return not (a.shape[0] > nu and np.any(np.diff(np.concatenate([[v0], a[nu:], [v1]]))
                                               <= 0))

    def energy(self, x: Any) -> float:
        """The energy at ``x`` ``(n,)``; ``inf`` outside the feasible set."""
        a = self._as_x(x)
        if not self.in_bounds(a):
            return float("inf")
        if self.compiled:
            return float(full_energy(self.record(a)))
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
            return energy_rows(self.record(), A, *self.kernel_args())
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
