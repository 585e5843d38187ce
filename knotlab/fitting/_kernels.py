"""Compiled kernels of the curve fit (numba): fixed-knot solves, knot Jacobians, the LM pumps.

Private, trusted path (inputs validated by :mod:`knotlab.fitting.curve`): parameters ``u``
sorted and inside the domain, knots non-decreasing, arrays float64 and C-contiguous. Basis
values come from the one basis evaluator, :func:`knotlab.geometry._kernels.basis_funs`; the
Levenberg-Marquardt steps from the one engine, :mod:`knotlab.fitting._lm`, driven by the three
pumps at the end (:func:`run_knots`, :func:`run_polish`, :func:`run_joint`).

B-spline or NURBS
-----------------
``z`` is ``None`` for a B-spline and Elsässer's per-point blocks for a NURBS. Numba prunes the
branch on ``z is None`` at compile time, so a B-spline fit compiles no NURBS code (and the other
way round); every kernel here takes floats and ints of one type only (no literal or duplicate
specialisations). ``error_model="numpy"``: a division by zero gives inf/NaN, which the engine
treats as a rejected step, never an exception.

Unknowns
--------
Per basis function ``j`` there are ``q`` unknowns, stored at ``y[j*q : (j+1)*q]``:

* B-spline: ``q = dim``, the control point; normal equations ``G c = N^T M`` with the Gram
  matrix ``G`` of the basis (shared by the coordinates);
* NURBS: ``q = dim + 1``, the homogeneous control point ``(w*P, w)``; Elsässer's system (eq.
  6-12) ``sum_i sum_ab N_a(u_i) N_b(u_i) Z_i`` (block ``(a, b)``) with
  ``Z_i = I - c_i (M_i, 1)(M_i, 1)^T``, ``c_i = 1/(1 + |M_i|^2)``, plus ``lambda`` times the
  Gram matrix on the weight entries; right-hand side ``lambda sum_i N_a(u_i)`` on the weights.

Matrices are symmetric banded, stored lower: ``band[r, k] = M[r, r - k]``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from ..geometry._kernels import basis_funs, find_span
from . import _lm as L

_RIDGE = 1e-13


# --------------------------------------------------------------------------------------------
# basis and banded linear algebra
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def basis_rows(knots, degree, u, spans, vals):
    """Spans ``(m,)`` and the ``degree + 1`` non-zero basis values ``(m, degree + 1)`` at ``u``."""
    work = np.empty((2, degree + 1))
    for i in range(u.shape[0]):
        s = find_span(knots, degree, u[i])
        spans[i] = s
        basis_funs(knots, degree, s, u[i], vals[i], work)


@njit(cache=True, nogil=True, error_model="numpy")
def _first_at_least(u, v):
    """The first index ``i`` with ``u[i] >= v`` (``u`` sorted)."""
    lo, hi = 0, u.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if u[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True, error_model="numpy")
def _first_above(u, v):
    """The first index ``i`` with ``u[i] > v`` (``u`` sorted)."""
    lo, hi = 0, u.shape[0]
    while lo < hi:
        mid = (lo + hi) >> 1
        if u[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True, nogil=True, error_model="numpy")
def band_chol(band, low):
    """Lower banded Cholesky factor of an SPD band matrix into ``low``; ``False`` if it fails.

    A singular matrix (e.g. a basis function with no data in its support) gets a ridge of
    ``1e-13``, then ``1e-9``, then ``1e-5`` times the largest diagonal entry.
    """
    n, w = band.shape
    bw = w - 1
    big = 0.0
    for i in range(n):
        big = max(big, abs(band[i, 0]))
    if not (big > 0.0 and big < np.inf):
        return False
    for attempt in range(3):
        ridge = _RIDGE * big * (1e4 ** attempt)
        ok = True
        for i in range(n):
            k0 = min(bw, i)
            for k in range(k0, 0, -1):
                j = i - k
                s = band[i, k]
                for ll in range(i - k0, j):
                    s -= low[i, i - ll] * low[j, j - ll]
                low[i, k] = s / low[j, 0]
            s = band[i, 0] + ridge
            for ll in range(i - k0, i):
                s -= low[i, i - ll] ** 2
            if not s > ridge * 1e-3:  # also catches NaN
                ok = False
                break
            low[i, 0] = np.sqrt(s)
        if ok:
            return True
    return False


@njit(cache=True, nogil=True, error_model="numpy")
def band_subst(low, rhs, out):
    """Solve ``L L^T x = rhs`` for one vector ``rhs`` ``(n,)`` into ``out`` ``(n,)``."""
    n, w = low.shape
    bw = w - 1
    for i in range(n):
        s = rhs[i]
        for ll in range(max(0, i - bw), i):
            s -= low[i, i - ll] * out[ll]
        out[i] = s / low[i, 0]
    for i in range(n - 1, -1, -1):
        s = out[i]
        for ll in range(i + 1, min(n, i + bw + 1)):
            s -= low[ll, ll - i] * out[ll]
        out[i] = s / low[i, 0]


@njit(cache=True, nogil=True, error_model="numpy")
def _gram_solve(g, r, out):
    """``G c = r`` for each coordinate (columns of ``r`` ``(n, dim)``) into ``out`` (n*dim,)."""
    n, dim = r.shape
    low = np.empty_like(g)
    if not band_chol(g, low):
        return False
    col = np.empty(n)
    res = np.empty(n)
    for c in range(dim):
        for a in range(n):
            col[a] = r[a, c]
        band_subst(low, col, res)
        for a in range(n):
            out[a * dim + c] = res[a]
    return True


# --------------------------------------------------------------------------------------------
# B-spline: the Gram matrix G (n, degree + 1), shared by the coordinates
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def _gram_point(g, r, s, nv, degree, y_data, i, sign):
    """Add (``sign=1``) or remove (``-1``) point ``i`` with basis ``nv`` on span ``s``."""
    p = degree
    dim = y_data.shape[1]
    for a in range(p + 1):
        ja = s - p + a
        na = nv[a] * sign
        for c in range(dim):
            r[ja, c] += na * y_data[i, c]
        for b in range(a + 1):
            g[ja, a - b] += na * nv[b]


@njit(cache=True, nogil=True, error_model="numpy")
def _bspline(knots, degree, u, y_data, spans, vals, y, res):
    """Basis, Gram solve and residuals of a B-spline on ``knots``; ``False`` if it failed."""
    p = degree
    m, dim = y_data.shape
    n = knots.shape[0] - p - 1
    basis_rows(knots, p, u, spans, vals)
    g = np.zeros((n, p + 1))
    r = np.zeros((n, dim))
    for i in range(m):
        _gram_point(g, r, spans[i], vals[i], p, y_data, i, 1.0)
    if not _gram_solve(g, r, y):
        return False
    for i in range(m):
        s0 = spans[i] - p
        for cc in range(dim):
            acc = 0.0
            for a in range(p + 1):
                acc += vals[i, a] * y[(s0 + a) * dim + cc]
            res[i, cc] = acc - y_data[i, cc]
    return True


@njit(cache=True, nogil=True, error_model="numpy")
def _fd_step(knots, j, h):
    """Forward-difference step of knot ``j``: ``h``, or ``-h`` where the next knot is closer
    than ``h``; ``0`` if neither keeps the knots ordered."""
    if knots[j] + h > knots[j + 1]:
        h = -h
    if knots[j] + h < knots[j - 1]:
        return 0.0
    return h


@njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_bspline(knots, degree, u, y_data, h, spans, vals, y, res):
    """Forward-difference knot Jacobian products of a B-spline, through ``J = N Delta + E``.

    Moving interior knot ``k`` by ``h_k`` changes the coefficients by ``h_k Delta_k`` (a band
    solve with the Gram matrix updated on the knot's support window) and the basis only inside
    the window, where ``E_ik = (N'_i - N_i) c_k / h_k``. Hence
    ``JtJ = Delta^T G Delta + Delta^T F + F^T Delta + E^T E`` with ``F = N^T E``; only window
    entries are visited. ``spans, vals, y, res`` are the base state. Returns
    ``(JtJ (K, K), Jtr (K,), colsum (K,), n_solves)``; a column whose solve failed is zero.
    """
    p = degree
    m, dim = y_data.shape
    n = knots.shape[0] - p - 1
    nk = n - p - 1
    g = np.zeros((n, p + 1))
    rr = np.zeros((n, dim))
    ntr = np.zeros((n, dim))  # N^T r
    nt1 = np.zeros(n)  # N^T 1
    for i in range(m):
        _gram_point(g, rr, spans[i], vals[i], p, y_data, i, 1.0)
        s0 = spans[i] - p
        for a in range(p + 1):
            nt1[s0 + a] += vals[i, a]
            for c in range(dim):
                ntr[s0 + a, c] += vals[i, a] * res[i, c]
    lo = np.zeros(nk, dtype=np.int64)
    hi = np.zeros(nk, dtype=np.int64)
    for k in range(nk):
        j = p + 1 + k
        lo[k] = _first_at_least(u, min(knots[j - p - 1], knots[j]))
        hi[k] = _first_above(u, knots[j + p + 1])
    off = np.zeros(nk + 1, dtype=np.int64)
    for k in range(nk):
        off[k + 1] = off[k] + hi[k] - lo[k]
    e_val = np.zeros((off[nk], dim))
    delta = np.zeros((nk, n, dim))
    fmat = np.zeros((nk, n, dim))  # F_k = N^T E_k
    ok = np.zeros(nk, dtype=np.bool_)
    wmax = 1
    for k in range(nk):
        wmax = max(wmax, hi[k] - lo[k])
    wsp = np.empty(wmax, dtype=np.int64)
    wv = np.empty((wmax, p + 1))
    work = np.empty((2, p + 1))
    ck = np.empty(n * dim)
    jtr = np.zeros(nk)
    colsum = np.zeros(nk)
    kn = knots.copy()
    n_solves = 0
    for k in range(nk):
        j = p + 1 + k
        hk = _fd_step(knots, j, h)
        if hk == 0.0:
            continue
        kn[j] = knots[j] + hk
        g2 = g.copy()
        r2 = rr.copy()
        for ii in range(lo[k], hi[k]):
            w = ii - lo[k]
            _gram_point(g2, r2, spans[ii], vals[ii], p, y_data, ii, -1.0)
            s = find_span(kn, p, u[ii])
            wsp[w] = s
            basis_funs(kn, p, s, u[ii], wv[w], work)
            _gram_point(g2, r2, s, wv[w], p, y_data, ii, 1.0)
        kn[j] = knots[j]
        n_solves += 1
        if not _gram_solve(g2, r2, ck):
            continue
        ok[k] = True
        inv = 1.0 / hk
        for a in range(n):
            for c in range(dim):
                delta[k, a, c] = (ck[a * dim + c] - y[a * dim + c]) * inv
        for ii in range(lo[k], hi[k]):
            w = ii - lo[k]
            s_new = wsp[w] - p
            s_old = spans[ii] - p
            for c in range(dim):
                v = 0.0
                for a in range(p + 1):
                    v += wv[w, a] * ck[(s_new + a) * dim + c] \
                        - vals[ii, a] * ck[(s_old + a) * dim + c]
                v *= inv
                e_val[off[k] + w, c] = v
                jtr[k] += v * res[ii, c]
                colsum[k] += v
                for a in range(p + 1):
                    fmat[k, s_old + a, c] += vals[ii, a] * v
    jtj = np.zeros((nk, nk))
    gd = np.zeros((nk, n, dim))  # G Delta_k (G symmetric band)
    for k in range(nk):
        if not ok[k]:
            continue
        for c in range(dim):
            for a in range(n):
                acc = g[a, 0] * delta[k, a, c]
                for b in range(max(0, a - p), a):
                    acc += g[a, a - b] * delta[k, b, c]
                for b in range(a + 1, min(n, a + p + 1)):
                    acc += g[b, b - a] * delta[k, b, c]
                gd[k, a, c] = acc
    for k in range(nk):
        if not ok[k]:
            continue
        for c in range(dim):
            for a in range(n):
                jtr[k] += delta[k, a, c] * ntr[a, c]
                colsum[k] += delta[k, a, c] * nt1[a]
        for ll in range(k + 1):
            if not ok[ll]:
                continue
            acc = 0.0
            for c in range(dim):
                for a in range(n):
                    acc += delta[k, a, c] * (gd[ll, a, c] + fmat[ll, a, c]) \
                        + fmat[k, a, c] * delta[ll, a, c]
            i0 = max(lo[k], lo[ll])
            i1 = min(hi[k], hi[ll])
            for ii in range(i0, i1):
                for c in range(dim):
                    acc += e_val[off[k] + ii - lo[k], c] * e_val[off[ll] + ii - lo[ll], c]
            jtj[k, ll] = acc
            jtj[ll, k] = acc
    for k in range(nk):
        if not ok[k]:
            jtr[k] = 0.0
            colsum[k] = 0.0
    return jtj, jtr, colsum, n_solves


# --------------------------------------------------------------------------------------------
# NURBS: Elsässer's system
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy", inline="always")
def add_block(a_band, b_band, ja, jb, scale, blocks, t, bval, q):
    """Add ``scale * blocks[t]`` (a symmetric ``(q, q)`` block) at the basis pair ``(ja, jb)``,
    ``ja >= jb``, of Elsässer's band ``A``, and ``bval`` at its weight entry of ``B``.

    The one place that knows the band layout of ``(A, B)``; curve and surface assemblies
    (:mod:`._surface_kernels`) both add their blocks here (``blocks`` 3-D, indexed, so no
    array view is made in the hot loop).
    """
    off = (ja - jb) * q
    r0 = ja * q
    for c1 in range(q):
        r = r0 + c1
        # columns jb*q + c2 <= r: all c2 off the diagonal block, c2 <= c1 on it
        top = q - 1 if ja > jb else c1
        for c2 in range(top + 1):
            a_band[r, off + c1 - c2] += scale * blocks[t, c1, c2]
    b_band[r0 + q - 1, off] += bval


@njit(cache=True, nogil=True, error_model="numpy")
def _add_point(a_band, b_band, rhs, s, nv, degree, z_data, i, q, sign):
    """Add (``sign=1``) or remove (``-1``) point ``i`` with basis ``nv`` on span ``s``."""
    p = degree
    for a in range(p + 1):
        ja = s - p + a
        na = nv[a] * sign
        rhs[ja * q + q - 1] += na
        for b in range(a + 1):
            nn = na * nv[b]
            add_block(a_band, b_band, ja, s - p + b, nn, z_data, i, nn, q)


@njit(cache=True, nogil=True, error_model="numpy")
def _assemble(spans, vals, degree, n_basis, z_data):
    """Band matrices ``A``, ``B`` ``(n_basis*q, (degree+1)*q)`` and right-hand side ``r``."""
    q = z_data.shape[1]
    nq = n_basis * q
    bw1 = (degree + 1) * q
    a_band = np.zeros((nq, bw1))
    b_band = np.zeros((nq, bw1))
    rhs = np.zeros(nq)
    for i in range(spans.shape[0]):
        _add_point(a_band, b_band, rhs, spans[i], vals[i], degree, z_data, i, q, 1.0)
    return a_band, b_band, rhs


@njit(cache=True, nogil=True, error_model="numpy")
def _elsasser_solve(a_band, b_band, rhs, q, lam0, wtol, y):
    """Coefficients ``y`` of ``(A + lambda B) y = lambda r``; returns ``lambda`` (``-1`` failed).

    ``lambda`` starts at ``lam0`` and grows tenfold until every weight exceeds ``wtol`` times the
    largest (as ``lambda -> inf`` the weights tend to the least-squares fit of 1, exactly 1).
    """
    lam = lam0
    n = rhs.shape[0] // q
    mat = np.empty_like(a_band)
    low = np.empty_like(a_band)
    r = np.empty_like(rhs)
    for _ in range(40):
        for i in range(mat.shape[0]):
            r[i] = lam * rhs[i]
            for k in range(mat.shape[1]):
                mat[i, k] = a_band[i, k] + lam * b_band[i, k]
        if band_chol(mat, low):
            band_subst(low, r, y)
            wmax = 0.0
            wmin = np.inf
            for j in range(n):
                w = y[j * q + q - 1]
                wmax = max(wmax, w)
                wmin = min(wmin, w)
            if wmax > 0 and wmin > wtol * wmax:
                return lam
        lam *= 10.0
    return -1.0


@njit(cache=True, nogil=True, error_model="numpy")
def _point_value(s, nv, degree, y, q, out):
    """The rational point ``(dim,)`` into ``out[:dim]`` from basis ``nv`` on span ``s``."""
    p = degree
    dim = q - 1
    for c in range(q):
        out[c] = 0.0
    base0 = (s - p) * q
    for a in range(p + 1):
        base = base0 + a * q
        b = nv[a]
        for c in range(q):
            out[c] += b * y[base + c]
    inv = 1.0 / out[dim]
    for c in range(dim):
        out[c] *= inv


@njit(cache=True, nogil=True, error_model="numpy")
def _nurbs(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res):
    """Basis, Elsässer's solve and residuals of a NURBS on ``knots``; ``lambda`` (-1 failed)."""
    p = degree
    m, dim = y_data.shape
    q = dim + 1
    basis_rows(knots, p, u, spans, vals)
    a_band, b_band, rhs = _assemble(spans, vals, p, knots.shape[0] - p - 1, z_data)
    lam = _elsasser_solve(a_band, b_band, rhs, q, lam0, wtol, y)
    if lam >= 0:
        buf = np.empty(q)
        for i in range(m):
            _point_value(spans[i], vals[i], p, y, q, buf)
            for c in range(dim):
                res[i, c] = buf[c] - y_data[i, c]
    return lam


@njit(cache=True, nogil=True, error_model="numpy")
def elsasser_lambda0(knots, degree, u, z_data, lam_rel):
    """Starting ``lambda``: ``lam_rel * trace(A) / trace(B)`` at the knot vector ``knots``."""
    m = u.shape[0]
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((m, degree + 1))
    basis_rows(knots, degree, u, spans, vals)
    a, b, _ = _assemble(spans, vals, degree, knots.shape[0] - degree - 1, z_data)
    ta = 0.0
    tb = 0.0
    for i in range(a.shape[0]):
        ta += a[i, 0]
        tb += b[i, 0]
    return lam_rel * ta / max(tb, 1e-300)


@njit(cache=True, nogil=True, error_model="numpy")
def _jacobian_nurbs(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res):
    """Forward-difference knot Jacobian products of Elsässer's NURBS (same returns as above).

    Each interior knot moves by ``h`` (sign chosen so the knots stay ordered); only the points in
    the support window of the moved knot get new basis values, the band system is updated there
    and solved again at the base state's ``lambda`` (the derivative of one smooth branch); then
    one pass over the points accumulates ``JtJ``, ``Jtr`` and the column sums.
    """
    p = degree
    n_basis = knots.shape[0] - p - 1
    nk = n_basis - p - 1
    m, dim = y_data.shape
    q = dim + 1
    a_band, b_band, rhs = _assemble(spans, vals, p, n_basis, z_data)
    ys = np.zeros((nk, n_basis * q))
    ok = np.zeros(nk, dtype=np.bool_)
    lo = np.zeros(nk, dtype=np.int64)
    hi = np.zeros(nk, dtype=np.int64)
    kts = np.empty((nk, knots.shape[0]))
    step = np.zeros(nk)
    work = np.empty((2, p + 1))
    nv = np.empty(p + 1)
    yk = np.empty(n_basis * q)
    n_solves = 0
    for k in range(nk):
        j = p + 1 + k
        hk = _fd_step(knots, j, h)
        if hk == 0.0:
            continue
        kn = kts[k]
        for r in range(knots.shape[0]):
            kn[r] = knots[r]
        kn[j] += hk
        step[k] = hk
        lo[k] = _first_at_least(u, kn[j - p - 1])
        hi[k] = _first_above(u, kn[j + p + 1])
        a2 = a_band.copy()
        b2 = b_band.copy()
        r2 = rhs.copy()
        for i in range(lo[k], hi[k]):
            _add_point(a2, b2, r2, spans[i], vals[i], p, z_data, i, q, -1.0)
            s = find_span(kn, p, u[i])
            basis_funs(kn, p, s, u[i], nv, work)
            _add_point(a2, b2, r2, s, nv, p, z_data, i, q, 1.0)
        n_solves += 1
        if _elsasser_solve(a2, b2, r2, q, lam, 0.0, yk) >= 0:
            for r in range(n_basis * q):
                ys[k, r] = yk[r]
            ok[k] = True
    jtj = np.zeros((nk, nk))
    jtr = np.zeros(nk)
    colsum = np.zeros(nk)
    row = np.empty((nk, dim))
    buf = np.empty(q)
    for i in range(m):
        for k in range(nk):
            if not ok[k]:
                for c in range(dim):
                    row[k, c] = 0.0
                continue
            if lo[k] <= i < hi[k]:
                kn = kts[k]
                s = find_span(kn, p, u[i])
                basis_funs(kn, p, s, u[i], nv, work)
                _point_value(s, nv, p, ys[k], q, buf)
            else:
                _point_value(spans[i], vals[i], p, ys[k], q, buf)
            inv = 1.0 / step[k]
            for c in range(dim):
                row[k, c] = (buf[c] - y_data[i, c] - res[i, c]) * inv
        for c in range(dim):
            for a in range(nk):
                ra = row[a, c]
                jtr[a] += ra * res[i, c]
                colsum[a] += ra
                for b in range(a + 1):
                    jtj[a, b] += ra * row[b, c]
    for a in range(nk):
        for b in range(a):
            jtj[b, a] = jtj[a, b]
    return jtj, jtr, colsum, n_solves


# --------------------------------------------------------------------------------------------
# one knot vector: B-spline or NURBS (pruned at compile time on ``z is None``)
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def evaluate(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res):
    """Basis, solve and residuals at one knot vector into ``spans, vals, y, res``.

    Returns the ``lambda`` of Elsässer's solve (``0`` for a B-spline), ``-1`` if it failed.
    """
    if z_data is None:
        return 0.0 if _bspline(knots, degree, u, y_data, spans, vals, y, res) else -1.0
    return _nurbs(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res)


@njit(cache=True, nogil=True, error_model="numpy")
def knot_jacobian(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res):
    """``(JtJ, Jtr, colsum, n_solves)`` of the residuals w.r.t. the interior knots."""
    if z_data is None:
        return _jacobian_bspline(knots, degree, u, y_data, h, spans, vals, y, res)
    return _jacobian_nurbs(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res)


# --------------------------------------------------------------------------------------------
# NURBS on the true residual, variables (P, s = log w)
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, error_model="numpy")
def _rational_point(nb, p, w, pts, s0, nw, x):
    """The NURBS point ``x`` ``(dim,)`` from the basis ``nb`` ``(p + 1,)`` of the span whose
    first control point is ``s0``; ``nw`` gets the rational basis ``nb * w / W``.

    Returns the weight sum ``W``; if it is not positive, ``nw`` and ``x`` are incomplete.
    """
    big_w = 0.0
    for a in range(p + 1):
        nw[a] = nb[a] * w[s0 + a]
        big_w += nw[a]
    if big_w > 0:
        for a in range(p + 1):
            nw[a] /= big_w
        for c in range(x.shape[0]):
            acc = 0.0
            for a in range(p + 1):
                acc += nw[a] * pts[s0 + a, c]
            x[c] = acc
    return big_w


@njit(cache=True, nogil=True, error_model="numpy")
def polish_normal(spans, vals, degree, pts, logw, y_data, want_jac):
    """Cost ``sum |X_i - M_i|^2`` and, if ``want_jac``, ``(JtJ, Jtr)`` w.r.t. ``(P, log w)``.

    Columns: ``P[a, c]`` at ``a*dim + c``, ``log w[a]`` at ``n*dim + a``. Returns
    ``(cost, JtJ, Jtr, ressum)``; ``cost`` is ``inf`` where a weight sum is not positive.
    """
    p = degree
    m, dim = y_data.shape
    n = pts.shape[0]
    nv = n * (dim + 1)
    w = np.exp(logw)
    jtj = np.zeros((nv, nv)) if want_jac else np.zeros((1, 1))
    jtr = np.zeros(nv) if want_jac else np.zeros(1)
    cols = np.empty(2 * (p + 1), dtype=np.int64)
    jv = np.empty(2 * (p + 1))
    nw = np.empty(p + 1)
    x = np.empty(dim)
    cost = 0.0
    ressum = 0.0
    for i in range(m):
        s0 = spans[i] - p
        if not _rational_point(vals[i], p, w, pts, s0, nw, x) > 0:
            return np.inf, jtj, jtr, 0.0
        for c in range(dim):
            r = x[c] - y_data[i, c]
            cost += r * r
            ressum += r
            if not want_jac:
                continue
            for a in range(p + 1):
                cols[a] = (s0 + a) * dim + c
                jv[a] = nw[a]
                cols[p + 1 + a] = n * dim + s0 + a
                jv[p + 1 + a] = nw[a] * (pts[s0 + a, c] - x[c])
            for e in range(2 * (p + 1)):
                ce = cols[e]
                ve = jv[e]
                jtr[ce] += ve * r
                for f in range(2 * (p + 1)):
                    jtj[ce, cols[f]] += ve * jv[f]
    return cost, jtj, jtr, ressum


@njit(cache=True, nogil=True, error_model="numpy")
def joint_normal(knots, degree, u, h, pts, logw, y_data):
    """Cost, ``JtJ``, ``Jtr``, column sums and residual sum of the true NURBS residuals.

    Unknowns, in column order: the interior knots (K), ``P[a, c]`` at ``K + a*dim + c``,
    ``log w[a]`` at ``K + n*dim + a``. Knot columns are forward differences (step ``h``, sign
    flipped where the next knot is closer) over the support window of the moved knot only;
    control point and weight columns are analytic. Returns
    ``(cost, JtJ, Jtr, colsum, ressum)``; ``cost`` is ``inf`` if a weight sum is not positive.
    """
    p = degree
    m, dim = y_data.shape
    n = pts.shape[0]
    nk = n - p - 1
    nvar = nk + n * (dim + 1)
    w = np.exp(logw)
    jtj = np.zeros((nvar, nvar))
    jtr = np.zeros(nvar)
    colsum = np.zeros(nvar)
    ressum = 0.0
    lo = np.zeros(nk, dtype=np.int64)
    hi = np.zeros(nk, dtype=np.int64)
    step = np.zeros(nk)
    kts = np.empty((nk, knots.shape[0]))
    for k in range(nk):
        j = p + 1 + k
        hk = _fd_step(knots, j, h)
        if hk == 0.0:
            continue
        for r in range(knots.shape[0]):
            kts[k, r] = knots[r]
        kts[k, j] += hk
        step[k] = hk
        lo[k] = _first_at_least(u, kts[k, j - p - 1])
        hi[k] = _first_above(u, kts[k, j + p + 1])
    work = np.empty((2, p + 1))
    nb = np.empty(p + 1)
    nw = np.empty(p + 1)
    x = np.empty(dim)
    xk = np.empty(dim)
    ne = 2 * (p + 1) + nk
    cols = np.empty(ne, dtype=np.int64)
    jv = np.empty((ne, dim))
    pbase = np.empty(p + 1, dtype=np.int64)
    cost = 0.0
    for i in range(m):
        s = find_span(knots, p, u[i])
        basis_funs(knots, p, s, u[i], nb, work)
        s0 = s - p
        if not _rational_point(nb, p, w, pts, s0, nw, x) > 0:
            return np.inf, jtj, jtr, colsum, ressum
        # entries of this point's Jacobian rows (one row per coordinate)
        e = 0
        for a in range(p + 1):
            cols[e] = nk + n * dim + s0 + a
            for c in range(dim):
                jv[e, c] = nw[a] * (pts[s0 + a, c] - x[c])
            e += 1
        for k in range(nk):
            if step[k] == 0.0 or i < lo[k] or i >= hi[k]:
                continue
            kn = kts[k]
            sk = find_span(kn, p, u[i])
            basis_funs(kn, p, sk, u[i], nb, work)
            bw = 0.0
            for a in range(p + 1):
                bw += nb[a] * w[sk - p + a]
            for c in range(dim):
                acc = 0.0
                for a in range(p + 1):
                    acc += nb[a] * w[sk - p + a] * pts[sk - p + a, c]
                xk[c] = acc / bw
            cols[e] = k
            for c in range(dim):
                jv[e, c] = (xk[c] - x[c]) / step[k]
            e += 1
        for a in range(p + 1):
            pbase[a] = nk + (s0 + a) * dim
        for c in range(dim):
            r = x[c] - y_data[i, c]
            cost += r * r
            ressum += r
            add_residual_row(jtj, jtr, colsum, pbase, nw, c, cols, jv, e, r)
    return cost, jtj, jtr, colsum, ressum


@njit(cache=True, nogil=True, error_model="numpy")
def add_residual_row(jtj, jtr, colsum, pbase, pval, c, cols, jv, e, r):
    """Add one residual ``r`` (coordinate ``c`` of a point) to ``JtJ``, ``Jtr`` and ``J^T 1``.

    Its Jacobian row has ``pval[a]`` at the control-point columns ``pbase[a] + c`` and
    ``jv[f, c]`` at ``cols[f]`` for ``f < e`` (weights, knots). Shared by the curve's and the
    surface's true-residual problems (:func:`joint_normal`, :mod:`._surface_kernels`).
    """
    for a in range(pbase.shape[0]):
        ca = pbase[a] + c
        va = pval[a]
        jtr[ca] += va * r
        colsum[ca] += va
        for f in range(e):
            jtj[ca, cols[f]] += va * jv[f, c]
            jtj[cols[f], ca] += va * jv[f, c]
        for b in range(pbase.shape[0]):
            jtj[ca, pbase[b] + c] += va * pval[b]
    for f in range(e):
        cf = cols[f]
        vf = jv[f, c]
        jtr[cf] += vf * r
        colsum[cf] += vf
        for g in range(e):
            jtj[cf, cols[g]] += vf * jv[g, c]


# --------------------------------------------------------------------------------------------
# the pumps: each problem's requests answered for the one engine (knotlab.fitting._lm)
# --------------------------------------------------------------------------------------------
class Records(NamedTuple):
    """Accepted iterates of a pump call: rows ``0 .. n[0]`` are filled.

    ``theta`` (R, K) unit-interval interior knots, ``coef`` (R, n_coef) coefficients (as
    :func:`evaluate` returns them; homogeneous for a NURBS), ``rss`` (R,), ``solves`` (R,)
    running count of linear solves, ``work`` (R,) running work, ``n`` (1,) rows filled.
    """

    theta: np.ndarray
    coef: np.ndarray
    rss: np.ndarray
    solves: np.ndarray
    work: np.ndarray
    n: np.ndarray


class Workspace(NamedTuple):
    """A pump's buffers at the last point it evaluated (so a run resumes where it stopped).

    ``kn`` full knot vector, ``spans, vals, coef, res`` its basis, coefficients and residuals,
    ``theta`` interior knots, ``gaps`` Jupp's gaps, ``tgrad`` grad Tail in the knots,
    ``tgrad_vars`` in the variables, ``dmat`` d knots / d variables, ``sc`` floats
    (lambda, Tail, residual sum), ``cnt`` ints (linear solves, work).
    """

    kn: np.ndarray
    spans: np.ndarray
    vals: np.ndarray
    coef: np.ndarray
    res: np.ndarray
    theta: np.ndarray
    gaps: np.ndarray
    tgrad: np.ndarray
    tgrad_vars: np.ndarray
    dmat: np.ndarray
    sc: np.ndarray
    cnt: np.ndarray


LAM, TL, SSUM = 0, 1, 2
SOLVES, WORK = 0, 1


@njit(cache=True, nogil=True, error_model="numpy")
def _record(rec, theta, coef, rss, cnt):
    r = rec.n[0]
    for j in range(theta.shape[0]):
        rec.theta[r, j] = theta[j]
    for j in range(coef.shape[0]):
        rec.coef[r, j] = coef[j]
    rec.rss[r] = rss
    rec.solves[r] = cnt[SOLVES]
    rec.work[r] = cnt[WORK]
    rec.n[0] = r + 1
    return r + 1 >= rec.rss.shape[0]


@njit(cache=True, nogil=True, error_model="numpy")
def run_knots(st, ws, rec, u, y_data, z_data, degree, jupp, alpha, eps, lam0, wtol, h,
              max_solves, w_cost, w_normal, budget):
    """Levenberg-Marquardt over the interior knots (variable projection) for ``budget`` work.

    The variables are Jupp's log gaps (``jupp``) or the paper's raw knots (sorted and clipped
    for the basis while ``Tail`` sees them as they are); residuals ``S + alpha Tail`` (eq. 17)
    of the coefficients that :func:`evaluate` solves for. Stops when the run ends, after
    ``max_solves`` linear solves in all (``BUDGET``), when ``rec`` is full, or once ``budget``
    work units were spent in this call (then a later call resumes exactly); a cost evaluation
    costs ``w_cost`` units per point, the normal equations ``w_normal``.
    """
    m, dim = y_data.shape
    p = degree
    n_res = m * dim
    x_sc, cnt = ws.sc, ws.cnt
    spent = 0
    while spent < budget:
        status = st.i[L.STATUS]
        if status != L.NEED_COST and status != L.NEED_NORMAL:
            break
        if cnt[SOLVES] >= max_solves:
            st.i[L.STATUS] = L.BUDGET
            break
        if status == L.NEED_COST:
            x = st.trial
            if jupp:
                L.jupp_to_knots(x, ws.theta, ws.gaps)
            else:
                L.raw_knots(x, ws.theta)
            for j in range(ws.theta.shape[0]):
                ws.kn[p + 1 + j] = ws.theta[j]
            lam = evaluate(ws.kn, p, u, y_data, z_data, lam0, wtol, ws.spans, ws.vals,
                           ws.coef, ws.res)
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost * m
            spent += w_cost * m
            cost = np.inf
            rss = np.inf
            tl = 0.0
            ssum = 0.0
            if lam >= 0:
                rss = 0.0
                ssum = 0.0
                for i in range(m):
                    for c in range(dim):
                        rss += ws.res[i, c] ** 2
                        ssum += ws.res[i, c]
                tl = L.tail(ws.theta if jupp else x, eps, ws.tgrad)
                cost = L.penalised_cost(rss, ssum, n_res, tl, alpha)
            if L.lm_take_cost(st, cost, rss):
                x_sc[LAM], x_sc[TL], x_sc[SSUM] = lam, tl, ssum
                if _record(rec, ws.theta, ws.coef, rss, cnt):
                    break
        else:
            jtj, jtr, colsum, nj = knot_jacobian(ws.kn, p, u, y_data, z_data, x_sc[LAM], h,
                                                 ws.spans, ws.vals, ws.coef, ws.res)
            cnt[SOLVES] += nj
            cnt[WORK] += w_normal * m
            spent += w_normal * m
            if jupp:
                L.jupp_chain(ws.gaps, ws.tgrad, ws.dmat, ws.tgrad_vars)
            else:
                L.raw_chain(st.x, ws.dmat)
                for j in range(ws.tgrad.shape[0]):
                    ws.tgrad_vars[j] = ws.tgrad[j]
            L.normal_equations(jtj, jtr, colsum, x_sc[SSUM], st.f[L.RSS], n_res, ws.dmat,
                               x_sc[TL], ws.tgrad_vars, alpha, st.h, st.g)
            L.lm_take_normal(st)


@njit(cache=True, nogil=True, error_model="numpy")
def _centre_clip(v, start, log_wmax):
    """Centre ``v[start:]`` (log-weights) at zero mean and clip it to ``+-log_wmax``."""
    n = v.shape[0] - start
    mean = 0.0
    for r in range(start, v.shape[0]):
        mean += v[r]
    mean /= n
    for r in range(start, v.shape[0]):
        v[r] = min(max(v[r] - mean, -log_wmax), log_wmax)


@njit(cache=True, nogil=True, error_model="numpy")
def run_polish(st, cnt, spans, vals, degree, y_data, n, log_wmax, w_cost, w_normal, budget):
    """Levenberg-Marquardt on ``(P, log w)`` for the true NURBS residual (knots fixed).

    ``st.x`` ``(n*(dim+1),)``: control points (row-major) then log-weights; a trial point's
    log-weights are centred and clipped to ``+-log_wmax`` (so no weight degenerates). The cost
    never increases. ``cnt`` ints (evaluations, work) as :class:`Workspace`.
    """
    m, dim = y_data.shape
    w0 = n * dim
    no_knots = np.zeros((0, 0))
    no_grad = np.zeros(0)
    spent = 0
    while spent < budget:
        status = st.i[L.STATUS]
        if status == L.NEED_COST:
            v = st.trial
            if st.i[L.STARTED]:
                _centre_clip(v, w0, log_wmax)
            cost = polish_normal(spans, vals, degree, v[:w0].reshape((n, dim)), v[w0:],
                                 y_data, False)[0]
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost * m
            spent += w_cost * m
            L.lm_take_cost(st, cost, cost)
        elif status == L.NEED_NORMAL:
            v = st.x
            cost, jtj, jtr, ressum = polish_normal(spans, vals, degree,
                                                   v[:w0].reshape((n, dim)), v[w0:], y_data,
                                                   True)
            cnt[SOLVES] += 1
            cnt[WORK] += w_normal * m
            spent += w_normal * m
            L.normal_equations(jtj, jtr, jtr, ressum, cost, m * dim, no_knots, 0.0, no_grad,
                               0.0, st.h, st.g)
            L.lm_take_normal(st)
        else:
            break


@njit(cache=True, nogil=True, error_model="numpy")
def run_joint(st, ws, rec, u, y_data, degree, alpha, eps, h, log_wmax, w_cost, w_normal,
              budget):
    """Levenberg-Marquardt on knots (Jupp's log gaps), control points and log-weights together.

    The true residual ``S_i = X(t_i) - M_i`` of the NURBS, penalised as in eq. 17. Variables
    ``(z (K), P (n*dim), log w (n))``; log-weights stay within ``log_wmax`` of their mean.
    Records carry the homogeneous coefficients ``(w P, w)``.
    """
    m, dim = y_data.shape
    p = degree
    k = ws.theta.shape[0]
    n = k + p + 1
    w0 = k + n * dim
    n_res = m * dim
    x_sc, cnt = ws.sc, ws.cnt
    spent = 0
    while spent < budget:
        status = st.i[L.STATUS]
        if status == L.NEED_COST:
            v = st.trial
            if st.i[L.STARTED]:
                _centre_clip(v, w0, log_wmax)
            L.jupp_to_knots(v[:k], ws.theta, ws.gaps)
            for j in range(k):
                ws.kn[p + 1 + j] = ws.theta[j]
            basis_rows(ws.kn, p, u, ws.spans, ws.vals)
            rss, _, _, ssum = polish_normal(ws.spans, ws.vals, p, v[k:w0].reshape((n, dim)),
                                            v[w0:], y_data, False)
            tl = L.tail(ws.theta, eps, ws.tgrad)
            cost = L.penalised_cost(rss, ssum, n_res, tl, alpha)
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost * m
            spent += w_cost * m
            if L.lm_take_cost(st, cost, rss):
                x_sc[TL], x_sc[SSUM] = tl, ssum
                mean = 0.0
                for a in range(n):
                    mean += v[w0 + a]
                mean /= n
                for a in range(n):
                    wa = np.exp(v[w0 + a] - mean)
                    for c in range(dim):
                        ws.coef[a * (dim + 1) + c] = v[k + a * dim + c] * wa
                    ws.coef[a * (dim + 1) + dim] = wa
                if _record(rec, ws.theta, ws.coef, rss, cnt):
                    break
        elif status == L.NEED_NORMAL:
            v = st.x
            rss, jtj, jtr, colsum, ressum = joint_normal(ws.kn, p, u, h,
                                                         v[k:w0].reshape((n, dim)), v[w0:],
                                                         y_data)
            cnt[SOLVES] += k
            cnt[WORK] += w_normal * m
            spent += w_normal * m
            L.jupp_chain(ws.gaps, ws.tgrad, ws.dmat, ws.tgrad_vars)
            L.normal_equations(jtj, jtr, colsum, ressum, rss, n_res, ws.dmat, x_sc[TL],
                               ws.tgrad_vars, alpha, st.h, st.g)
            L.lm_take_normal(st)
        else:
            break
