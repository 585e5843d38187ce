"""Compiled hot loops (numba): the one basis evaluator and the curve/surface kernels built on it.

Private. Everything here is the *trusted* path: inputs are assumed validated (float64,
C-contiguous, knots non-decreasing, parameters inside the domain). The public, checked entry
points live in :mod:`knotlab.geometry.nurbs`.

Conventions
-----------
* ``knots`` has ``n_basis + degree + 1`` entries; the domain is
  ``[knots[degree], knots[n_basis]]``.
* Homogeneous control points ``cpw`` have shape ``(n_basis, dim + 1)``: ``(w*P, w)``.
* The right end of the domain belongs to the last non-empty span, so it evaluates to the last
  control point of a clamped curve.
* Basis functions follow de Boor's triangular scheme (The NURBS Book, A2.2/A2.3). Evaluated on a
  non-empty span, none of its denominators vanish, which is the 0/0 := 0 convention of Cox-de Boor.
* Speed: :func:`find_span` is a fixed-trip bisection; cubic :func:`curve_points` (the default
  degree) is unrolled and uses per-span reciprocal knot differences, so a point costs one
  division; :func:`basis_ders_work` takes caller-owned scratch so loops do not allocate;
  surfaces contract the net along ``v`` first. :func:`curve_points_checked` fuses the public
  parameter check into the evaluation (one dispatch from Python).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "alloc_ders_work",
    "basis_ders",
    "basis_ders_batch",
    "basis_ders_work",
    "basis_funs",
    "check_params",
    "curve_ders",
    "curve_points",
    "curve_points_checked",
    "find_span",
    "surface_ders1",
    "surface_points",
]


@njit(cache=True, nogil=True, no_cfunc_wrapper=True)
def find_span(knots, degree, u):
    """Index ``i`` of the non-empty span ``knots[i] <= u < knots[i+1]`` (right end included).

    A fixed-length bisection over ``knots[degree:n_basis]`` (its trip count depends on the
    number of spans only, so it is branch-predictable on unsorted input); parameters below the
    domain take its first span, the right end of the domain the last non-empty span.
    """
    n_basis = knots.shape[0] - degree - 1
    if u < knots[degree]:
        u = knots[degree]
    lo = degree
    n = n_basis - degree
    while n > 1:
        half = n >> 1
        mid = lo + half
        if knots[mid] <= u:
            lo = mid
        n -= half
    # only at the right end (or on repeated end knots) can ``lo`` land on an empty span
    while lo > degree and knots[lo] >= knots[lo + 1]:
        lo -= 1
    return lo


@njit(cache=True, nogil=True)
def check_params(u, lo, hi, tol):
    """One pass over ``u``: ``-1`` if all lie in ``[lo, hi]``, ``-2`` if some lie within ``tol``
    outside (to be clipped), else the index of the first non-finite or out-of-domain value."""
    code = -1
    for i in range(u.shape[0]):
        x = u[i]
        if x >= lo and x <= hi:
            continue
        if x >= lo - tol and x <= hi + tol:
            code = -2
        else:
            return i  # NaN fails every comparison and lands here
    return code


@njit(cache=True, nogil=True, no_cfunc_wrapper=True)
def basis_funs(knots, degree, span, u, out, work):
    """The ``degree + 1`` non-zero basis values at ``u`` on ``span`` into ``out``.

    ``work`` is scratch space of shape ``(2, degree + 1)`` (no allocation in hot loops).
    """
    left = work[0]
    right = work[1]
    out[0] = 1.0
    for j in range(1, degree + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = 0.0
        for r in range(j):
            temp = out[r] / (right[r + 1] + left[j - r])
            out[r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        out[j] = saved


@njit(cache=True, nogil=True)
def basis_ders_work(knots, degree, span, u, nder, out, ndu, a, left, right):
    """:func:`basis_ders` with caller-owned scratch (no allocation; for hot loops).

    ``ndu`` ``(degree + 1, degree + 1)``, ``a`` ``(2, degree + 1)``, ``left`` and ``right``
    ``(degree + 1,)``; see :func:`alloc_ders_work`.
    """
    p = degree
    ndu[0, 0] = 1.0
    for j in range(1, p + 1):
        left[j] = u - knots[span + 1 - j]
        right[j] = knots[span + j] - u
        saved = 0.0
        for r in range(j):
            # the lower triangle keeps reciprocal knot differences: one division each
            ndu[j, r] = 1.0 / (right[r + 1] + left[j - r])
            temp = ndu[r, j - 1] * ndu[j, r]
            ndu[r, j] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        ndu[j, j] = saved
    for j in range(p + 1):
        out[0, j] = ndu[j, p]
    for k in range(1, nder + 1):
        for j in range(p + 1):
            out[k, j] = 0.0
    if nder == 0:
        return
    for r in range(p + 1):
        s1 = 0
        s2 = 1
        a[0, 0] = 1.0
        for k in range(1, min(nder, p) + 1):
            d = 0.0
            rk = r - k
            pk = p - k
            if r >= k:
                a[s2, 0] = a[s1, 0] * ndu[pk + 1, rk]
                d = a[s2, 0] * ndu[rk, pk]
            j1 = 1 if rk >= -1 else -rk
            j2 = k - 1 if r - 1 <= pk else p - r
            for j in range(j1, j2 + 1):
                a[s2, j] = (a[s1, j] - a[s1, j - 1]) * ndu[pk + 1, rk + j]
                d += a[s2, j] * ndu[rk + j, pk]
            if r <= pk:
                a[s2, k] = -a[s1, k - 1] * ndu[pk + 1, r]
                d += a[s2, k] * ndu[r, pk]
            out[k, r] = d
            s1, s2 = s2, s1
    r = p
    for k in range(1, min(nder, p) + 1):
        for j in range(p + 1):
            out[k, j] *= r
        r *= p - k


@njit(cache=True, nogil=True)
def basis_ders(knots, degree, span, u, nder, out):
    """Basis values and derivatives up to ``nder`` at ``u``.

    ``out[k, j]`` = d^k N_{span-degree+j}(u), shape ``(nder + 1, degree + 1)``.
    Allocates its scratch; loops should call :func:`basis_ders_work`.
    """
    ndu, a, left, right = alloc_ders_work(degree)
    basis_ders_work(knots, degree, span, u, nder, out, ndu, a, left, right)


@njit(cache=True, nogil=True)
def alloc_ders_work(degree):
    """Scratch ``(ndu, a, left, right)`` for :func:`basis_ders_work`."""
    p = degree
    return np.empty((p + 1, p + 1)), np.empty((2, p + 1)), np.empty(p + 1), np.empty(p + 1)


@njit(cache=True, nogil=True)
def basis_ders_batch(knots, degree, u, nder):
    """Spans ``(m,)`` and basis derivatives ``(nder + 1, m, degree + 1)`` at every ``u``."""
    m = u.shape[0]
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((nder + 1, m, degree + 1))
    buf = np.empty((nder + 1, degree + 1))
    ndu, a, left, right = alloc_ders_work(degree)
    for i in range(m):
        s = find_span(knots, degree, u[i])
        spans[i] = s
        basis_ders_work(knots, degree, s, u[i], nder, buf, ndu, a, left, right)
        for k in range(nder + 1):
            for j in range(degree + 1):
                vals[k, i, j] = buf[k, j]
    return spans, vals


@njit(cache=True, nogil=True)
def _cubic_inverses(knots):
    """Per span ``s`` the six reciprocal knot differences of the cubic triangular scheme,
    ``(n_basis, 6)`` (rows of empty spans stay zero). Evaluation then needs no division but
    the final one by the weight."""
    n_basis = knots.shape[0] - 4
    inv = np.zeros((n_basis, 6))
    for s in range(3, n_basis):
        if knots[s + 1] > knots[s]:
            inv[s, 0] = 1.0 / (knots[s + 1] - knots[s])
            inv[s, 1] = 1.0 / (knots[s + 1] - knots[s - 1])
            inv[s, 2] = 1.0 / (knots[s + 2] - knots[s])
            inv[s, 3] = 1.0 / (knots[s + 1] - knots[s - 2])
            inv[s, 4] = 1.0 / (knots[s + 2] - knots[s - 1])
            inv[s, 5] = 1.0 / (knots[s + 3] - knots[s])
    return inv


@njit(cache=True, nogil=True, inline="always")
def _basis3(knots, inv, s, x):
    """The four cubic basis values on span ``s`` at ``x``: :func:`basis_funs` for degree 3
    unrolled into scalars, with the denominators taken from :func:`_cubic_inverses`."""
    l1 = x - knots[s]
    l2 = x - knots[s - 1]
    l3 = x - knots[s - 2]
    r1 = knots[s + 1] - x
    r2 = knots[s + 2] - x
    r3 = knots[s + 3] - x
    t = inv[s, 0]
    n0 = r1 * t
    n1 = l1 * t
    t = n0 * inv[s, 1]
    m0 = r1 * t
    sv = l2 * t
    t = n1 * inv[s, 2]
    m1 = sv + r2 * t
    m2 = l1 * t
    t = m0 * inv[s, 3]
    b0 = r1 * t
    sv = l3 * t
    t = m1 * inv[s, 4]
    b1 = sv + r2 * t
    sv = l2 * t
    t = m2 * inv[s, 5]
    b2 = sv + r3 * t
    b3 = l1 * t
    return b0, b1, b2, b3


@njit(cache=True, nogil=True, inline="always")
def _curve_points(knots, degree, cpw, u, out, check, lo, hi, tol):
    """Shared body of :func:`curve_points` and :func:`curve_points_checked`."""
    dimw = cpw.shape[1]
    dim = dimw - 1
    acc = np.empty(dimw)
    if degree == 3:  # the default degree: unrolled basis in registers, no division
        rec = _cubic_inverses(knots)
        for i in range(u.shape[0]):
            x = u[i]
            if check and not (x >= lo and x <= hi):
                if x >= lo - tol and x <= hi + tol:
                    x = lo if lo > x else x  # no min()/max(): compiled per calling context
                    x = hi if hi < x else x
                else:
                    return i
            s = find_span(knots, degree, x)  # (degree == 3; a literal 3 compiles it again)
            b0, b1, b2, b3 = _basis3(knots, rec, s, x)
            r = s - 3
            for c in range(dimw):
                acc[c] = (b0 * cpw[r, c] + b1 * cpw[r + 1, c] + b2 * cpw[r + 2, c]
                          + b3 * cpw[r + 3, c])
            iw = 1.0 / acc[dim]
            for c in range(dim):
                out[i, c] = acc[c] * iw
        return -1
    nb = np.empty(degree + 1)
    work = np.empty((2, degree + 1))
    for i in range(u.shape[0]):
        x = u[i]
        if check and not (x >= lo and x <= hi):
            if x >= lo - tol and x <= hi + tol:
                x = lo if lo > x else x
                x = hi if hi < x else x
            else:
                return i
        s = find_span(knots, degree, x)
        basis_funs(knots, degree, s, x, nb, work)
        for c in range(dimw):
            acc[c] = 0.0
        for j in range(degree + 1):
            b = nb[j]
            row = s - degree + j
            for c in range(dimw):
                acc[c] += b * cpw[row, c]
        iw = 1.0 / acc[dim]
        for c in range(dim):
            out[i, c] = acc[c] * iw
    return -1


@njit(cache=True, nogil=True)
def curve_points(knots, degree, cpw, u, out):
    """Points of the rational curve at ``u`` into ``out`` ``(m, dim)``; ``cpw`` homogeneous."""
    _curve_points(knots, degree, cpw, u, out, False, 0.0, 0.0, 0.0)


@njit(cache=True, nogil=True)
def curve_points_checked(knots, degree, cpw, u, lo, hi, tol, out):
    """:func:`curve_points` with the parameter check of :func:`check_params` fused in.

    Values within ``tol`` outside ``[lo, hi]`` are evaluated at that end. Returns ``-1``, or
    the index of the first non-finite or out-of-domain parameter (``out`` is then incomplete).
    """
    return _curve_points(knots, degree, cpw, u, out, True, lo, hi, tol)


@njit(cache=True, nogil=True)
def _binom(n, k):
    r = 1.0
    for i in range(1, k + 1):
        r = r * (n - k + i) / i
    return r


@njit(cache=True, nogil=True)
def curve_ders(knots, degree, cpw, u, nder, out):
    """Rational curve and its derivatives up to ``nder`` into ``out`` ``(nder + 1, m, dim)``.

    Homogeneous derivatives ``A^(k), w^(k)`` first, then the quotient rule
    ``C^(k) = (A^(k) - sum_{i=1..k} binom(k, i) w^(i) C^(k-i)) / w``.
    """
    dimw = cpw.shape[1]
    dim = dimw - 1
    ders = np.empty((nder + 1, degree + 1))
    hom = np.empty((nder + 1, dimw))
    ndu, a, left, right = alloc_ders_work(degree)
    for i in range(u.shape[0]):
        s = find_span(knots, degree, u[i])
        basis_ders_work(knots, degree, s, u[i], nder, ders, ndu, a, left, right)
        for k in range(nder + 1):
            for c in range(dimw):
                acc = 0.0
                for j in range(degree + 1):
                    acc += ders[k, j] * cpw[s - degree + j, c]
                hom[k, c] = acc
        w0 = hom[0, dim]
        for k in range(nder + 1):
            for c in range(dim):
                v = hom[k, c]
                for r in range(1, k + 1):
                    v -= _binom(k, r) * hom[r, dim] * out[k - r, i, c]
                out[k, i, c] = v / w0


@njit(cache=True, nogil=True)
def _contract_v(cpw, sv, bv, degree_v, k, row0, q):
    """``q[r, c, b] = sum_j d^k N_j(v_b) cpw[row0 + r, sv[b] - degree_v + j, c]``: the net
    contracted along ``v`` for the rows ``row0 <= row < row0 + len(q)``, into ``q``
    ``(rows, dim + 1, len(v))`` (``v`` last, so the ``u`` contraction runs over contiguous
    memory)."""
    dimw = cpw.shape[2]
    mv = sv.shape[0]
    q[:] = 0.0
    for r in range(q.shape[0]):
        for b in range(mv):
            rv = sv[b] - degree_v
            for j in range(degree_v + 1):
                nj = bv[k, b, j]
                for c in range(dimw):
                    q[r, c, b] += nj * cpw[row0 + r, rv + j, c]


@njit(cache=True, nogil=True)
def _rows(su, degree_u):
    lo = su[0]
    hi = su[0]
    for a in range(su.shape[0]):
        lo = min(lo, su[a])
        hi = max(hi, su[a])
    return lo - degree_u, hi + 1


@njit(cache=True, nogil=True)
def _grid_setup(knots_u, degree_u, knots_v, degree_v, cpw, u, v, nder):
    """The basis along ``u`` and the net contracted along ``v``, derivatives up to ``nder``.

    Returns ``(su, bu, row0, q)``: the spans ``(len(u),)`` and basis derivatives
    ``(nder + 1, len(u), degree_u + 1)`` along ``u``, the first control row the grid touches,
    and ``q`` ``(nder + 1, rows, dim + 1, len(v))``, ``q[k]`` contracted with the ``k``-th
    derivatives along ``v`` (:func:`_contract_v`). ``u`` and ``v`` are not empty.
    """
    su, bu = basis_ders_batch(knots_u, degree_u, u, nder)
    sv, bv = basis_ders_batch(knots_v, degree_v, v, nder)
    row0, row1 = _rows(su, degree_u)
    q = np.empty((nder + 1, row1 - row0, cpw.shape[2], v.shape[0]))
    for k in range(nder + 1):
        _contract_v(cpw, sv, bv, degree_v, k, row0, q[k])
    return su, bu, row0, q


@njit(cache=True, nogil=True)
def surface_points(knots_u, degree_u, knots_v, degree_v, cpw, u, v, out):
    """Points of the rational tensor-product surface on the grid ``u x v`` into ``out``.

    ``cpw`` has shape ``(nu, nv, dim + 1)``; ``out`` ``(len(u), len(v), dim)``. The net is
    contracted along ``v`` first, then along ``u`` (``Bu @ (Pw @ Bv^T)``).
    """
    dimw = cpw.shape[2]
    dim = dimw - 1
    mu = u.shape[0]
    mv = v.shape[0]
    if mu == 0 or mv == 0:
        return
    su, bu, row0, qs = _grid_setup(knots_u, degree_u, knots_v, degree_v, cpw, u, v, 0)
    q = qs[0]
    acc = np.empty((dimw, mv))
    for a in range(mu):
        ru = su[a] - degree_u - row0
        acc[:] = 0.0
        for i in range(degree_u + 1):
            ni = bu[0, a, i]
            for c in range(dimw):
                for b in range(mv):
                    acc[c, b] += ni * q[ru + i, c, b]
        for b in range(mv):
            inv = 1.0 / acc[dim, b]
            for c in range(dim):
                out[a, b, c] = acc[c, b] * inv


@njit(cache=True, nogil=True)
def surface_ders1(knots_u, degree_u, knots_v, degree_v, cpw, u, v, out):
    """Surface point and first partials on the grid into ``out`` ``(3, len(u), len(v), dim)``.

    ``out[0]`` = S, ``out[1]`` = dS/du, ``out[2]`` = dS/dv (rational quotient rule).
    """
    dimw = cpw.shape[2]
    dim = dimw - 1
    mu = u.shape[0]
    mv = v.shape[0]
    if mu == 0 or mv == 0:
        return
    su, bu, row0, qs = _grid_setup(knots_u, degree_u, knots_v, degree_v, cpw, u, v, 1)
    q0 = qs[0]
    q1 = qs[1]
    h = np.empty((3, dimw, mv))
    for a in range(mu):
        ru = su[a] - degree_u - row0
        h[:] = 0.0
        for i in range(degree_u + 1):
            n0 = bu[0, a, i]
            n1 = bu[1, a, i]
            for c in range(dimw):
                for b in range(mv):
                    p0 = q0[ru + i, c, b]
                    h[0, c, b] += n0 * p0
                    h[1, c, b] += n1 * p0
                    h[2, c, b] += n0 * q1[ru + i, c, b]
        for b in range(mv):
            w = h[0, dim, b]
            for c in range(dim):
                sc = h[0, c, b] / w
                out[0, a, b, c] = sc
                out[1, a, b, c] = (h[1, c, b] - h[1, dim, b] * sc) / w
                out[2, a, b, c] = (h[2, c, b] - h[2, dim, b] * sc) / w
