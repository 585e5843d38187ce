"""Knot vectors, the basis evaluator, :class:`NurbsCurve` and :class:`NurbsSurface`.

This is the only geometry code in knotlab. A NURBS is a B-spline in homogeneous coordinates
``(w*P, w)``, divided by ``w`` at the end; a surface is the tensor product of two curve bases.
Everything goes through one basis evaluator (de Boor's triangular scheme in
:mod:`knotlab.geometry._kernels`), exposed here as a sparse design matrix.

Evaluation outside the domain
-----------------------------
Parameters outside ``domain`` raise :class:`ValueError`. Values within ``1e-12`` times the domain's
width of an end are taken as that end (this absorbs rounding in ``np.linspace``-style grids);
nothing further is clipped silently.

Metadata
--------
Curves and surfaces carry ``meta``, a read-only mapping of descriptive entries (``name``,
``layer``, ... as :mod:`knotlab.io` fills them from a CAD file), empty by default. It travels
with the shape through ``with_knots``, ``with_interior_knots``, ``insert_knot`` and pickling
(a faired shape keeps its name), is set with ``with_meta(...)``, and is ignored by ``==``:
two shapes with the same data are equal whatever they are called.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, NoReturn

import numpy as np

from .. import _checks
from . import _kernels as K

if TYPE_CHECKING:
    from scipy.sparse import csr_array

__all__ = [
    "NurbsCurve",
    "NurbsSurface",
    "default_knots",
    "design_matrix",
    "validate_knots",
]

_DOMAIN_RTOL = 1e-12
_NO_META: Mapping[str, Any] = MappingProxyType({})


def _merged_meta(old: Mapping[str, Any], new: Mapping[str, Any] | None,
                 entries: dict[str, Any]) -> Mapping[str, Any]:
    """``old`` updated with ``new`` and ``entries`` (string keys), as a read-only mapping."""
    if new is not None and not isinstance(new, Mapping):
        raise TypeError(f"meta must be a mapping, got {type(new).__name__}")
    out = {**old, **(new or {}), **entries}
    bad = [k for k in out if not isinstance(k, str)]
    if bad:
        raise TypeError(f"meta keys must be strings, got {bad[0]!r}")
    return MappingProxyType(out)


def _rebuild(cls: type, args: tuple, meta: dict[str, Any]):
    """Unpickle a shape: the trusted constructor, then its metadata."""
    return cls._trusted(*args)._keep_meta(MappingProxyType(meta))


# --------------------------------------------------------------------------------------------
# knot vectors
# --------------------------------------------------------------------------------------------
def default_knots(n_basis: int, degree: int) -> np.ndarray:
    """Clamped knot vector with interior knots at unit spacing (the fairing paper's default).

    Parameters
    ----------
    n_basis : int
        Number of control points / basis functions, ``>= degree + 1``.
    degree : int
        Polynomial degree, ``>= 1``.

    Returns
    -------
    knots : ndarray, shape (n_basis + degree + 1,)
        ``[0]*(degree+1) + [1, 2, ..., n_basis-degree-1] + [n_basis-degree]*(degree+1)``,
        e.g. 6 points, degree 3 -> ``[0,0,0,0,1,2,3,3,3,3]``.
    """
    degree = _check_degree(degree)
    if n_basis < degree + 1:
        raise ValueError(f"need at least degree+1={degree + 1} control points, got {n_basis}")
    end = n_basis - degree
    return np.concatenate(
        [np.zeros(degree), np.arange(end + 1, dtype=float), np.full(degree, float(end))]
    )


def _check_degree(degree: Any, name: str = "degree") -> int:
    """``degree`` as an ``int >= 1``; a float (even ``3.0``), a bool or a string is a TypeError."""
    return _checks.integer(name, degree, low=1)


def _real_array(value: Any, name: str) -> np.ndarray:
    """``value`` as a new float array; a ``TypeError`` for complex or non-numeric values.

    NumPy would drop the imaginary part of complex input with only a warning; here it is refused.
    """
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None
    if np.iscomplexobj(a):
        raise TypeError(f"{name} must be real numbers, got complex values")
    try:
        return np.array(a, dtype=float, copy=True)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers: {exc}") from None


def validate_knots(knots: Any, n_basis: int, degree: int, name: str = "knots") -> np.ndarray:
    """Check a knot vector and return it as a read-only float array.

    Raises
    ------
    ValueError
        When the count is not ``n_basis + degree + 1``, a value is not finite, the sequence
        decreases, an interior knot repeats more than ``degree`` times (an end more than
        ``degree + 1`` times), or the domain ``[knots[degree], knots[n_basis]]`` is empty.
    """
    t = _real_array(knots, name)
    if t.ndim != 1:
        raise ValueError(f"{name} must be one-dimensional, got shape {t.shape}")
    want = n_basis + degree + 1
    if t.shape[0] != want:
        raise ValueError(
            f"{name} must have n_basis + degree + 1 = {n_basis} + {degree} + 1 = {want} "
            f"values, got {t.shape[0]}"
        )
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"{name} must be finite; {name}[{i}]={t[i]}")
    dec = np.diff(t) < 0
    if dec.any():
        i = int(np.argmax(dec))
        raise ValueError(
            f"{name} must be non-decreasing; {name}[{i}]={t[i]} > {name}[{i + 1}]={t[i + 1]}"
        )
    if not t[degree] < t[n_basis]:
        raise ValueError(
            f"{name} give an empty domain: {name}[{degree}]={t[degree]} == "
            f"{name}[{n_basis}]={t[n_basis]}"
        )
    # multiplicities: interior <= degree, ends <= degree + 1
    _, start, counts = np.unique(t, return_index=True, return_counts=True)
    for s, c in zip(start, counts, strict=True):
        interior = t[degree] < t[s] < t[n_basis]
        limit = degree if interior else degree + 1
        if c > limit:
            kind = "an interior" if interior else "an end"
            raise ValueError(
                f"{name}: {kind} knot repeats {c} times (at most {limit} for degree {degree}); "
                f"{name}[{s}:{s + c}]={t[s]}"
            )
    t.setflags(write=False)
    return t


def _as_params(u: Any, name: str = "u") -> np.ndarray:
    """``u`` as a contiguous one-dimensional float array (no copy when it already is one)."""
    if isinstance(u, np.ndarray) and u.dtype == np.float64:
        a = u
    else:
        if np.iscomplexobj(u) or isinstance(u, complex):
            raise TypeError(f"{name} must be real numbers, got complex values: {u!r}")
        try:
            a = np.asarray(u, dtype=float)
        except (TypeError, ValueError) as exc:
            raise TypeError(
                f"{name} must be a number or an array of numbers, got {u!r}: {exc}"
            ) from None
    if a.ndim != 1:
        if a.ndim == 0:
            return a.reshape(1)
        raise ValueError(f"{name} must be a scalar or one-dimensional, got shape {a.shape}")
    if not a.flags.c_contiguous:
        a = np.ascontiguousarray(a)
    return a


def _raise_param(a: np.ndarray, i: int, lo: float, hi: float, name: str = "u") -> NoReturn:
    if not np.isfinite(a[i]):
        raise ValueError(f"{name} must be finite; {name}[{i}]={a[i]}")
    raise ValueError(f"{name} must lie in the domain [{lo}, {hi}]; {name}[{i}]={a[i]}")


def _params(u: Any, domain: tuple[float, float], name: str = "u") -> np.ndarray:
    """Parameters as a contiguous float array inside ``domain`` (see module docstring).

    The common case (a float64 array already inside the domain) costs one compiled pass and no
    copy; the caller's array is returned as is and must not be written to.
    """
    a = _as_params(u, name)
    lo, hi = domain
    code = K.check_params(a, lo, hi, _DOMAIN_RTOL * (hi - lo))
    if code == -1:
        return a
    if code == -2:
        return np.clip(a, lo, hi)
    _raise_param(a, code, lo, hi, name)


def design_matrix(knots: Any, degree: int, u: Any, derivative: int = 0) -> csr_array:
    """The B-spline design matrix (or its ``derivative``-th derivative) at ``u``.

    Parameters
    ----------
    knots : array_like, shape (n_basis + degree + 1,)
    degree : int
    u : array_like, shape (m,)
        Parameters inside the domain ``[knots[degree], knots[-degree-1]]``.
    derivative : int, optional
        Order of the derivative, ``0 <= derivative``; above ``degree`` the matrix is zero.

    Returns
    -------
    scipy.sparse.csr_array, shape (m, n_basis)
        Row ``i`` holds ``d^k N_j(u_i)`` for the ``degree + 1`` basis functions active at ``u_i``.
    """
    degree = _check_degree(degree)
    t = np.asarray(knots, dtype=float)
    n_basis = t.shape[0] - degree - 1
    t = validate_knots(t, n_basis, degree)
    derivative = _checks.integer("derivative", derivative, low=0)
    x = _params(u, (t[degree], t[n_basis]))
    spans, vals = K.basis_ders_batch(t, degree, x, int(derivative))
    return _csr(spans, vals[derivative], degree, n_basis)


def _csr(spans: np.ndarray, vals: np.ndarray, degree: int, n_basis: int) -> csr_array:
    m = spans.shape[0]
    cols = (spans[:, None] - degree + np.arange(degree + 1)).ravel()
    indptr = np.arange(0, m * (degree + 1) + 1, degree + 1)
    from scipy.sparse import csr_array  # imported on use: it costs ~0.2-1 s of `import knotlab`

    return csr_array((vals.ravel(), cols, indptr), shape=(m, n_basis))


# --------------------------------------------------------------------------------------------
# input checks shared by curves and surfaces
# --------------------------------------------------------------------------------------------
def _check_points(points: Any, ndim: int | None, name: str) -> np.ndarray:
    p = _real_array(points, name)
    if ndim is not None and p.ndim != ndim:
        raise ValueError(
            f"{name} must have {ndim} dimensions ({'(n, dim)' if ndim == 2 else '(nu, nv, dim)'}),"
            f" got shape {p.shape}"
        )
    if p.ndim == 0 or p.shape[-1] < 1:
        raise ValueError(f"{name} must have at least one coordinate, got shape {p.shape}")
    bad = ~np.isfinite(p)
    if bad.any():
        idx = np.unravel_index(int(np.argmax(bad)), p.shape)
        raise ValueError(f"{name} must be finite; {name}[{', '.join(map(str, idx))}]={p[idx]}")
    return p


def _check_weights(weights: Any, shape: tuple[int, ...], name: str = "weights") -> np.ndarray:
    if weights is None:
        return np.ones(shape)
    w = _real_array(weights, name)
    if w.shape != shape:
        raise ValueError(f"{name} must have shape {shape} (one per control point), got {w.shape}")
    bad = ~np.isfinite(w) | (w <= 0)
    if bad.any():
        idx = np.unravel_index(int(np.argmax(bad)), w.shape)
        raise ValueError(
            f"{name} must be finite and > 0; {name}[{', '.join(map(str, idx))}]={w[idx]}"
        )
    return w


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


# --------------------------------------------------------------------------------------------
# curves
# --------------------------------------------------------------------------------------------
class NurbsCurve:
    """An immutable NURBS curve.

    Parameters
    ----------
    control_points : array_like, shape (n, dim) or (n,)
        Control points; a 1-D array is a scalar function (``dim = 1``).
    weights : array_like, shape (n,), optional
        Positive weights; default all ones (a B-spline).
    knots : array_like, shape (n + degree + 1,), optional
        Non-decreasing knot vector; default :func:`default_knots`.
    degree : int, optional
        Polynomial degree, default 3.

    Attributes
    ----------
    meta : Mapping[str, Any]
        Read-only descriptive entries (``name``, ``layer``, ...), empty by default; kept by
        ``with_knots``/``insert_knot``/pickling, ignored by ``==`` (see :meth:`with_meta`).

    Notes
    -----
    The curve is ``C(u) = sum_i w_i N_i(u) P_i / sum_i w_i N_i(u)`` for ``u`` in ``domain``.
    Parameters outside the domain raise ``ValueError``.
    """

    __slots__ = ("_cpw", "_domain", "control_points", "degree", "knots", "meta", "weights")

    control_points: np.ndarray
    weights: np.ndarray
    knots: np.ndarray
    degree: int

    def __init__(
        self,
        control_points: Any,
        weights: Any = None,
        knots: Any = None,
        degree: int = 3,
    ) -> None:
        degree = _check_degree(degree)
        p = _check_points(control_points, None, "control_points")
        if p.ndim == 1:
            p = p[:, None]
        if p.ndim != 2:
            raise ValueError(f"control_points must have shape (n, dim) or (n,), got {p.shape}")
        n = p.shape[0]
        if n < degree + 1:
            raise ValueError(
                f"control_points: need at least degree+1={degree + 1} points for degree {degree}, "
                f"got {n}"
            )
        w = _check_weights(weights, (n,))
        t = default_knots(n, degree) if knots is None else validate_knots(knots, n, degree)
        self._set(p, w, t, degree)

    def _set(self, p: np.ndarray, w: np.ndarray, t: np.ndarray, degree: int) -> None:
        object.__setattr__(self, "control_points", _frozen(p))
        object.__setattr__(self, "weights", _frozen(w))
        object.__setattr__(self, "knots", _frozen(t))
        object.__setattr__(self, "degree", degree)
        object.__setattr__(self, "_cpw", _frozen(np.hstack([p * w[:, None], w[:, None]])))
        object.__setattr__(self, "_domain", (float(t[degree]), float(t[p.shape[0]])))
        object.__setattr__(self, "meta", _NO_META)

    def _keep_meta(self, meta: Mapping[str, Any]) -> NurbsCurve:
        object.__setattr__(self, "meta", meta)
        return self

    def with_meta(self, meta: Mapping[str, Any] | None = None, /, **entries: Any) -> NurbsCurve:
        """The same curve with ``meta`` updated by ``meta`` and ``entries``.

        ``c.with_meta(name="rail", layer="Curves")``; the data arrays are shared, not copied.
        """
        new = NurbsCurve._trusted(self.control_points, self.weights, self.knots, self.degree)
        return new._keep_meta(_merged_meta(self.meta, meta, entries))

    @classmethod
    def _trusted(cls, p: np.ndarray, w: np.ndarray, t: np.ndarray, degree: int) -> NurbsCurve:
        """Build without checks (inside optimisers, from already validated parts)."""
        c = object.__new__(cls)
        c._set(np.asarray(p, float), np.asarray(w, float), np.asarray(t, float), degree)
        return c

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"NurbsCurve is immutable; use with_knots() or a new curve ({name})")

    # ----- properties -----------------------------------------------------------------------
    @property
    def n_basis(self) -> int:
        """Number of control points / basis functions."""
        return self.control_points.shape[0]

    @property
    def dim(self) -> int:
        """Number of coordinates of a point."""
        return self.control_points.shape[1]

    @property
    def domain(self) -> tuple[float, float]:
        """``(knots[degree], knots[n_basis])``."""
        return self._domain

    @property
    def homogeneous(self) -> np.ndarray:
        """Homogeneous control points ``(w*P, w)``, shape ``(n, dim + 1)``."""
        return self._cpw

    @property
    def interior_knots(self) -> np.ndarray:
        """Knots strictly between the first and last ``degree + 1``: ``(n - degree - 1,)``."""
        return self.knots[self.degree + 1 : self.n_basis]

    @property
    def is_rational(self) -> bool:
        """Whether the weights differ (otherwise the curve is a plain B-spline)."""
        return bool(np.ptp(self.weights) > 0)

    # ----- evaluation -----------------------------------------------------------------------
    def evaluate(self, u: Any) -> np.ndarray:
        """Points at parameters ``u``.

        Parameters
        ----------
        u : float or array_like, shape (m,)

        Returns
        -------
        ndarray, shape (m, dim)
        """
        x = _as_params(u)
        lo, hi = self._domain
        out = np.empty((x.shape[0], self._cpw.shape[1] - 1))
        bad = K.curve_points_checked(self.knots, self.degree, self._cpw, x, lo, hi,
                                     _DOMAIN_RTOL * (hi - lo), out)
        if bad >= 0:
            _raise_param(x, bad, lo, hi)
        return out

    __call__ = evaluate

    def derivatives(self, u: Any, order: int = 2) -> np.ndarray:
        """Point and derivatives up to ``order`` at ``u``: shape ``(order + 1, m, dim)``."""
        order = _checks.integer("order", order, low=0)
        x = _params(u, self.domain)
        out = np.empty((int(order) + 1, x.shape[0], self.dim))
        K.curve_ders(self.knots, self.degree, self._cpw, x, int(order), out)
        return out

    def derivative(self, u: Any, order: int = 1) -> np.ndarray:
        """The ``order``-th derivative (rational quotient rule) at ``u``: shape ``(m, dim)``."""
        order = _checks.positive_integer("order", order)
        return self.derivatives(u, order)[order]

    def design_matrix(self, u: Any, derivative: int = 0) -> csr_array:
        """B-spline design matrix of this curve's knots at ``u`` (see :func:`design_matrix`)."""
        return design_matrix(self.knots, self.degree, u, derivative)

    # ----- new curves -----------------------------------------------------------------------
    def with_knots(self, knots: Any) -> NurbsCurve:
        """The same control points and weights on another (validated) knot vector."""
        t = validate_knots(knots, self.n_basis, self.degree)
        return NurbsCurve._trusted(self.control_points, self.weights, t,
                                   self.degree)._keep_meta(self.meta)

    def with_interior_knots(self, interior: Any) -> NurbsCurve:
        """The same curve data with the interior knots replaced (ends kept)."""
        x = np.asarray(interior, dtype=float)
        t = np.concatenate([self.knots[: self.degree + 1], x, self.knots[self.n_basis :]])
        return self.with_knots(t)

    def insert_knot(self, u: float, times: int = 1) -> NurbsCurve:
        """Insert the knot ``u`` ``times`` times (Boehm); the curve does not change.

        Raises
        ------
        ValueError
            If ``u`` is not strictly inside the domain or the multiplicity would exceed ``degree``.
        """
        lo, hi = self.domain
        u = float(u)
        if not lo < u < hi:
            raise ValueError(f"u must lie strictly inside the domain ({lo}, {hi}), got {u}")
        times = _checks.positive_integer("times", times)
        mult = int(np.sum(self.knots == u))
        if mult + times > self.degree:
            raise ValueError(
                f"inserting u={u} {times} times gives multiplicity {mult + times} > "
                f"degree {self.degree}"
            )
        t, q = self.knots, self._cpw
        p = self.degree
        for _ in range(times):
            # the span knots[k] <= u < knots[k + 1] (u is strictly inside the domain): a NumPy
            # search, not the compiled find_span, whose Python entry is one more compilation
            k = int(np.searchsorted(t, u, side="right")) - 1
            new = np.empty((q.shape[0] + 1, q.shape[1]))
            new[: k - p + 1] = q[: k - p + 1]
            new[k + 1 :] = q[k:]
            for i in range(k - p + 1, k + 1):
                a = (u - t[i]) / (t[i + p] - t[i])
                new[i] = a * q[i] + (1 - a) * q[i - 1]
            t = np.insert(t, k + 1, u)
            q = new
        w = q[:, -1]
        return NurbsCurve._trusted(q[:, :-1] / w[:, None], w, t, p)._keep_meta(self.meta)

    def __reduce__(self):
        # immutable: rebuild through the trusted constructor (pickle, Dask, process pools)
        return (_rebuild, (NurbsCurve, (np.array(self.control_points), np.array(self.weights),
                                        np.array(self.knots), self.degree), dict(self.meta)))

    # ----- conversions ----------------------------------------------------------------------
    def to_scipy(self):
        """``scipy.interpolate.BSpline`` of this (non-rational) curve.

        Raises
        ------
        ValueError
            If the curve is rational: SciPy's BSpline has no weights.
        """
        from scipy.interpolate import BSpline

        if self.is_rational:
            raise ValueError("to_scipy: the curve is rational (weights differ); BSpline has none")
        return BSpline(np.array(self.knots), np.array(self.control_points), self.degree)

    @classmethod
    def from_scipy(cls, spline) -> NurbsCurve:
        """A non-rational curve from a ``scipy.interpolate.BSpline``."""
        c = np.asarray(spline.c, dtype=float)
        return cls(c.reshape(c.shape[0], -1), knots=spline.t, degree=int(spline.k))

    def to_geomdl(self):
        """A ``geomdl.NURBS.Curve`` with the same data (geomdl imported here only)."""
        from geomdl import NURBS

        c = NURBS.Curve(normalize_kv=False)
        c.degree = self.degree
        c.ctrlpts = self.control_points.tolist()
        c.weights = self.weights.tolist()
        c.knotvector = self.knots.tolist()
        return c

    @classmethod
    def from_geomdl(cls, curve) -> NurbsCurve:
        """A curve from a ``geomdl`` B-spline or NURBS curve."""
        w = getattr(curve, "weights", None) or None
        return cls(np.asarray(curve.ctrlpts, float), weights=w, knots=curve.knotvector,
                   degree=int(curve.degree))

    def __repr__(self) -> str:
        return (
            f"NurbsCurve(n_basis={self.n_basis}, dim={self.dim}, degree={self.degree}, "
            f"knots={np.array2string(self.knots, precision=4, separator=', ')})"
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, NurbsCurve):
            return NotImplemented
        return (
            self.degree == other.degree
            and np.array_equal(self.knots, other.knots)
            and np.array_equal(self.weights, other.weights)
            and np.array_equal(self.control_points, other.control_points)
        )

    __hash__ = None  # type: ignore[assignment]


# --------------------------------------------------------------------------------------------
# surfaces
# --------------------------------------------------------------------------------------------
class NurbsSurface:
    """An immutable tensor-product NURBS surface (patch).

    Parameters
    ----------
    control_points : array_like, shape (nu, nv, dim)
    weights : array_like, shape (nu, nv), optional
        Positive weights; default ones.
    knots_u, knots_v : array_like, optional
        Knot vectors of lengths ``nu + degree_u + 1`` and ``nv + degree_v + 1``; default
        :func:`default_knots`.
    degree_u, degree_v : int, optional
        Degrees, default 3.

    Attributes
    ----------
    meta : Mapping[str, Any]
        Read-only descriptive entries, as :attr:`NurbsCurve.meta`.
    """

    __slots__ = ("_cpw", "control_points", "degree_u", "degree_v", "knots_u", "knots_v",
                 "meta", "weights")

    def __init__(
        self,
        control_points: Any,
        weights: Any = None,
        knots_u: Any = None,
        knots_v: Any = None,
        degree_u: int = 3,
        degree_v: int = 3,
    ) -> None:
        du = _check_degree(degree_u, "degree_u")
        dv = _check_degree(degree_v, "degree_v")
        p = _check_points(control_points, 3, "control_points")
        nu, nv = p.shape[:2]
        if nu < du + 1 or nv < dv + 1:
            raise ValueError(
                f"control_points: need at least (degree_u+1, degree_v+1)=({du + 1}, {dv + 1}) "
                f"points, got ({nu}, {nv})"
            )
        w = _check_weights(weights, (nu, nv))
        tu = default_knots(nu, du) if knots_u is None else validate_knots(knots_u, nu, du,
                                                                         "knots_u")
        tv = default_knots(nv, dv) if knots_v is None else validate_knots(knots_v, nv, dv,
                                                                         "knots_v")
        self._set(p, w, tu, tv, du, dv)

    def _set(self, p, w, tu, tv, du, dv) -> None:
        for name, val in (("control_points", _frozen(p)), ("weights", _frozen(w)),
                          ("knots_u", _frozen(tu)), ("knots_v", _frozen(tv)),
                          ("degree_u", du), ("degree_v", dv),
                          ("_cpw", _frozen(np.concatenate([p * w[..., None], w[..., None]],
                                                          axis=2))), ("meta", _NO_META)):
            object.__setattr__(self, name, val)

    def _keep_meta(self, meta: Mapping[str, Any]) -> NurbsSurface:
        object.__setattr__(self, "meta", meta)
        return self

    def with_meta(self, meta: Mapping[str, Any] | None = None, /,
                  **entries: Any) -> NurbsSurface:
        """The same surface with ``meta`` updated (see :meth:`NurbsCurve.with_meta`)."""
        new = NurbsSurface._trusted(self.control_points, self.weights, self.knots_u,
                                    self.knots_v, self.degree_u, self.degree_v)
        return new._keep_meta(_merged_meta(self.meta, meta, entries))

    @classmethod
    def _trusted(cls, p, w, tu, tv, du, dv) -> NurbsSurface:
        s = object.__new__(cls)
        s._set(np.asarray(p, float), np.asarray(w, float), np.asarray(tu, float),
               np.asarray(tv, float), du, dv)
        return s

    def __reduce__(self):
        return (_rebuild, (NurbsSurface, (np.array(self.control_points),
                                          np.array(self.weights), np.array(self.knots_u),
                                          np.array(self.knots_v), self.degree_u,
                                          self.degree_v), dict(self.meta)))

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"NurbsSurface is immutable; use with_knots() ({name})")

    @property
    def shape(self) -> tuple[int, int]:
        """``(nu, nv)``, the control net's size."""
        return self.control_points.shape[0], self.control_points.shape[1]

    @property
    def dim(self) -> int:
        return self.control_points.shape[2]

    @property
    def domain(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((u0, u1), (v0, v1))``."""
        nu, nv = self.shape
        return ((float(self.knots_u[self.degree_u]), float(self.knots_u[nu])),
                (float(self.knots_v[self.degree_v]), float(self.knots_v[nv])))

    @property
    def homogeneous(self) -> np.ndarray:
        """Homogeneous control net ``(w*P, w)``, shape ``(nu, nv, dim + 1)``."""
        return self._cpw

    @property
    def interior_knots(self) -> tuple[np.ndarray, np.ndarray]:
        nu, nv = self.shape
        return self.knots_u[self.degree_u + 1 : nu], self.knots_v[self.degree_v + 1 : nv]

    def evaluate(self, u: Any, v: Any) -> np.ndarray:
        """Points on the grid ``u x v``: shape ``(len(u), len(v), dim)``."""
        (du, dv) = self.domain
        x = _params(u, du, "u")
        y = _params(v, dv, "v")
        out = np.empty((x.shape[0], y.shape[0], self.dim))
        K.surface_points(self.knots_u, self.degree_u, self.knots_v, self.degree_v, self._cpw,
                         x, y, out)
        return out

    def derivatives(self, u: Any, v: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(S, dS/du, dS/dv)`` on the grid ``u x v``, each ``(len(u), len(v), dim)``."""
        (du, dv) = self.domain
        x = _params(u, du, "u")
        y = _params(v, dv, "v")
        out = np.empty((3, x.shape[0], y.shape[0], self.dim))
        K.surface_ders1(self.knots_u, self.degree_u, self.knots_v, self.degree_v, self._cpw,
                        x, y, out)
        return out[0], out[1], out[2]

    def normals(self, u: Any, v: Any) -> np.ndarray:
        """Unit normals ``Su x Sv / |Su x Sv|`` on the grid (3-D surfaces); 0 where degenerate."""
        if self.dim != 3:
            raise ValueError(f"normals need a 3-D surface, this one has dim={self.dim}")
        _, su, sv = self.derivatives(u, v)
        n = np.cross(su, sv)
        norm = np.linalg.norm(n, axis=-1, keepdims=True)
        return np.divide(n, norm, out=np.zeros_like(n), where=norm > 0)

    def with_knots(self, knots_u: Any = None, knots_v: Any = None) -> NurbsSurface:
        """Same net and weights on other knot vectors (``None`` keeps one)."""
        nu, nv = self.shape
        tu = self.knots_u if knots_u is None else validate_knots(knots_u, nu, self.degree_u,
                                                                "knots_u")
        tv = self.knots_v if knots_v is None else validate_knots(knots_v, nv, self.degree_v,
                                                                "knots_v")
        return NurbsSurface._trusted(self.control_points, self.weights, tu, tv,
                                     self.degree_u, self.degree_v)._keep_meta(self.meta)

    def to_geomdl(self):
        """A ``geomdl.NURBS.Surface`` with the same data."""
        from geomdl import NURBS

        nu, nv = self.shape
        s = NURBS.Surface(normalize_kv=False)
        s.degree_u, s.degree_v = self.degree_u, self.degree_v
        s.ctrlpts_size_u, s.ctrlpts_size_v = nu, nv
        s.ctrlpts = self.control_points.reshape(nu * nv, self.dim).tolist()
        s.weights = self.weights.reshape(-1).tolist()
        s.knotvector_u = self.knots_u.tolist()
        s.knotvector_v = self.knots_v.tolist()
        return s

    @classmethod
    def from_geomdl(cls, surface) -> NurbsSurface:
        """A surface from a ``geomdl`` B-spline or NURBS surface (v varies fastest)."""
        nu, nv = int(surface.ctrlpts_size_u), int(surface.ctrlpts_size_v)
        p = np.asarray(surface.ctrlpts, float).reshape(nu, nv, -1)
        w = getattr(surface, "weights", None)
        w = None if not w else np.asarray(w, float).reshape(nu, nv)
        return cls(p, w, surface.knotvector_u, surface.knotvector_v, int(surface.degree_u),
                   int(surface.degree_v))

    def __repr__(self) -> str:
        nu, nv = self.shape
        return (f"NurbsSurface(shape=({nu}, {nv}), dim={self.dim}, "
                f"degree=({self.degree_u}, {self.degree_v}))")

    def __eq__(self, other: object) -> bool:
        """The same surface: degrees, knots, weights and control points (``meta`` aside)."""
        if not isinstance(other, NurbsSurface):
            return NotImplemented
        return (
            (self.degree_u, self.degree_v) == (other.degree_u, other.degree_v)
            and np.array_equal(self.knots_u, other.knots_u)
            and np.array_equal(self.knots_v, other.knots_v)
            and np.array_equal(self.weights, other.weights)
            and np.array_equal(self.control_points, other.control_points)
        )

    __hash__ = None  # type: ignore[assignment]
