"""Compiled kernels of the surface fit (numba): fixed-knot solves on tensor-product knots, the
knot Jacobian column by column, and the three pumps (knot search, polish, joint refinement).

Private, trusted path (inputs validated by :mod:`knotlab.fitting.surface`). The basis comes from
the one basis evaluator (:func:`knotlab.fitting._kernels.basis_rows`), the band algebra,
Elsässer's lambda loop (``_solve``), the block layout (``add_block``) and the true residual's
row accumulation (``add_residual_row``) from the curve's kernels (:mod:`._kernels`), the
Levenberg-Marquardt steps from the one engine (:mod:`._lm`).

Layout
------
A :class:`Layout` holds the *tables* of distinct parameters, ``ut (mu,)`` and ``vt (mv,)``
(sorted, in [0, 1]), the table rows ``iu[k], iv[k]`` of each point ``k`` and the points grouped
by u row: row ``i`` holds ``order_u[ptr_u[i]:ptr_u[i+1]]``. Gridded data (``mu x mv`` points,
``k = i mv + j``) and scattered data (about one point per row) share it. The basis is evaluated
on the tables (``mu + mv`` rows for a grid, never per point), and no design matrix is formed:
a point's tensor-product row is the outer product of its two table rows.

Normal equations, the Kronecker way
-----------------------------------
Basis function ``(a, b)`` is unknown block ``g = a nbv + b``; ``q`` unknowns per block
(``dim`` for a B-spline, ``dim + 1`` homogeneous ``(w P, w)`` for a NURBS). Every matrix is
``sum_k (N_u N_u^T)(u_k) (x) (N_v N_v^T)(v_k) (x) Z_k``, so it is summed per u row first,
``T_i = sum_{k in row i} (N_v N_v^T)(v_k) (x) Z_k`` (a band over the row's v range), then spread
with the row's u basis: ``A = sum_i (N_u N_u^T)(u_i) (x) T_i``. A grid row of ``mv`` points costs
``mv (pv+1)^2 q^2 / 2`` plus one spread, instead of ``mv (pu+1)^2 (pv+1)^2 q^2 / 2``. Rows of
fewer than :data:`ROW_SUMS` points (scattered data) are summed per knot cell instead: the
points of a cell share their basis functions, so a small dense local matrix takes contiguous
rank-one updates and is added to the band once per cell. Matrices
are symmetric bands stored lower (``band[r, k] = M[r, r - k]``, the curve's layout), half
bandwidth ``pu nbv + pv`` blocks.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from . import _kernels as FK
from . import _lm as L

SOLVES, WORK = FK.SOLVES, FK.WORK
LAM, TL, SSUM = FK.LAM, FK.TL, FK.SSUM
COL = 0  # ws.ic: the next Jacobian column to compute
#: small helpers: no compiled function of their own (these kernels allocate their scratch:
#: reference counting on, as in every decorator here)
_INLINE = L._INLINE_NRT
#: a u row with at least this many points is summed first (T_i), fewer are added directly
ROW_SUMS = 3


class Layout(NamedTuple):
    """Where the points sit in the parameter tables (module docstring)."""

    ut: np.ndarray
    vt: np.ndarray
    iu: np.ndarray
    iv: np.ndarray
    order_u: np.ndarray
    ptr_u: np.ndarray


class Basis(NamedTuple):
    """Spans and non-zero basis values on the two tables: ``su (mu,), bu (mu, pu + 1)``,
    ``sv (mv,), bv (mv, pv + 1)``."""

    su: np.ndarray
    bu: np.ndarray
    sv: np.ndarray
    bv: np.ndarray


# --------------------------------------------------------------------------------------------
# fixed knots: assembly per u row, then spread (the Kronecker structure)
# --------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _v_range(bs, pv, lay, k0, k1):
    """The v basis functions ``[lo, hi]`` that the points ``order_u[k0:k1]`` touch."""
    lo = bs.sv[lay.iv[lay.order_u[k0]]]
    hi = lo
    for kk in range(k0, k1):
        s = bs.sv[lay.iv[lay.order_u[kk]]]
        lo = min(lo, s)
        hi = max(hi, s)
    return lo - pv, hi


@njit(**L._HELPER_NRT)
def _cells(bs, pu, pv, nbu, nbv, lay):
    """The points of rows with fewer than :data:`ROW_SUMS` points, grouped by knot cell
    (pair of non-empty spans): cell ``c`` holds ``pts[ptr[c]:ptr[c+1]]`` (a counting sort)."""
    ncv = nbv - pv
    ncell = (nbu - pu) * ncv
    count = np.zeros(ncell + 1, dtype=np.int64)
    cell = np.empty(lay.iu.shape[0], dtype=np.int64)
    FK._fill(cell, -1)
    for i in range(lay.ptr_u.shape[0] - 1):
        k0, k1 = lay.ptr_u[i], lay.ptr_u[i + 1]
        if k1 - k0 >= ROW_SUMS:
            continue
        cu = bs.su[i] - pu
        for kk in range(k0, k1):
            k = lay.order_u[kk]
            c = cu * ncv + bs.sv[lay.iv[k]] - pv
            cell[k] = c
            count[c + 1] += 1
    for c in range(ncell):
        count[c + 1] += count[c]
    pts = np.empty(count[ncell], dtype=np.int64)
    fill = np.empty(ncell, dtype=np.int64)
    for c in range(ncell):
        fill[c] = count[c]
    for k in range(cell.shape[0]):
        if cell[k] >= 0:
            pts[fill[cell[k]]] = k
            fill[cell[k]] += 1
    return pts, count


@njit(**L._HELPER_NRT)
def _assemble_bspline(bs, pu, pv, nbu, nbv, lay, y_data):
    """Gram band ``(nb, bw + 1)`` and right-hand sides ``N^T y`` ``(nb, dim)``."""
    dim = y_data.shape[1]
    bw = pu * nbv + pv
    g = np.zeros((nbu * nbv, bw + 1))
    r = np.zeros((nbu * nbv, dim))
    tb = np.zeros((nbv, pv + 1))
    ty = np.zeros((nbv, dim))
    for i in range(lay.ptr_u.shape[0] - 1):
        k0, k1 = lay.ptr_u[i], lay.ptr_u[i + 1]
        if k1 - k0 < ROW_SUMS:
            continue
        blo, bhi = _v_range(bs, pv, lay, k0, k1)
        for b in range(blo, bhi + 1):
            for d in range(pv + 1):
                tb[b, d] = 0.0
            for c in range(dim):
                ty[b, c] = 0.0
        for kk in range(k0, k1):  # T_i: this row's points, v basis only
            k = lay.order_u[kk]
            j = lay.iv[k]
            s = bs.sv[j] - pv
            for a in range(pv + 1):
                na = bs.bv[j, a]
                for c in range(dim):
                    ty[s + a, c] += na * y_data[k, c]
                for a2 in range(a + 1):
                    tb[s + a, a - a2] += na * bs.bv[j, a2]
        s_u = bs.su[i] - pu
        for a in range(pu + 1):  # spread with the row's u basis
            ga = (s_u + a) * nbv
            wa = bs.bu[i, a]
            for b in range(blo, bhi + 1):
                for c in range(dim):
                    r[ga + b, c] += wa * ty[b, c]
            for a2 in range(a + 1):
                du = (a - a2) * nbv
                w = wa * bs.bu[i, a2]
                for b in range(blo, bhi + 1):
                    for d in range(min(pv, b - blo) + 1):
                        t = w * tb[b, d]
                        g[ga + b, du + d] += t
                        if d > 0 and a2 < a:  # the mirrored v pair (b - d, b)
                            g[ga + b - d, du - d] += t
    # the other points cell by cell: a local Gram and right-hand side, then one scatter
    pts, ptr = _cells(bs, pu, pv, nbu, nbv, lay)
    ne = (pu + 1) * (pv + 1)
    idx = np.empty(ne, dtype=np.int64)
    nb = np.empty(ne)
    gram = np.empty((ne, ne))
    ry = np.empty((ne, dim))
    for c in range(ptr.shape[0] - 1):
        if ptr[c] == ptr[c + 1]:
            continue
        FK._fill(gram, 0.0)
        FK._fill(ry, 0.0)
        for kk in range(ptr[c], ptr[c + 1]):
            k = pts[kk]
            _tensor_row(bs, pu, pv, nbv, lay.iu[k], lay.iv[k], idx, nb)
            for e in range(ne):
                ve = nb[e]
                for cc in range(dim):
                    ry[e, cc] += ve * y_data[k, cc]
                for f in range(e + 1):
                    gram[e, f] += ve * nb[f]
        for e in range(ne):  # idx increases with e
            for cc in range(dim):
                r[idx[e], cc] += ry[e, cc]
            for f in range(e + 1):
                g[idx[e], idx[e] - idx[f]] += gram[e, f]
    return g, r


@njit(**L._HELPER_NRT)
def _assemble_nurbs(bs, pu, pv, nbu, nbv, lay, f_data):
    """Elsässer's bands ``A``, ``B`` ``(nb q, (bw + 1) q)`` and right-hand side ``r``.

    ``f_data`` ``(m, q)``: the factors of the per-point blocks ``Z_k = I - f_k f_k^T``
    (:func:`knotlab.fitting._core.elsasser_factors`). A grid row sums
    ``T_i = sum (N_v N_v^T) (x) Z_k`` first; other points are summed cell by cell as
    ``Gram (x) I - sum g g^T``, ``g = N (x) f_k`` (contiguous rank-one updates).
    """
    q = f_data.shape[1]
    bw = pu * nbv + pv
    nq = nbu * nbv * q
    p1 = pv + 1
    a_band = np.zeros((nq, (bw + 1) * q))
    b_band = np.zeros((nq, (bw + 1) * q))
    rhs = np.zeros(nq)
    tz = np.zeros((nbv * p1, q, q))  # T_i: block (b, b - d) at b (pv + 1) + d
    tb = np.zeros(nbv * p1)
    t1 = np.zeros(nbv)
    for i in range(lay.ptr_u.shape[0] - 1):
        k0, k1 = lay.ptr_u[i], lay.ptr_u[i + 1]
        if k1 - k0 < ROW_SUMS:
            continue
        blo, bhi = _v_range(bs, pv, lay, k0, k1)
        for t in range(blo * p1, (bhi + 1) * p1):
            tb[t] = 0.0
            for c1 in range(q):
                for c2 in range(q):
                    tz[t, c1, c2] = 0.0
        for b in range(blo, bhi + 1):
            t1[b] = 0.0
        for kk in range(k0, k1):
            k = lay.order_u[kk]
            j = lay.iv[k]
            s = bs.sv[j] - pv
            for a in range(pv + 1):
                na = bs.bv[j, a]
                t1[s + a] += na
                for a2 in range(a + 1):
                    nn = na * bs.bv[j, a2]
                    t = (s + a) * p1 + a - a2
                    tb[t] += nn
                    for c1 in range(q):
                        fc = nn * f_data[k, c1]
                        for c2 in range(q):
                            tz[t, c1, c2] -= fc * f_data[k, c2]
        for t in range(blo * p1, (bhi + 1) * p1):  # Z = I - f f^T: the identity part
            for c in range(q):
                tz[t, c, c] += tb[t]
        s_u = bs.su[i] - pu
        for a in range(pu + 1):
            ga = (s_u + a) * nbv
            wa = bs.bu[i, a]
            for b in range(blo, bhi + 1):
                rhs[(ga + b) * q + q - 1] += wa * t1[b]
            for a2 in range(a + 1):
                ga2 = (s_u + a2) * nbv
                w = wa * bs.bu[i, a2]
                for b in range(blo, bhi + 1):
                    for d in range(min(pv, b - blo) + 1):
                        t = b * p1 + d
                        wb = w * tb[t]
                        FK.add_block(a_band, b_band, ga + b, ga2 + b - d, w, tz, t, wb, q)
                        if d > 0 and a2 < a:  # the mirrored v pair (b - d, b)
                            FK.add_block(a_band, b_band, ga + b - d, ga2 + b, w, tz, t, wb, q)
    # the other points cell by cell
    pts, ptr = _cells(bs, pu, pv, nbu, nbv, lay)
    ne = (pu + 1) * p1
    nr = ne * q
    idx = np.empty(ne, dtype=np.int64)
    nb = np.empty(ne)
    gv = np.empty(nr)
    gg = np.empty((nr, nr))
    gram = np.empty((ne, ne))
    r1 = np.empty(ne)
    blk = np.empty((1, q, q))
    for c in range(ptr.shape[0] - 1):
        if ptr[c] == ptr[c + 1]:
            continue
        FK._fill(gg, 0.0)
        FK._fill(gram, 0.0)
        FK._fill(r1, 0.0)
        for kk in range(ptr[c], ptr[c + 1]):
            k = pts[kk]
            _tensor_row(bs, pu, pv, nbv, lay.iu[k], lay.iv[k], idx, nb)
            for e in range(ne):
                ve = nb[e]
                r1[e] += ve
                for f in range(e + 1):
                    gram[e, f] += ve * nb[f]
                for c1 in range(q):
                    gv[e * q + c1] = ve * f_data[k, c1]
            for ra in range(nr):
                ga = gv[ra]
                for sb in range(ra + 1):
                    gg[ra, sb] += ga * gv[sb]
        for e in range(ne):  # idx increases with e
            rhs[idx[e] * q + q - 1] += r1[e]
            for f in range(e + 1):
                for c1 in range(q):
                    for c2 in range(q):
                        blk[0, c1, c2] = -gg[e * q + c1, f * q + c2] if e > f or c2 <= c1 \
                            else 0.0
                    blk[0, c1, c1] += gram[e, f]
                FK.add_block(a_band, b_band, idx[e], idx[f], 1.0, blk, 0, gram[e, f], q)
    return a_band, b_band, rhs


@njit(**_INLINE)
def _net_point(bs, pu, pv, nbv, i, j, coef, q, acc):
    """``sum_ab N_a(u_i) N_b(v_j) coef[a, b, :]`` into ``acc`` ``(q,)``."""
    for c in range(q):
        acc[c] = 0.0
    s_u = bs.su[i] - pu
    s_v = bs.sv[j] - pv
    for a in range(pu + 1):
        nua = bs.bu[i, a]
        base = ((s_u + a) * nbv + s_v) * q
        for b in range(pv + 1):
            nn = nua * bs.bv[j, b]
            off = base + b * q
            for c in range(q):
                acc[c] += nn * coef[off + c]


@njit(**L._HELPER_NRT)
def residuals(bs, pu, pv, nbv, lay, y_data, coef, rational, res):
    """``res[k] = S(u_k, v_k) - y_k`` for coefficients ``coef`` (homogeneous if ``rational``);
    returns ``False`` if a rational point has a weight sum that is not positive."""
    m, dim = y_data.shape
    q = dim + 1 if rational else dim
    acc = np.empty(q)
    ok = True
    for k in range(m):
        _net_point(bs, pu, pv, nbv, lay.iu[k], lay.iv[k], coef, q, acc)
        if rational:
            if not acc[dim] > 0:
                ok = False
            inv = 1.0 / acc[dim]
            for c in range(dim):
                res[k, c] = acc[c] * inv - y_data[k, c]
        else:
            for c in range(dim):
                res[k, c] = acc[c] - y_data[k, c]
    return ok


@njit(**L._ENTRY_NRT)
def solve(bs, pu, pv, nbu, nbv, lay, y_data, f_data, lam0, wtol, coef, res):
    """Least-squares coefficients and residuals on the basis tables ``bs``.

    B-spline (``f_data`` empty, ``(0, q)``): the Gram solve; NURBS: Elsässer's
    ``(A + lambda B) y = lambda r`` with positive weights (``lambda`` from ``lam0`` up). Returns
    ``lambda`` (0 for a B-spline), ``-1`` if the solve failed.
    """
    if f_data.shape[0] == 0:  # a runtime branch: one compiled kernel for both kinds
        g, r = _assemble_bspline(bs, pu, pv, nbu, nbv, lay, y_data)
        # the curve's solve: G c = r per coordinate (r flat, point-major as coef)
        if FK._solve(g, g, r.reshape(r.size), y_data.shape[1], False, 0.0, 0.0, coef,
                     np.empty(g.shape), g, np.empty(g.shape[0])) < 0:
            return -1.0
        residuals(bs, pu, pv, nbv, lay, y_data, coef, False, res)
        return 0.0
    a_band, b_band, rhs = _assemble_nurbs(bs, pu, pv, nbu, nbv, lay, f_data)
    lam = FK._solve(a_band, b_band, rhs, f_data.shape[1], True, lam0, wtol, coef,
                    np.empty(a_band.shape), np.empty(a_band.shape), np.empty(rhs.shape[0]))
    if lam >= 0:
        residuals(bs, pu, pv, nbv, lay, y_data, coef, True, res)
    return lam


@njit(**L._ENTRY_NRT)
def lambda0(bs, pu, pv, nbu, nbv, lay, f_data, lam_rel):
    """Elsässer's starting ``lambda``: ``lam_rel * trace(A) / trace(B)`` on the tables ``bs``."""
    a_band, b_band, _ = _assemble_nurbs(bs, pu, pv, nbu, nbv, lay, f_data)
    ta = 0.0
    tb = 0.0
    for r in range(a_band.shape[0]):
        ta += a_band[r, 0]
        tb += b_band[r, 0]
    return lam_rel * ta / max(tb, 1e-300)


@njit(**L._ENTRY_NRT)
def surface_residuals(ku, pu, kv, pv, lay, y_data, coef, rational, res):
    """:func:`residuals` on the knot vectors ``ku, kv`` (the basis evaluated here)."""
    bs = Basis(np.empty(lay.ut.shape[0], np.int64), np.empty((lay.ut.shape[0], pu + 1)),
               np.empty(lay.vt.shape[0], np.int64), np.empty((lay.vt.shape[0], pv + 1)))
    work = np.empty((2, max(pu, pv) + 1))
    FK.basis_rows(ku, pu, lay.ut, bs.su, bs.bu, work)
    FK.basis_rows(kv, pv, lay.vt, bs.sv, bs.bv, work)
    return residuals(bs, pu, pv, kv.shape[0] - pv - 1, lay, y_data, coef, rational, res)


# --------------------------------------------------------------------------------------------
# the knot search (variable projection): one pump, the Jacobian one column per solve
# --------------------------------------------------------------------------------------------
class Workspace(NamedTuple):
    """The knot pump's buffers at the last point evaluated (so a run resumes where it stopped).

    ``ku, kv`` full knot vectors; ``bs`` their basis tables, ``bs2`` scratch tables of a moved
    knot; ``coef, res`` (``coef2, res2``) coefficients and residuals of the point (of a moved
    knot); ``jac`` ``(nk, m dim)`` the Jacobian columns computed so far; ``zu, zv`` Jupp's
    variables, ``theta_u, theta_v`` the interior knots, ``theta`` both; ``gaps_*``, ``tg_*``
    (grad Tail in the knots), ``dm_*`` (d knots / d variables), ``tv_*`` (grad Tail in the
    variables) per direction; ``dmat``, ``tgrad_vars`` both directions; ``sc`` floats
    (lambda, Tail, residual sum), ``ic`` ints (next column), ``cnt`` the search's counter
    (solves, work, ...), ``work`` basis scratch ``(2, max degree + 1)``.
    """

    ku: np.ndarray
    kv: np.ndarray
    bs: Basis
    bs2: Basis
    coef: np.ndarray
    res: np.ndarray
    coef2: np.ndarray
    res2: np.ndarray
    jac: np.ndarray
    zu: np.ndarray
    zv: np.ndarray
    theta_u: np.ndarray
    theta_v: np.ndarray
    theta: np.ndarray
    gaps_u: np.ndarray
    gaps_v: np.ndarray
    tg_u: np.ndarray
    tg_v: np.ndarray
    dm_u: np.ndarray
    dm_v: np.ndarray
    tv_u: np.ndarray
    tv_v: np.ndarray
    dmat: np.ndarray
    tgrad_vars: np.ndarray
    sc: np.ndarray
    ic: np.ndarray
    cnt: np.ndarray
    work: np.ndarray


@njit(**_INLINE)
def set_knots(x, ws, pu, pv, lay):
    """Knots and basis tables at Jupp's variables ``x = (z_u, z_v)``; returns Tail (both
    directions' gaps, gradients into ``ws.tg_u, ws.tg_v``), given ``eps`` in ``ws.sc``."""
    nku = ws.zu.shape[0]
    for j in range(nku):
        ws.zu[j] = x[j]
    for j in range(ws.zv.shape[0]):
        ws.zv[j] = x[nku + j]
    L.jupp_to_knots(ws.zu, ws.theta_u, ws.gaps_u)
    L.jupp_to_knots(ws.zv, ws.theta_v, ws.gaps_v)
    for j in range(nku):
        ws.ku[pu + 1 + j] = ws.theta_u[j]
        ws.theta[j] = ws.theta_u[j]
    for j in range(ws.zv.shape[0]):
        ws.kv[pv + 1 + j] = ws.theta_v[j]
        ws.theta[nku + j] = ws.theta_v[j]
    FK.basis_rows(ws.ku, pu, lay.ut, ws.bs.su, ws.bs.bu, ws.work)
    FK.basis_rows(ws.kv, pv, lay.vt, ws.bs.sv, ws.bs.bv, ws.work)


@njit(**_INLINE)
def _knot_column(col, ws, pu, pv, lay, y_data, f_data, h):
    """Jacobian column ``col`` (a u knot, then the v knots) by a forward difference: the knot
    moves by ``h`` (sign chosen to keep the order), its direction's table is evaluated again,
    the system solved at the point's ``lambda``. A column whose solve failed is zero."""
    nku = ws.theta_u.shape[0]
    m, dim = y_data.shape
    in_u = col < nku
    kn = ws.ku if in_u else ws.kv
    p = pu if in_u else pv
    j = p + 1 + (col if in_u else col - nku)
    hk = FK._fd_step(kn, j, h)
    jc = ws.jac[col]
    FK._fill(jc, 0.0)
    if hk == 0.0:
        return
    old = kn[j]
    kn[j] = old + hk
    if in_u:
        FK.basis_rows(kn, p, lay.ut, ws.bs2.su, ws.bs2.bu, ws.work)
        bs = Basis(ws.bs2.su, ws.bs2.bu, ws.bs.sv, ws.bs.bv)
    else:
        FK.basis_rows(kn, p, lay.vt, ws.bs2.sv, ws.bs2.bv, ws.work)
        bs = Basis(ws.bs.su, ws.bs.bu, ws.bs2.sv, ws.bs2.bv)
    kn[j] = old
    nbu = ws.ku.shape[0] - pu - 1
    nbv = ws.kv.shape[0] - pv - 1
    if solve(bs, pu, pv, nbu, nbv, lay, y_data, f_data, ws.sc[LAM], 0.0, ws.coef2,
             ws.res2) < 0:
        return
    inv = 1.0 / hk
    for k in range(m):
        for c in range(dim):
            jc[k * dim + c] = (ws.res2[k, c] - ws.res[k, c]) * inv


@njit(**_INLINE)
def _knot_normal(st, ws, alpha, n_res):
    """The penalised normal equations from the Jacobian columns (both directions' chains)."""
    nk = ws.jac.shape[0]
    r = ws.res.reshape(ws.res.size)
    jtj = np.zeros((nk, nk))
    jtr = np.zeros(nk)
    colsum = np.zeros(nk)
    for a in range(nk):
        ja = ws.jac[a]
        s_r = 0.0
        s_1 = 0.0
        for t in range(r.shape[0]):
            s_r += ja[t] * r[t]
            s_1 += ja[t]
        jtr[a] = s_r
        colsum[a] = s_1
        for b in range(a + 1):
            jb = ws.jac[b]
            s = 0.0
            for t in range(r.shape[0]):
                s += ja[t] * jb[t]
            jtj[a, b] = s
            jtj[b, a] = s
    _chains(ws)
    L.normal_equations(st, jtj, jtr, colsum, ws.sc[SSUM], st.f[L.RSS], n_res, ws.dmat,
                       ws.sc[TL], ws.tgrad_vars, alpha)


@njit(**L._ENTRY_NRT)
def run_knots(st, ws, rec, lay, y_data, f_data, pu, pv, alpha, eps, lam0, wtol, h, max_solves,
              w_solve, w_normal, budget):
    """Levenberg-Marquardt over both knot vectors (Jupp's log gaps) for ``budget`` work units.

    Residuals ``S + alpha (Tail_u + Tail_v)`` (eq. 17/18 in both directions) of the
    coefficients :func:`solve` gives. A cost is one solve; the normal equations are one solve
    per knot (:func:`_knot_column`, one per loop turn, so a chunk ends after at most one solve
    more than ``budget``) and then their assembly. Stops when the run ends, after
    ``max_solves`` solves in all (``BUDGET``), when ``rec`` is full, or once ``budget`` work
    units were spent in this call (a later call resumes exactly).
    """
    m, dim = y_data.shape
    nk = ws.jac.shape[0]
    nbu = ws.ku.shape[0] - pu - 1
    nbv = ws.kv.shape[0] - pv - 1
    n_res = m * dim
    sc, cnt = ws.sc, ws.cnt
    spent = np.int64(0)
    while spent < budget:
        status = st.i[L.STATUS]
        if status != L.NEED_COST and status != L.NEED_NORMAL:
            break
        if cnt[SOLVES] >= max_solves:
            st.i[L.STATUS] = L.BUDGET
            break
        if status == L.NEED_COST:
            set_knots(st.trial, ws, pu, pv, lay)
            lam = solve(ws.bs, pu, pv, nbu, nbv, lay, y_data, f_data, lam0, wtol, ws.coef,
                        ws.res)
            cnt[SOLVES] += 1
            cnt[WORK] += w_solve
            spent += w_solve
            ws.ic[COL] = 0
            cost = np.inf
            rss = np.inf
            tl = 0.0
            ssum = 0.0
            if lam >= 0:
                rss, ssum = FK.residual_sums(ws.res)
                tl = L.tail(ws.theta_u, eps, ws.tg_u) + L.tail(ws.theta_v, eps, ws.tg_v)
                cost = L.penalised_cost(rss, ssum, n_res, tl, alpha)
            if L.lm_take_cost(st, cost, rss):
                sc[LAM], sc[TL], sc[SSUM] = lam, tl, ssum
                if FK._record(rec, ws.theta, ws.coef, rss, cnt):
                    break
        elif ws.ic[COL] < nk:
            _knot_column(ws.ic[COL], ws, pu, pv, lay, y_data, f_data, h)
            ws.ic[COL] += 1
            cnt[SOLVES] += 1
            cnt[WORK] += w_solve
            spent += w_solve
        else:
            _knot_normal(st, ws, alpha, n_res)
            cnt[WORK] += w_normal
            spent += w_normal
            ws.ic[COL] = 0
            L.lm_take_normal(st)


# --------------------------------------------------------------------------------------------
# NURBS on the true residual: the polish (P, log w) and the joint refinement (+ knots)
# --------------------------------------------------------------------------------------------
@njit(**_INLINE)
def _tensor_row(bs, pu, pv, nbv, i, j, idx, nb):
    """The point's non-zero tensor-product basis: blocks ``idx`` and values ``nb``."""
    s_u = bs.su[i] - pu
    s_v = bs.sv[j] - pv
    e = 0
    for a in range(pu + 1):
        base = (s_u + a) * nbv + s_v
        for b in range(pv + 1):
            idx[e] = base + b
            nb[e] = bs.bu[i, a] * bs.bv[j, b]
            e += 1


@njit(**_INLINE)
def _rational_row(nb, idx, w, pts, nw, x):
    """The NURBS point ``x`` from a basis row; ``nw`` the rational basis ``nb w / W``.
    Returns the weight sum ``W`` (if not positive, ``nw`` and ``x`` are incomplete)."""
    big_w = 0.0
    for e in range(nb.shape[0]):
        nw[e] = nb[e] * w[idx[e]]
        big_w += nw[e]
    if big_w > 0:
        for e in range(nb.shape[0]):
            nw[e] /= big_w
        for c in range(x.shape[0]):
            acc = 0.0
            for e in range(nb.shape[0]):
                acc += nw[e] * pts[idx[e], c]
            x[c] = acc
    return big_w


@njit(**L._HELPER_NRT)
def _moved_tables(kn, p, t, h, spans, vals, lo, hi, step, work):
    """For each interior knot ``r``: the basis on the table ``t`` with that knot moved by a
    forward-difference step (``step[r]``, 0 if none keeps the order) into ``spans[r], vals[r]``,
    and the table rows ``[lo[r], hi[r])`` whose basis it changes."""
    kt = np.empty(kn.shape[0])
    FK._copy(kt, kn)
    for r in range(step.shape[0]):
        j = p + 1 + r
        hk = FK._fd_step(kn, j, h)
        step[r] = hk
        lo[r] = 0
        hi[r] = 0
        if hk == 0.0:
            continue
        kt[j] = kn[j] + hk
        FK.basis_rows(kt, p, t, spans[r], vals[r], work)
        lo[r] = FK._first_at_least(t, kt[j - p - 1])
        hi[r] = FK._first_above(t, kt[j + p + 1])
        kt[j] = kn[j]


@njit(**L._HELPER_NRT)
def true_normal(ws, pu, pv, lay, n_free, h, pts, logw, y_data, want_jac):
    """Cost ``sum |S(u_k, v_k) - y_k|^2`` of the NURBS ``(knots, P, w = exp(logw))`` and, if
    ``want_jac``, ``JtJ``, ``Jtr``, column sums and residual sum of its residuals.

    Columns: the ``n_free`` interior knots (u, then v; 0 for the polish, whose knots are fixed),
    ``P[g, c]`` at ``n_free + g dim + c``, ``log w[g]`` at ``n_free + n dim + g``. Knot columns
    are forward differences (step ``h``) over the table rows the moved knot changes; the others
    are analytic. ``cost`` is ``inf`` if a weight sum is not positive.
    """
    m, dim = y_data.shape
    n = pts.shape[0]
    bs = ws.bs
    nbv = ws.kv.shape[0] - pv - 1
    nku = ws.theta_u.shape[0] if n_free > 0 else 0
    nkv = n_free - nku
    nvar = n_free + n * (dim + 1) if want_jac else 1
    w = np.exp(logw)
    jtj = np.zeros((nvar, nvar))
    jtr = np.zeros(nvar)
    colsum = np.zeros(nvar)
    mu, mv = lay.ut.shape[0], lay.vt.shape[0]
    nmu = nku if want_jac else 0
    nmv = nkv if want_jac else 0
    su_k = np.empty((nmu, mu), dtype=np.int64)
    bu_k = np.empty((nmu, mu, pu + 1))
    sv_k = np.empty((nmv, mv), dtype=np.int64)
    bv_k = np.empty((nmv, mv, pv + 1))
    lo = np.zeros(nmu + nmv, dtype=np.int64)
    hi = np.zeros(nmu + nmv, dtype=np.int64)
    step = np.zeros(nmu + nmv)
    if nmu + nmv > 0:
        _moved_tables(ws.ku, pu, lay.ut, h, su_k, bu_k, lo[:nmu], hi[:nmu], step[:nmu],
                      ws.work)
        _moved_tables(ws.kv, pv, lay.vt, h, sv_k, bv_k, lo[nmu:], hi[nmu:], step[nmu:],
                      ws.work)
    ne = (pu + 1) * (pv + 1)
    idx = np.empty(ne, dtype=np.int64)
    nb = np.empty(ne)
    nw = np.empty(ne)
    nw2 = np.empty(ne)
    pbase = np.empty(ne, dtype=np.int64)
    x = np.empty(dim)
    xk = np.empty(dim)
    cols = np.empty(ne + nmu + nmv, dtype=np.int64)
    jv = np.empty((ne + nmu + nmv, dim))
    cost = 0.0
    ressum = 0.0
    for k in range(m):
        i, j = lay.iu[k], lay.iv[k]
        _tensor_row(bs, pu, pv, nbv, i, j, idx, nb)
        if not _rational_row(nb, idx, w, pts, nw, x) > 0:
            return np.inf, jtj, jtr, colsum, 0.0
        if not want_jac:
            for c in range(dim):
                r = x[c] - y_data[k, c]
                cost += r * r
                ressum += r
            continue
        e = np.int64(0)  # not ``0``: a Literal[int](0) would compile add_residual_row twice
        for a in range(ne):  # log-weight columns
            g = idx[a]
            pbase[a] = n_free + g * dim
            cols[e] = n_free + n * dim + g
            for c in range(dim):
                jv[e, c] = nw[a] * (pts[g, c] - x[c])
            e += 1
        for r in range(nmu + nmv):  # knot columns whose move changes this point's basis
            in_u = r < nmu
            if step[r] == 0.0 or not (lo[r] <= (i if in_u else j) < hi[r]):
                continue
            if in_u:
                bk = Basis(su_k[r], bu_k[r], bs.sv, bs.bv)
            else:
                bk = Basis(bs.su, bs.bu, sv_k[r - nmu], bv_k[r - nmu])
            _tensor_row(bk, pu, pv, nbv, i, j, idx, nb)
            _rational_row(nb, idx, w, pts, nw2, xk)
            cols[e] = r
            for c in range(dim):
                jv[e, c] = (xk[c] - x[c]) / step[r]
            e += 1
        for c in range(dim):
            r = x[c] - y_data[k, c]
            cost += r * r
            ressum += r
            FK.add_residual_row(jtj, jtr, colsum, pbase, nw, c, cols, jv, e, r)
    return cost, jtj, jtr, colsum, ressum


@njit(**_INLINE)
def _chains(ws):
    """``d knots / d variables`` (block diagonal) and grad Tail in the variables, both
    directions, into ``ws.dmat`` and ``ws.tgrad_vars``."""
    nku = ws.theta_u.shape[0]
    nkv = ws.theta_v.shape[0]
    L.jupp_chain(ws.gaps_u, ws.tg_u, ws.dm_u, ws.tv_u)
    L.jupp_chain(ws.gaps_v, ws.tg_v, ws.dm_v, ws.tv_v)
    FK._fill(ws.dmat, 0.0)
    for a in range(nku):
        ws.tgrad_vars[a] = ws.tv_u[a]
        for b in range(nku):
            ws.dmat[a, b] = ws.dm_u[a, b]
    for a in range(nkv):
        ws.tgrad_vars[nku + a] = ws.tv_v[a]
        for b in range(nkv):
            ws.dmat[nku + a, nku + b] = ws.dm_v[a, b]


@njit(**L._ENTRY_NRT)
def run_true(st, ws, rec, lay, y_data, pu, pv, n_free, alpha, eps, h, log_wmax, w_cost,
             w_normal, budget):
    """Levenberg-Marquardt on the true residual of the NURBS for ``budget`` work units.

    ``n_free = 0``: the polish, variables ``(P (n dim), log w (n))`` on the knots in ``ws``;
    ``n_free = nk``: the joint refinement, variables ``(z_u, z_v, P, log w)`` (Jupp's log
    gaps first), residuals penalised as in eq. 17 in both directions. Log-weights stay within
    ``log_wmax`` of their mean. With ``rec`` of at least one row, every accepted step is
    recorded (homogeneous coefficients ``(w P, w)``); a pump call ends when ``rec`` is full.
    """
    m, dim = y_data.shape
    n = ws.coef.shape[0] // (dim + 1)
    w0 = n_free + n * dim
    n_res = m * dim
    sc, cnt = ws.sc, ws.cnt
    no_dmat = np.zeros((0, 0))
    no_grad = np.zeros(0)
    spent = np.int64(0)
    while spent < budget:
        status = st.i[L.STATUS]
        if status == L.NEED_COST:
            v = st.trial
            if st.i[L.STARTED]:
                FK._centre_clip(v, w0, log_wmax)
            tl = 0.0
            if n_free > 0:
                set_knots(v, ws, pu, pv, lay)
                tl = L.tail(ws.theta_u, eps, ws.tg_u) + L.tail(ws.theta_v, eps, ws.tg_v)
            rss, _, _, _, ssum = true_normal(ws, pu, pv, lay, n_free, h,
                                             v[n_free:w0].reshape((n, dim)), v[w0:], y_data,
                                             False)
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost
            spent += w_cost
            if L.lm_take_cost(st, L.penalised_cost(rss, ssum, n_res, tl, alpha), rss):
                sc[TL], sc[SSUM] = tl, ssum
                if rec.rss.shape[0] > 0:
                    FK.homogeneous_into(v, n_free, n, dim, ws.coef)
                    if FK._record(rec, ws.theta, ws.coef, rss, cnt):
                        break
        elif status == L.NEED_NORMAL:
            v = st.x
            rss, jtj, jtr, colsum, ressum = true_normal(ws, pu, pv, lay, n_free, h,
                                                        v[n_free:w0].reshape((n, dim)),
                                                        v[w0:], y_data, True)
            cnt[SOLVES] += n_free + 1
            cnt[WORK] += w_normal
            spent += w_normal
            if n_free > 0:
                _chains(ws)
                L.normal_equations(st, jtj, jtr, colsum, ressum, rss, n_res, ws.dmat, sc[TL],
                                   ws.tgrad_vars, alpha)
            else:
                L.normal_equations(st, jtj, jtr, colsum, ressum, rss, n_res, no_dmat, 0.0,
                                   no_grad, 0.0)
            L.lm_take_normal(st)
        else:
            break
