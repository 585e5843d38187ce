"""Compiled kernels of the fit (numba): banded assembly, banded Cholesky, residuals, Jacobian.

Private, trusted path (inputs validated by :mod:`knotlab.fitting.curve`): parameters ``u``
sorted and
inside the domain, knots non-decreasing, arrays float64 and C-contiguous. Basis values come from
the one basis evaluator, :func:`knotlab.geometry._kernels.basis_funs`.

Unknowns
--------
Per basis function ``j`` there are ``q`` unknowns, stored at ``y[j*q : (j+1)*q]``:

* B-spline (``rational=False``): ``q = dim``, the control point;
* NURBS (``rational=True``): ``q = dim + 1``, the homogeneous control point ``(w*P, w)``.

The system matrix is ``sum_i sum_ab N_a(u_i) N_b(u_i) Z_i`` (block ``(a, b)``); for a B-spline
``Z_i = I`` and the right-hand side is ``sum_i N_a(u_i) M_i``; for a NURBS (Elsässer's system,
eq. 6-12 of the paper) ``Z_i = I - c_i (M_i, 1)(M_i, 1)^T`` with ``c_i = 1/(1 + |M_i|^2)``,
computed once per data set, and ``lambda`` times the Gram matrix of the basis is added on the
weight entries; the right-hand side is ``lambda * sum_i N_a(u_i)`` on the weight entries.
Matrices are symmetric banded, stored lower: ``band[r, k] = M[r, r - k]``, bandwidth
``(degree + 1) * q - 1``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..geometry._kernels import basis_funs, find_span

_RIDGE = 1e-13


@njit(cache=True, nogil=True)
def basis_rows(knots, degree, u, spans, vals):
    """Spans ``(m,)`` and the ``degree + 1`` non-zero basis values ``(m, degree + 1)`` at ``u``."""
    work = np.empty((2, degree + 1))
    for i in range(u.shape[0]):
        s = find_span(knots, degree, u[i])
        spans[i] = s
        basis_funs(knots, degree, s, u[i], vals[i], work)


@njit(cache=True, nogil=True)
def _add_point(a_band, b_band, rhs, s, nv, row, degree, y_data, z_data, i, rational, q, sign):
    """Add (``sign=1``) or remove (``-1``) point ``i`` with basis ``nv[row]`` on span ``s``."""
    p = degree
    if rational:
        for a in range(p + 1):
            ja = s - p + a
            na = nv[row, a] * sign
            rhs[ja * q + q - 1] += na
            for b in range(a + 1):
                jb = s - p + b
                nn = na * nv[row, b]
                off = (ja - jb) * q
                r0 = ja * q
                for c1 in range(q):
                    r = r0 + c1
                    # columns jb*q + c2 <= r: all c2 off the diagonal block, c2 <= c1 on it
                    top = q - 1 if ja > jb else c1
                    for c2 in range(top + 1):
                        a_band[r, off + c1 - c2] += nn * z_data[i, c1, c2]
                b_band[r0 + q - 1, off] += nn
    else:
        for a in range(p + 1):
            ja = s - p + a
            na = nv[row, a] * sign
            for c in range(q):
                rhs[ja * q + c] += na * y_data[i, c]
            for b in range(a + 1):
                jb = s - p + b
                nn = na * nv[row, b]
                off = (ja - jb) * q
                for c in range(q):
                    a_band[ja * q + c, off] += nn


@njit(cache=True, nogil=True)
def assemble(spans, vals, degree, n_basis, y_data, z_data, rational, q):
    """Band matrices ``A``, ``B`` ``(n_basis*q, (degree+1)*q)`` and right-hand side ``r``."""
    nq = n_basis * q
    bw1 = (degree + 1) * q
    a_band = np.zeros((nq, bw1))
    b_band = np.zeros((nq, bw1))
    rhs = np.zeros(nq)
    for i in range(spans.shape[0]):
        _add_point(a_band, b_band, rhs, spans[i], vals, i, degree, y_data, z_data, i, rational,
                   q, 1.0)
    return a_band, b_band, rhs


@njit(cache=True, nogil=True)
def band_solve(band, rhs, out):
    """Solve the SPD banded system (lower storage) by Cholesky; ridge added if it is singular.

    Returns ``False`` only if the matrix is not positive definite even with the ridge.
    """
    low, ok = band_chol(band)
    if ok:
        _band_subst_col(low, rhs, out)
    return ok


@njit(cache=True, nogil=True)
def solve(a_band, b_band, rhs, rational, q, lam0, wtol, y):
    """Coefficients ``y`` of the (Elsässer) system; returns the ``lambda`` used (``-1`` failed).

    For a NURBS, ``lambda`` starts at ``lam0`` and grows tenfold until every weight exceeds
    ``wtol`` times the largest (positive weights are guaranteed: as ``lambda -> inf`` the weights
    tend to the least-squares fit of 1, which is exactly 1).
    """
    if not rational:
        if band_solve(a_band, rhs, y):
            return 0.0
        return -1.0
    lam = lam0
    n = rhs.shape[0] // q
    m = a_band.copy()
    r = np.empty_like(rhs)
    for _ in range(40):
        for i in range(m.shape[0]):
            r[i] = lam * rhs[i]
            for k in range(m.shape[1]):
                m[i, k] = a_band[i, k] + lam * b_band[i, k]
        if band_solve(m, r, y):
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


@njit(cache=True, nogil=True)
def _point_value(s, nv, row, degree, y, q, rational, out):
    p = degree
    dim = q - 1 if rational else q
    for c in range(q):
        out[c] = 0.0
    base0 = (s - p) * q
    for a in range(p + 1):
        base = base0 + a * q
        b = nv[row, a]
        for c in range(q):
            out[c] += b * y[base + c]
    if rational:
        inv = 1.0 / out[dim]
        for c in range(dim):
            out[c] *= inv


@njit(cache=True, nogil=True)
def residuals(spans, vals, degree, y, q, rational, y_data, out):
    """Residuals ``X(u_i) - M_i`` into ``out`` ``(m, dim)``."""
    dim = y_data.shape[1]
    buf = np.empty(q)
    for i in range(spans.shape[0]):
        _point_value(spans[i], vals, i, degree, y, q, rational, buf)
        for c in range(dim):
            out[i, c] = buf[c] - y_data[i, c]


@njit(cache=True, nogil=True)
def evaluate(knots, degree, u, y_data, z_data, rational, lam0, wtol, spans, vals, y, res):
    """Basis, assembly, solve and residuals at one knot vector; returns ``lambda`` (-1 failed)."""
    if not rational:
        return evaluate_bspline(knots, degree, u, y_data, spans, vals, y, res)
    n_basis = knots.shape[0] - degree - 1
    q = y_data.shape[1] + 1
    basis_rows(knots, degree, u, spans, vals)
    a_band, b_band, rhs = assemble(spans, vals, degree, n_basis, y_data, z_data, True, q)
    lam = solve(a_band, b_band, rhs, True, q, lam0, wtol, y)
    if lam >= 0:
        residuals(spans, vals, degree, y, q, True, y_data, res)
    return lam


@njit(cache=True, nogil=True, inline="always")
def _fd_step(knots, j, h):
    """Forward-difference step of knot ``j``: ``h``, or ``-h`` where the next knot is closer
    than ``h``; ``0`` if neither keeps the knots ordered."""
    if knots[j] + h > knots[j + 1]:
        h = -h
    if knots[j] + h < knots[j - 1]:
        return 0.0
    return h


@njit(cache=True, nogil=True)
def jacobian_normal(knots, degree, u, y_data, z_data, rational, lam, wtol, free, h,
                    spans, vals, y, res):
    """Forward-difference Jacobian of the residuals w.r.t. the knots ``knots[free]``, reduced.

    Each knot ``free[k]`` moves by ``h[k]`` (sign chosen so the knots stay ordered); only the
    points in the support window of the moved knot get new basis values, the band system is
    updated there and solved again; then one pass over the points accumulates
    ``JtJ (K, K)``, ``Jtr (K,)`` and the column sums ``sum_i J_i (K,)`` without storing ``J``.
    ``spans, vals, y, res`` are the base state from :func:`evaluate`.
    Returns ``(JtJ, Jtr, colsum, n_solves)``; a column whose solve failed is zero.
    """
    p = degree
    n_basis = knots.shape[0] - p - 1
    dim = y_data.shape[1]
    q = dim + (1 if rational else 0)
    m = u.shape[0]
    nk = free.shape[0]
    a_band, b_band, rhs = assemble(spans, vals, p, n_basis, y_data, z_data, rational, q)
    ys = np.zeros((nk, n_basis * q))
    ok = np.zeros(nk, dtype=np.bool_)
    lo = np.empty(nk, dtype=np.int64)
    hi = np.empty(nk, dtype=np.int64)
    kts = np.empty((nk, knots.shape[0]))
    step = np.empty(nk)
    work = np.empty((2, p + 1))
    nv = np.empty((1, p + 1))
    n_solves = 0
    for k in range(nk):
        j = free[k]
        hk = _fd_step(knots, j, h[k])
        if hk == 0.0:
            step[k] = 0.0
            lo[k] = 0
            hi[k] = 0
            continue
        kn = knots.copy()
        kn[j] += hk
        kts[k] = kn
        step[k] = hk
        lo[k] = np.searchsorted(u, kn[j - p - 1], side="left")
        hi[k] = np.searchsorted(u, kn[j + p + 1], side="right")
        a2 = a_band.copy()
        b2 = b_band.copy()
        r2 = rhs.copy()
        for i in range(lo[k], hi[k]):
            _add_point(a2, b2, r2, spans[i], vals, i, p, y_data, z_data, i, rational, q, -1.0)
            s = find_span(kn, p, u[i])
            basis_funs(kn, p, s, u[i], nv[0], work)
            _add_point(a2, b2, r2, s, nv, 0, p, y_data, z_data, i, rational, q, 1.0)
        yk = np.empty(n_basis * q)
        if rational:
            # same lambda as the base state: the derivative of one smooth branch
            lam_k = solve(a2, b2, r2, rational, q, lam, 0.0, yk)
        else:
            lam_k = solve(a2, b2, r2, rational, q, 0.0, 0.0, yk)
        n_solves += 1
        if lam_k >= 0:
            ys[k] = yk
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
                basis_funs(kn, p, s, u[i], nv[0], work)
                _point_value(s, nv, 0, p, ys[k], q, rational, buf)
            else:
                _point_value(spans[i], vals, i, p, ys[k], q, rational, buf)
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
# Levenberg-Marquardt over the knots (one start), compiled
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def jupp_to_knots(z, out):
    """Interior knots in (0, 1) from Jupp's log gaps ``z_j = log(g_j / g_{j-1})``."""
    k = z.shape[0]
    logg = np.empty(k + 1)
    logg[0] = 0.0
    for j in range(k):
        logg[j + 1] = logg[j] + z[j]
    top = logg.max()
    g = np.exp(logg - top)
    g /= g.sum()
    acc = 0.0
    for j in range(k):
        acc += g[j]
        out[j] = acc
    return g


@njit(cache=True, nogil=True)
def jupp_jacobian(g):
    """``d theta / d z`` (K, K) from the normalised gaps ``g`` (K+1,)."""
    k = g.shape[0] - 1
    # dg_i/dz_l = g_i * ([i >= l+1] - sum_{r >= l+1} g_r)
    tail_sum = np.empty(k + 1)
    acc = 0.0
    for r in range(k, -1, -1):
        acc += g[r]
        tail_sum[r] = acc
    out = np.zeros((k, k))
    for j in range(k):  # theta_j = sum_{i <= j} g_i
        for ll in range(k):
            s = 0.0
            for i in range(j + 1):
                ind = 1.0 if i >= ll + 1 else 0.0
                s += g[i] * (ind - tail_sum[ll + 1])
            out[j, ll] = s
    return out


@njit(cache=True, nogil=True)
def tail(raw, eps, grad):
    """``Tail`` (eq. 18) of the raw interior knots with the ends 0, 1; gradient into ``grad``."""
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


@njit(cache=True, nogil=True)
def _lm_eval(x, jupp, kn, degree, u, y_data, z_data, rational, lam0, wtol, alpha, eps,
             spans, vals, coef, res, theta, tgrad):
    k = x.shape[0]
    p = degree
    if jupp:
        jupp_to_knots(x, theta)
    else:
        for j in range(k):
            theta[j] = min(max(x[j], 0.0), 1.0)
        theta.sort()
    for j in range(k):
        kn[p + 1 + j] = theta[j]
    lam = evaluate(kn, p, u, y_data, z_data, rational, lam0, wtol, spans, vals, coef, res)
    if lam < 0:
        return np.inf, np.inf, lam, 0.0, 0.0
    rss = 0.0
    ssum = 0.0
    for i in range(res.shape[0]):
        for c in range(res.shape[1]):
            rss += res[i, c] ** 2
            ssum += res[i, c]
    tl = tail(theta if jupp else x, eps, tgrad)
    n = res.size
    cost = rss + 2.0 * alpha * tl * ssum + n * (alpha * tl) ** 2
    return cost, rss, lam, tl, ssum


@njit(cache=True, nogil=True)
def lm(x0, jupp, degree, u, y_data, z_data, rational, lam0, wtol, alpha, eps, h, ftol,
       max_iter, max_solves):
    """Levenberg-Marquardt on the penalised residuals ``S + alpha Tail`` from ``x0``.

    ``jupp``: ``x`` are Jupp's log gaps, else the knots (sorted and clipped for the basis).
    Marquardt scaling, Nielsen's damping update. Returns the accepted iterates
    ``(xs (n, K), costs (n,), rss (n,), solves (n,))``, starting with ``x0``; the last is the
    best. Stops on a relative cost decrease below ``ftol``, a damping blow-up, ``max_iter``
    steps or ``max_solves`` linear solves.
    """
    k = x0.shape[0]
    p = degree
    m = u.shape[0]
    dim = y_data.shape[1]
    q = dim + (1 if rational else 0)
    n_basis = k + p + 1
    kn = np.zeros(n_basis + p + 1)
    for j in range(p + 1):
        kn[n_basis + j] = 1.0
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((m, p + 1))
    coef = np.empty(n_basis * q)
    res = np.empty((m, dim))
    theta = np.empty(k)
    tgrad = np.empty(k)
    free = np.arange(p + 1, p + 1 + k)
    hh = np.full(k, h)
    xs = np.empty((max_iter + 1, k))
    costs = np.empty(max_iter + 1)
    rsss = np.empty(max_iter + 1)
    solves = np.empty(max_iter + 1, dtype=np.int64)
    x = x0.copy()
    cost, rss, lam, tl, ssum = _lm_eval(x, jupp, kn, p, u, y_data, z_data, rational, lam0,
                                        wtol, alpha, eps, spans, vals, coef, res, theta, tgrad)
    ns = 1
    if not np.isfinite(cost):
        return xs[:0], costs[:0], rsss[:0], solves[:0]
    xs[0] = x
    costs[0] = cost
    rsss[0] = rss
    solves[0] = ns
    n_out = 1
    mu = 1e-3
    nu = 2.0
    n_res = m * dim
    for _ in range(max_iter):
        if ns >= max_solves:
            break
        if rational:
            jtj, jtr, colsum, nj = jacobian_normal(kn, p, u, y_data, z_data, rational,
                                                   max(lam, 0.0), wtol, free, hh, spans, vals,
                                                   coef, res)
        else:
            jtj, jtr, colsum, nj = jacobian_bspline(kn, p, u, y_data, free, hh, spans, vals,
                                                    coef, res)
        ns += nj
        if jupp:
            g = jupp_to_knots(x, theta)
            dmat = jupp_jacobian(g)
        else:
            dmat = np.zeros((k, k))
            perm = np.argsort(x)
            for r in range(k):
                if 0.0 < x[perm[r]] < 1.0:
                    dmat[r, perm[r]] = 1.0
        tg = dmat.T @ tgrad if jupp else tgrad.copy()
        hs = dmat.T @ jtj @ dmat
        gs = dmat.T @ jtr
        cs = dmat.T @ colsum
        hmat = hs + alpha * (np.outer(cs, tg) + np.outer(tg, cs)) \
            + n_res * alpha * alpha * np.outer(tg, tg)
        grad = gs + alpha * tl * cs + alpha * tg * ssum + n_res * alpha * alpha * tl * tg
        dmax = 0.0
        for r in range(k):
            dmax = max(dmax, hmat[r, r])
        diag = np.empty(k)
        for r in range(k):
            diag[r] = max(hmat[r, r], 1e-12 * max(dmax, 1e-300))
        accepted = False
        cn = np.inf
        rn = np.inf
        xn = x
        while nu < 2.0**40:
            a = hmat.copy()
            for r in range(k):
                a[r, r] += mu * diag[r]
            step = np.linalg.solve(a, -grad)
            if not np.all(np.isfinite(step)):
                mu *= nu
                nu *= 2.0
                continue
            xn = x + step
            cn, rn, lamn, tln, ssn = _lm_eval(xn, jupp, kn, p, u, y_data, z_data, rational,
                                              lam0, wtol, alpha, eps, spans, vals, coef, res,
                                              theta, tgrad)
            ns += 1
            pred = -2.0 * (step @ grad) - step @ hmat @ step
            if np.isfinite(cn) and cn < cost:
                rho = (cost - cn) / pred if pred > 0 else 0.0
                mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
                accepted = True
                lam, tl, ssum = lamn, tln, ssn
                break
            mu *= nu
            nu *= 2.0
            if ns >= max_solves:
                break
        if not accepted:
            break
        small = np.max(np.abs(xn - x)) <= 1e-9 * (1.0 + np.max(np.abs(x)))
        done = cost - cn <= ftol * cost or small
        x = xn
        cost = cn
        rss = rn
        xs[n_out] = x
        costs[n_out] = cost
        rsss[n_out] = rss
        solves[n_out] = ns
        n_out += 1
        if done:
            break
    return xs[:n_out], costs[:n_out], rsss[:n_out], solves[:n_out]


# --------------------------------------------------------------------------------------------
# NURBS polish on the true residual, variables (P, s = log w)
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True, inline="always")
def _rational_point(nb, row, p, w, pts, s0, nw, x):
    """The NURBS point ``x`` ``(dim,)`` from the basis ``nb[row]`` ``(p + 1,)`` of the span whose
    first control point is ``s0``; ``nw`` gets the rational basis ``nb[row] * w / W``.

    Returns the weight sum ``W``; if it is not positive, ``nw`` and ``x`` are incomplete.
    """
    big_w = 0.0
    for a in range(p + 1):
        nw[a] = nb[row, a] * w[s0 + a]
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


@njit(cache=True, nogil=True)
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
        if not _rational_point(vals, i, p, w, pts, s0, nw, x) > 0:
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


@njit(cache=True, nogil=True)
def joint_normal(knots, degree, u, free, h, pts, logw, y_data):
    """Cost, ``JtJ``, ``Jtr``, column sums and residual sum of the true NURBS residuals.

    Unknowns, in column order: the knots ``knots[free]`` (K), ``P[a, c]`` at ``K + a*dim + c``,
    ``log w[a]`` at ``K + n*dim + a``. Knot columns are forward differences (step ``h``, sign
    flipped where the next knot is closer) over the support window of the moved knot only;
    control point and weight columns are analytic. Returns
    ``(cost, JtJ, Jtr, colsum, ressum)``; ``cost`` is ``inf`` if a weight sum is not positive.
    """
    p = degree
    m, dim = y_data.shape
    n = pts.shape[0]
    nk = free.shape[0]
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
        j = free[k]
        hk = _fd_step(knots, j, h)
        if hk == 0.0:
            continue
        kts[k] = knots
        kts[k, j] += hk
        step[k] = hk
        lo[k] = np.searchsorted(u, kts[k, j - p - 1], side="left")
        hi[k] = np.searchsorted(u, kts[k, j + p + 1], side="right")
    work = np.empty((2, p + 1))
    nb2 = np.empty((1, p + 1))
    nb = nb2[0]
    nw = np.empty(p + 1)
    x = np.empty(dim)
    xk = np.empty(dim)
    ne = 2 * (p + 1) + nk
    cols = np.empty(ne, dtype=np.int64)
    jv = np.empty((ne, dim))
    cost = 0.0
    for i in range(m):
        s = find_span(knots, p, u[i])
        basis_funs(knots, p, s, u[i], nb, work)
        s0 = s - p
        if not _rational_point(nb2, 0, p, w, pts, s0, nw, x) > 0:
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
        for c in range(dim):
            r = x[c] - y_data[i, c]
            cost += r * r
            ressum += r
            # P columns of coordinate c
            for a in range(p + 1):
                ca = nk + (s0 + a) * dim + c
                va = nw[a]
                jtr[ca] += va * r
                colsum[ca] += va
                for f in range(e):
                    jtj[ca, cols[f]] += va * jv[f, c]
                    jtj[cols[f], ca] += va * jv[f, c]
                for b in range(p + 1):
                    jtj[ca, nk + (s0 + b) * dim + c] += va * nw[b]
            for f in range(e):
                cf = cols[f]
                vf = jv[f, c]
                jtr[cf] += vf * r
                colsum[cf] += vf
                for g in range(e):
                    jtj[cf, cols[g]] += vf * jv[g, c]
    return cost, jtj, jtr, colsum, ressum


# --------------------------------------------------------------------------------------------
# B-spline fast path: Gram matrix G (n, degree+1) shared by the coordinates (G kron I)
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _gram_point(g, r, s, nv, row, degree, y_data, i, sign):
    p = degree
    dim = y_data.shape[1]
    for a in range(p + 1):
        ja = s - p + a
        na = nv[row, a] * sign
        for c in range(dim):
            r[ja, c] += na * y_data[i, c]
        for b in range(a + 1):
            g[ja, a - b] += na * nv[row, b]


@njit(cache=True, nogil=True)
def band_chol(band):
    """Lower banded Cholesky factor of an SPD band matrix (ridge added if singular)."""
    n, w = band.shape
    bw = w - 1
    big = 0.0
    for i in range(n):
        big = max(big, abs(band[i, 0]))
    low = np.empty((n, w))
    if big == 0.0:
        return low, False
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
            if s <= ridge * 1e-3:
                ok = False
                break
            low[i, 0] = np.sqrt(s)
        if ok:
            return low, True
    return low, False


@njit(cache=True, nogil=True, inline="always")
def _band_subst_col(low, rhs, out):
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


@njit(cache=True, nogil=True)
def band_subst(low, rhs, out):
    """Solve ``L L^T x = rhs`` for every column of ``rhs`` ``(n, d)`` into ``out``."""
    for c in range(rhs.shape[1]):
        _band_subst_col(low, rhs[:, c], out[:, c])


@njit(cache=True, nogil=True)
def evaluate_bspline(knots, degree, u, y_data, spans, vals, y, res):
    """:func:`evaluate` for a B-spline via the Gram matrix; returns ``0`` (``-1`` failed)."""
    p = degree
    m, dim = y_data.shape
    n = knots.shape[0] - p - 1
    basis_rows(knots, p, u, spans, vals)
    g = np.zeros((n, p + 1))
    r = np.zeros((n, dim))
    for i in range(m):
        _gram_point(g, r, spans[i], vals, i, p, y_data, i, 1.0)
    low, ok = band_chol(g)
    if not ok:
        return -1.0
    c = y.reshape((n, dim))
    band_subst(low, r, c)
    for i in range(m):
        s0 = spans[i] - p
        for cc in range(dim):
            acc = 0.0
            for a in range(p + 1):
                acc += vals[i, a] * c[s0 + a, cc]
            res[i, cc] = acc - y_data[i, cc]
    return 0.0


@njit(cache=True, nogil=True)
def jacobian_bspline(knots, degree, u, y_data, free, h, spans, vals, y, res):
    """:func:`jacobian_normal` for a B-spline, exploiting ``J = N Delta + E``.

    Moving knot ``k`` by ``h_k`` changes the coefficients by ``h_k Delta_k`` (a band solve
    with the Gram matrix updated on the knot's support window) and the basis only inside the
    window, where ``E_ik = (N'_i - N_i) c_k / h_k``. Hence
    ``JtJ = Delta^T G Delta + Delta^T F + F^T Delta + E^T E`` with ``F = N^T E``; only window
    entries are visited. Same returns as :func:`jacobian_normal`.
    """
    p = degree
    m, dim = y_data.shape
    n = knots.shape[0] - p - 1
    nk = free.shape[0]
    g = np.zeros((n, p + 1))
    rr = np.zeros((n, dim))
    ntr = np.zeros((n, dim))  # N^T r
    nt1 = np.zeros(n)  # N^T 1
    for i in range(m):
        _gram_point(g, rr, spans[i], vals, i, p, y_data, i, 1.0)
        s0 = spans[i] - p
        for a in range(p + 1):
            nt1[s0 + a] += vals[i, a]
            for c in range(dim):
                ntr[s0 + a, c] += vals[i, a] * res[i, c]
    c0 = y.reshape((n, dim))
    lo = np.zeros(nk, dtype=np.int64)
    hi = np.zeros(nk, dtype=np.int64)
    for k in range(nk):
        j = free[k]
        lo[k] = np.searchsorted(u, min(knots[j - p - 1], knots[j]), side="left")
        hi[k] = np.searchsorted(u, knots[j + p + 1], side="right")
    off = np.zeros(nk + 1, dtype=np.int64)
    for k in range(nk):
        off[k + 1] = off[k] + hi[k] - lo[k]
    e_val = np.zeros((off[nk], dim))
    delta = np.zeros((nk, n, dim))
    fmat = np.zeros((nk, n, dim))  # F_k = N^T E_k
    ok = np.zeros(nk, dtype=np.bool_)
    wmax = 0
    for k in range(nk):
        wmax = max(wmax, hi[k] - lo[k])
    wsp = np.empty(wmax, dtype=np.int64)
    wv = np.empty((max(wmax, 1), p + 1))
    work = np.empty((2, p + 1))
    ck = np.empty((n, dim))
    jtr = np.zeros(nk)
    colsum = np.zeros(nk)
    n_solves = 0
    for k in range(nk):
        j = free[k]
        hk = _fd_step(knots, j, h[k])
        if hk == 0.0:
            continue
        kn = knots.copy()
        kn[j] += hk
        g2 = g.copy()
        r2 = rr.copy()
        for ii in range(lo[k], hi[k]):
            w = ii - lo[k]
            _gram_point(g2, r2, spans[ii], vals, ii, p, y_data, ii, -1.0)
            s = find_span(kn, p, u[ii])
            wsp[w] = s
            basis_funs(kn, p, s, u[ii], wv[w], work)
            _gram_point(g2, r2, s, wv, w, p, y_data, ii, 1.0)
        low, good = band_chol(g2)
        n_solves += 1
        if not good:
            continue
        band_subst(low, r2, ck)
        ok[k] = True
        inv = 1.0 / hk
        for a in range(n):
            for c in range(dim):
                delta[k, a, c] = (ck[a, c] - c0[a, c]) * inv
        for ii in range(lo[k], hi[k]):
            w = ii - lo[k]
            s_new = wsp[w] - p
            s_old = spans[ii] - p
            for c in range(dim):
                v = 0.0
                for a in range(p + 1):
                    v += wv[w, a] * ck[s_new + a, c] - vals[ii, a] * ck[s_old + a, c]
                v *= inv
                e_val[off[k] + w, c] = v
                jtr[k] += v * res[ii, c]
                colsum[k] += v
                for a in range(p + 1):
                    fmat[k, s_old + a, c] += vals[ii, a] * v
    # assemble JtJ, Jtr, colsum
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
    return jtj, jtr, colsum, n_solves


@njit(cache=True, nogil=True)
def polish_lm(spans, vals, degree, v0, n, y_data, log_wmax, max_iter):
    """Levenberg-Marquardt on ``(P, log w)`` for the true NURBS residual (compiled loop).

    ``v0`` ``(n*(dim+1),)``: control points (row-major) then log-weights. Marquardt scaling;
    the damping ``mu`` grows by ``nu`` (doubling ``nu``) until a step lowers the cost or
    ``nu >= 2**30``; a trial point's log-weights are centred and clipped to ``+-log_wmax``.
    Stops when the relative decrease is below ``1e-14``, the cost below ``1e-30``, no step is
    accepted, or after ``max_iter`` steps. Returns ``(v, cost)``; the cost never increases.
    """
    dim = y_data.shape[1]
    w0 = n * dim
    nv = v0.shape[0]
    v = v0.copy()
    cost, hmat, grad, _ = polish_normal(spans, vals, degree, v[:w0].reshape(n, dim),
                                        np.ascontiguousarray(v[w0:]), y_data, True)
    mu = 1e-6
    nu = 2.0
    vn = np.empty(nv)
    for _ in range(max_iter):
        dmax = 0.0
        for r in range(nv):
            dmax = max(dmax, hmat[r, r])
        floor = 1e-12 * max(dmax, 1e-300)
        accepted = False
        cn = np.inf
        while nu < 2.0**30:
            a = hmat.copy()
            for r in range(nv):
                a[r, r] += mu * max(hmat[r, r], floor)
            ok = True
            step = np.zeros(nv)
            try:
                step = np.linalg.solve(a, -grad)
            except Exception:  # numba: a generic error on a singular a
                ok = False
            if ok:
                for r in range(nv):
                    vn[r] = v[r] + step[r]
                mean = 0.0
                for r in range(w0, nv):
                    mean += vn[r]
                mean /= nv - w0
                for r in range(w0, nv):
                    vn[r] = min(max(vn[r] - mean, -log_wmax), log_wmax)
                if np.all(np.isfinite(vn)):
                    cn = polish_normal(spans, vals, degree, vn[:w0].reshape(n, dim),
                                       np.ascontiguousarray(vn[w0:]), y_data, False)[0]
                    if np.isfinite(cn) and cn < cost:
                        mu = max(mu / 3.0, 1e-12)
                        nu = 2.0
                        accepted = True
                        break
            mu *= nu
            nu *= 2.0
        if not accepted:
            break
        done = cost - cn <= 1e-14 * cost or cn <= 1e-30
        v[:] = vn
        cost, hmat, grad, _ = polish_normal(spans, vals, degree, v[:w0].reshape(n, dim),
                                            np.ascontiguousarray(v[w0:]), y_data, True)
        if done:
            break
    return v, cost
