"""Compiled patch energies, full and incremental (numba), private.

Three record classes (see :mod:`knotlab.fairing._metric` for the interface), built by
:func:`knotlab.fairing.energy.build_record`:

* :class:`SurfaceTurning` -- the curvature integral ``Psi``: half the sum of the angles between
  the normals of neighbouring facets of the tessellated mesh. Cached: the basis along each
  direction at the grid, the net contracted along ``v`` (``q``), the grid points, the facet
  normals and every angle.
* :class:`SurfaceIntegral` -- the Gauss integrals (area, Dirichlet, thin plate). Cached: the
  basis derivatives at the Gauss nodes of every span and the integral over every cell.
* :class:`SurfaceDistance` -- the distance to a point (a minimum: always a full evaluation).

Moving a u-knot ``t_K`` changes the patch on the strip ``[t_{K-p}, t_{K+p}] x [v0, v1]``:
only the rows of the grid (the cells) in that strip are recomputed, with the contraction along
``v`` reused as it is. A v-knot move recomputes the columns of the strip across ``u``, the
contraction ``q`` for those columns first. Normals and angles of either move are computed by
the same code as a full evaluation, in memory order (rows outer, the contiguous columns inner:
a v-move's block of columns is read row by row, never along a stride), so both give the very
numbers of a full evaluation; the change of the energy is summed afterwards in a fixed order
(line by line along the moved direction), so it does not depend on the loop order either.
A move touches exactly the lines strictly inside ``(t_{K-p}, t_{K+p})`` (the spans ``K - p ..
K + p - 1`` that depend on ``t_K``), the facets beside them and the angles between those.

Grid points are computed exactly as :func:`knotlab.geometry._kernels.surface_points` computes
them (``Bu @ (Pw @ Bv^T)``, the same order of operations), with three coordinates (zeros beyond
``dim``).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..geometry._kernels import basis_ders_work, find_span
from . import _metric
from ._metric import angle_deg, helper, inlined, value_accept, value_resum, window

LENGTH = 0
APPROX_LENGTH = 1
APPROX_CURVATURE = 2
#: Integrand codes of :class:`SurfaceIntegral` by metric name.
INTEGRANDS = {"length": LENGTH, "approx_length": APPROX_LENGTH,
              "approx_curvature": APPROX_CURVATURE}


class SurfaceTurning(NamedTuple):
    """The curvature integral of a patch (degrees) and its caches.

    ``grid_u`` ``(mu,)``, ``grid_v`` ``(mv,)`` the tessellation; ``span_*``, ``basis_*`` the
    basis at the grid (``(m,)``, ``(m, p + 1)``); ``q`` ``(nu, dim + 1, mv)`` the homogeneous
    net contracted along ``v``; ``points`` ``(mu, mv, 3)``; ``normals`` ``(mu - 1, mv - 1, 3)``
    (cross products of the facets' diagonals); ``turn_u[a, b]`` the angle (degrees) between the
    normals of facets ``(a, b)`` and ``(a + 1, b)``, ``turn_v[a, b]`` between ``(a, b)`` and
    ``(a, b + 1)``, both ``(mu - 1, mv - 1)`` (the last row / column unused). The ``new_*``
    arrays and ``pending`` (direction, first and last changed grid line) hold a proposal;
    ``buf``, ``ndu``, ``sa``, ``left``, ``right`` are basis scratch.
    """

    knots_u: np.ndarray
    degree_u: int
    knots_v: np.ndarray
    degree_v: int
    cpw: np.ndarray
    dim: int
    n_free_u: int
    grid_u: np.ndarray
    grid_v: np.ndarray
    span_u: np.ndarray
    basis_u: np.ndarray
    span_v: np.ndarray
    basis_v: np.ndarray
    q: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    turn_u: np.ndarray
    turn_v: np.ndarray
    new_span_u: np.ndarray
    new_basis_u: np.ndarray
    new_span_v: np.ndarray
    new_basis_v: np.ndarray
    new_q: np.ndarray
    new_points: np.ndarray
    new_normals: np.ndarray
    new_turn_u: np.ndarray
    new_turn_v: np.ndarray
    pending: np.ndarray
    buf: np.ndarray
    ndu: np.ndarray
    sa: np.ndarray
    left: np.ndarray
    right: np.ndarray


class SurfaceIntegral(NamedTuple):
    """A Gauss integral over the patch and its per-cell caches.

    ``code`` one of :data:`INTEGRANDS`; ``coef`` ``(5,)`` the factors of ``|S_u|^2, |S_v|^2,
    |S_uu|^2, |S_uv|^2, |S_vv|^2`` that make the integral invariant under ``u -> a u + b``,
    ``v -> c v + d`` (all 1 on unit-spaced knots); ``ders_u`` ``(nu, n_gauss, 3, pu + 1)`` the
    basis derivatives at the Gauss nodes of span ``s``, ``wts_u`` ``(nu, n_gauss)`` their
    weights (0 on an empty span), the same along ``v``; ``cells`` ``(nu, nv)`` the integral
    over cell ``(s, r)``. The ``new_*`` arrays and ``pending`` (direction, first and last span)
    hold a proposal; the rest is scratch.
    """

    knots_u: np.ndarray
    degree_u: int
    knots_v: np.ndarray
    degree_v: int
    cpw: np.ndarray
    dim: int
    n_free_u: int
    code: int
    coef: np.ndarray
    gx: np.ndarray
    gw: np.ndarray
    ders_u: np.ndarray
    wts_u: np.ndarray
    ders_v: np.ndarray
    wts_v: np.ndarray
    cells: np.ndarray
    new_ders_u: np.ndarray
    new_wts_u: np.ndarray
    new_ders_v: np.ndarray
    new_wts_v: np.ndarray
    new_cells: np.ndarray
    pending: np.ndarray
    h: np.ndarray
    buf: np.ndarray
    ndu: np.ndarray
    sa: np.ndarray
    left: np.ndarray
    right: np.ndarray


class SurfaceDistance(NamedTuple):
    """Distance from ``point`` ``(3,)`` to the patch: the minimum over the grid, refined by
    ``n_refine`` halving steps of a pattern search. ``value`` ``(2,)`` now and pending; the
    rest is scratch (as in :class:`SurfaceTurning`)."""

    knots_u: np.ndarray
    degree_u: int
    knots_v: np.ndarray
    degree_v: int
    cpw: np.ndarray
    dim: int
    n_free_u: int
    grid_u: np.ndarray
    grid_v: np.ndarray
    point: np.ndarray
    n_refine: int
    value: np.ndarray
    span_u: np.ndarray
    basis_u: np.ndarray
    span_v: np.ndarray
    basis_v: np.ndarray
    q: np.ndarray
    points: np.ndarray
    buf: np.ndarray
    ndu: np.ndarray
    sa: np.ndarray
    left: np.ndarray
    right: np.ndarray


# --------------------------------------------------------------------------------------------
# shared by the three
# --------------------------------------------------------------------------------------------
@helper
def _set_free(M, x):
    nfu = M.n_free_u
    for i in range(nfu):
        M.knots_u[M.degree_u + 1 + i] = x[i]
    for i in range(nfu, x.shape[0]):
        M.knots_v[M.degree_v + 1 + i - nfu] = x[i]


@helper
def _reject(M, j, v_old):
    if j < M.n_free_u:
        M.knots_u[M.degree_u + 1 + j] = v_old
    else:
        M.knots_v[M.degree_v + 1 + j - M.n_free_u] = v_old


@inlined
def _move(knots_u, pu, knots_v, pv, n_free_u, j, v):
    """Write free knot ``j`` and return ``(direction, knot index)``."""
    if j < n_free_u:
        k = pu + 1 + j
        knots_u[k] = v
        return 0, k
    k = pv + 1 + j - n_free_u
    knots_v[k] = v
    return 1, k


@helper
def _basis_at(knots, p, grid, i0, i1, spans, basis, buf, ndu, sa, left, right):
    """Spans and basis values at ``grid[i0..i1]`` (as :func:`basis_ders_batch` gives them)."""
    z = np.int64(0)
    for a in range(i0, i1 + 1):
        s = find_span(knots, p, grid[a])
        spans[a] = s
        basis_ders_work(knots, p, s, grid[a], z, buf, ndu, sa, left, right)
        for i in range(p + 1):
            basis[a, i] = buf[0, i]


@helper
def _contract(cpw, pv, span_v, basis_v, b0, b1, q):
    """``q[r, c, b] = sum_j N_j(v_b) cpw[r, span - p + j, c]`` for the columns ``b0..b1`` (each
    sum over ``j`` in order; the sums of the first four components interleaved)."""
    nc = cpw.shape[2]  # dim + 1 >= 2
    for r in range(cpw.shape[0]):
        for b in range(b0, b1 + 1):
            rv = span_v[b] - pv
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            for j in range(pv + 1):
                f = basis_v[b, j]
                s0 += f * cpw[r, rv + j, 0]
                s1 += f * cpw[r, rv + j, 1]
                if nc > 2:
                    s2 += f * cpw[r, rv + j, 2]
                if nc > 3:
                    s3 += f * cpw[r, rv + j, 3]
            q[r, 0, b] = s0
            q[r, 1, b] = s1
            if nc > 2:
                q[r, 2, b] = s2
            if nc > 3:
                q[r, 3, b] = s3
            for c in range(4, nc):  # dim > 3
                acc = 0.0
                for j in range(pv + 1):
                    acc += basis_v[b, j] * cpw[r, rv + j, c]
                q[r, c, b] = acc


@helper
def _grid_points(dim, pu, span_u, basis_u, q, a0, a1, b0, b1, out):
    """Points at the grid rows ``a0..a1`` and columns ``b0..b1`` into ``out`` (the first three
    coordinates; each sum over ``i`` in order, the coordinates' sums interleaved)."""
    for a in range(a0, a1 + 1):
        ru = span_u[a] - pu
        for b in range(b0, b1 + 1):
            w = 0.0
            x = 0.0
            y = 0.0
            z = 0.0
            for i in range(pu + 1):
                f = basis_u[a, i]
                w += f * q[ru + i, dim, b]
                x += f * q[ru + i, 0, b]
                if dim > 1:
                    y += f * q[ru + i, 1, b]
                if dim > 2:
                    z += f * q[ru + i, 2, b]
            inv = 1.0 / w
            out[a, b, 0] = x * inv
            out[a, b, 1] = y * inv if dim > 1 else 0.0
            out[a, b, 2] = z * inv if dim > 2 else 0.0


@helper
def _all_points(knots_u, pu, grid_u, span_u, basis_u, knots_v, pv, grid_v, span_v, basis_v,
                cpw, dim, q, points, buf, ndu, sa, left, right):
    """Basis, contraction and points of the whole grid (into the given caches)."""
    mu = grid_u.shape[0]
    mv = grid_v.shape[0]
    z = np.int64(0)
    _basis_at(knots_u, pu, grid_u, z, mu - 1, span_u, basis_u, buf, ndu, sa, left, right)
    _basis_at(knots_v, pv, grid_v, z, mv - 1, span_v, basis_v, buf, ndu, sa, left, right)
    _contract(cpw, pv, span_v, basis_v, z, mv - 1, q)
    _grid_points(dim, pu, span_u, basis_u, q, z, mu - 1, z, mv - 1, points)


# --------------------------------------------------------------------------------------------
# the curvature integral
# --------------------------------------------------------------------------------------------
@helper
def _copy3(dst, src, a0, a1, b0, b1):
    """``dst[a0:a1+1, b0:b1+1] = src[...]`` for C-contiguous 3-D arrays of one shape, as a loop
    over the flat memory (an array slice assignment compiles numba's shape-error formatting:
    seconds of compile time)."""
    nb = dst.shape[1]
    nc = dst.shape[2]
    fd = dst.reshape(dst.size)
    fs = src.reshape(src.size)
    for a in range(a0, a1 + 1):
        for k in range((a * nb + b0) * nc, (a * nb + b1 + 1) * nc):
            fd[k] = fs[k]


@helper
def _copy2(dst, src, a0, a1, b0, b1):
    for a in range(a0, a1 + 1):
        for b in range(b0, b1 + 1):
            dst[a, b] = src[a, b]


@helper
def _strip(P, N, TU, TV, newP, newN, newTU, newTV, p0, p1, d):
    """Normals and angles after the grid lines ``p0..p1`` along direction ``d`` changed.

    ``P`` ``(mu, mv, 3)`` points, ``N`` the facet normals, ``TU``, ``TV`` the angles
    (``turn_u``, ``turn_v``); the lines ``p0..p1`` of the points (rows for ``d == 0``, columns
    for ``d == 1``) are read from ``newP``; the new normals of the facet lines ``f0..f1`` go
    to ``newN``, the new angles along ``d`` (lines ``t0..t1``) and across it (``f0..f1``) to
    ``newTU``, ``newTV``. The line before and the line after the block are copied from ``P``,
    ``N`` into ``newP``, ``newN`` first (scratch), so the loops read the new arrays only and run
    in memory order (rows outer, the contiguous columns inner) along both directions.
    Returns ``(f0, f1, t0, t1, old, new)``, the sums of the replaced and the new angles, summed
    in the order the angles are listed in by direction: along ``d`` (line by line), then across.
    """
    fu = N.shape[0]
    fv = N.shape[1]
    fa = fu if d == 0 else fv
    # no min()/max() (each is one more compilation)
    f0 = p0 - 1 if p0 > 1 else 0
    f1 = p1 if p1 < fa - 1 else fa - 1
    t0 = p0 - 2 if p0 > 2 else 0
    t1 = p1 if p1 < fa - 2 else fa - 2
    z = np.int64(0)
    last = P.shape[1 - d] - 1
    if d == 0:
        if f0 < p0:
            _copy3(newP, P, f0, f0, z, last)
        if f1 + 1 > p1:
            _copy3(newP, P, f1 + 1, f1 + 1, z, last)
        if t0 < f0:
            _copy3(newN, N, t0, t0, z, fv - 1)
        if t1 + 1 > f1:
            _copy3(newN, N, t1 + 1, t1 + 1, z, fv - 1)
        # normals: rows f0..f1; turn_u: rows t0..t1; turn_v: rows f0..f1, columns 0..fv - 2
        n0, n1, c0, c1 = f0, f1, z, fv - 1
        u0, u1, cu0, cu1 = t0, t1, z, fv - 1
        v0, v1, cv0, cv1 = f0, f1, z, fv - 2
    else:
        if f0 < p0:
            _copy3(newP, P, z, last, f0, f0)
        if f1 + 1 > p1:
            _copy3(newP, P, z, last, f1 + 1, f1 + 1)
        if t0 < f0:
            _copy3(newN, N, z, fu - 1, t0, t0)
        if t1 + 1 > f1:
            _copy3(newN, N, z, fu - 1, t1 + 1, t1 + 1)
        # normals: columns f0..f1; turn_u: columns f0..f1, rows 0..fu - 2; turn_v: columns t0..t1
        n0, n1, c0, c1 = z, fu - 1, f0, f1
        u0, u1, cu0, cu1 = z, fu - 2, f0, f1
        v0, v1, cv0, cv1 = z, fu - 1, t0, t1
    # one pass over the rows: the normals of row i, then the angles of row i across (turn_v)
    # and of row i - 1 along u (turn_u, between rows i - 1 and i)
    i_end = n1 if n1 > u1 + 1 else u1 + 1
    # the sums: line by line along d (the order of a full evaluation's lines); along u (d == 0)
    # the turn_u rows come in that order here, so they are summed on the way
    old = 0.0
    new = 0.0
    for i in range(n0, i_end + 1):
        if i <= n1:
            for j in range(c0, c1 + 1):
                dx = newP[i + 1, j + 1, 0] - newP[i, j, 0]
                dy = newP[i + 1, j + 1, 1] - newP[i, j, 1]
                dz = newP[i + 1, j + 1, 2] - newP[i, j, 2]
                ex = newP[i, j + 1, 0] - newP[i + 1, j, 0]
                ey = newP[i, j + 1, 1] - newP[i + 1, j, 1]
                ez = newP[i, j + 1, 2] - newP[i + 1, j, 2]
                newN[i, j, 0] = dy * ez - dz * ey
                newN[i, j, 1] = dz * ex - dx * ez
                newN[i, j, 2] = dx * ey - dy * ex
        if v0 <= i <= v1:
            for j in range(cv0, cv1 + 1):
                newTV[i, j] = angle_deg(newN[i, j, 0], newN[i, j, 1], newN[i, j, 2],
                                        newN[i, j + 1, 0], newN[i, j + 1, 1], newN[i, j + 1, 2])
        a = i - 1
        if u0 <= a <= u1:
            for j in range(cu0, cu1 + 1):
                t = angle_deg(newN[a, j, 0], newN[a, j, 1], newN[a, j, 2], newN[i, j, 0],
                              newN[i, j, 1], newN[i, j, 2])
                newTU[a, j] = t
                if d == 0:
                    old += TU[a, j]
                    new += t
    if d == 0:
        for a in range(f0, f1 + 1):
            for b in range(fv - 1):
                old += TV[a, b]
                new += newTV[a, b]
    else:
        for a in range(t0, t1 + 1):
            for b in range(fu):
                old += TV[b, a]
                new += newTV[b, a]
        for a in range(f0, f1 + 1):
            for b in range(fu - 1):
                old += TU[b, a]
                new += newTU[b, a]
    return f0, f1, t0, t1, old, new


@inlined
def _turn_total(turn_u, turn_v, fu, fv):
    """``Psi`` from the stored angles of ``fu x fv`` facets."""
    total = 0.0
    for a in range(fu):
        for b in range(fv):
            if a + 1 < fu:
                total += turn_u[a, b]
            if b + 1 < fv:
                total += turn_v[a, b]
    return 0.5 * total


@helper
def _turning_resum(M):
    return _turn_total(M.turn_u, M.turn_v, M.normals.shape[0], M.normals.shape[1])


@helper
def _turning_full(M):
    _all_points(M.knots_u, M.degree_u, M.grid_u, M.span_u, M.basis_u, M.knots_v, M.degree_v,
                M.grid_v, M.span_v, M.basis_v, M.cpw, M.dim, M.q, M.points, M.buf, M.ndu, M.sa,
                M.left, M.right)
    z = np.int64(0)
    _strip(M.points, M.normals, M.turn_u, M.turn_v, M.points, M.normals, M.turn_u, M.turn_v,
           z, M.points.shape[0] - 1, z)
    # not _turning_resum(M): that is compiled for resum too
    return _turn_total(M.turn_u, M.turn_v, M.normals.shape[0], M.normals.shape[1])


@helper
def _turning_delta(M, j, v):
    d, k = _move(M.knots_u, M.degree_u, M.knots_v, M.degree_v, M.n_free_u, j, v)
    pend = M.pending
    pend[0] = d
    if d == 0:
        p = M.degree_u
        p0, p1 = window(M.grid_u, M.knots_u[k - p], M.knots_u[k + p])
    else:
        p = M.degree_v
        p0, p1 = window(M.grid_v, M.knots_v[k - p], M.knots_v[k + p])
    pend[1] = p0
    pend[2] = p1
    if p0 > p1:
        return 0.0
    mu = M.grid_u.shape[0]
    mv = M.grid_v.shape[0]
    z = np.int64(0)
    if d == 0:
        _basis_at(M.knots_u, p, M.grid_u, p0, p1, M.new_span_u, M.new_basis_u, M.buf, M.ndu, M.sa,
                  M.left, M.right)
        _grid_points(M.dim, M.degree_u, M.new_span_u, M.new_basis_u, M.q, p0, p1, z, mv - 1,
                     M.new_points)
    else:
        _basis_at(M.knots_v, p, M.grid_v, p0, p1, M.new_span_v, M.new_basis_v, M.buf, M.ndu, M.sa,
                  M.left, M.right)
        _contract(M.cpw, M.degree_v, M.new_span_v, M.new_basis_v, p0, p1, M.new_q)
        _grid_points(M.dim, M.degree_u, M.span_u, M.basis_u, M.new_q, z, mu - 1, p0, p1,
                     M.new_points)
    f0, f1, t0, t1, old, new = _strip(M.points, M.normals, M.turn_u, M.turn_v, M.new_points,
                                      M.new_normals, M.new_turn_u, M.new_turn_v, p0, p1, d)
    pend[3] = f0
    pend[4] = f1
    pend[5] = t0
    pend[6] = t1
    return 0.5 * (new - old)


@helper
def _turning_accept(M):
    pend = M.pending
    d, p0, p1, f0, f1, t0, t1 = pend[0], pend[1], pend[2], pend[3], pend[4], pend[5], pend[6]
    if p0 > p1:
        return
    mu, mv = M.points.shape[0], M.points.shape[1]
    fu, fv = M.normals.shape[0], M.normals.shape[1]
    z = np.int64(0)
    if d == 0:
        for a in range(p0, p1 + 1):
            M.span_u[a] = M.new_span_u[a]
        _copy2(M.basis_u, M.new_basis_u, p0, p1, z, M.degree_u)
        _copy3(M.points, M.new_points, p0, p1, z, mv - 1)
        _copy3(M.normals, M.new_normals, f0, f1, z, fv - 1)
        _copy2(M.turn_u, M.new_turn_u, t0, t1, z, fv - 1)
        _copy2(M.turn_v, M.new_turn_v, f0, f1, z, fv - 1)
    else:
        for b in range(p0, p1 + 1):
            M.span_v[b] = M.new_span_v[b]
        _copy2(M.basis_v, M.new_basis_v, p0, p1, z, M.degree_v)
        for r in range(M.q.shape[0]):
            _copy2(M.q[r], M.new_q[r], z, M.q.shape[1] - 1, p0, p1)
        _copy3(M.points, M.new_points, z, mu - 1, p0, p1)
        _copy3(M.normals, M.new_normals, z, fu - 1, f0, f1)
        _copy2(M.turn_v, M.new_turn_v, z, fu - 1, t0, t1)
        _copy2(M.turn_u, M.new_turn_u, z, fu - 1, f0, f1)


_metric.register(SurfaceTurning, full=_turning_full, resum=_turning_resum,
                 delta=_turning_delta, accept=_turning_accept, reject=_reject,
                 set_free=_set_free)


# --------------------------------------------------------------------------------------------
# Gauss integrals
# --------------------------------------------------------------------------------------------
@helper
def _nodes(M, knots, p, s, ders, wts):
    """Gauss weights and basis derivatives at the nodes of span ``s`` into ``ders[s]``,
    ``wts[s]`` (weights 0 on an empty span)."""
    a = knots[s]
    b = knots[s + 1]
    nd = 2 if M.code == APPROX_CURVATURE else 1
    for g in range(M.gx.shape[0]):
        if b <= a:
            wts[s, g] = 0.0
            continue
        u = 0.5 * (a + b) + 0.5 * (b - a) * M.gx[g]
        wts[s, g] = 0.5 * (b - a) * M.gw[g]
        basis_ders_work(knots, p, s, u, nd, M.buf, M.ndu, M.sa, M.left, M.right)
        for k in range(nd + 1):
            for i in range(p + 1):
                ders[s, g, k, i] = M.buf[k, i]


@helper
def _cell(M, s, r, ders_u, wts_u, ders_v, wts_v):
    """The integral over cell ``(s, r)`` (spans of u and v)."""
    pu = M.degree_u
    pv = M.degree_v
    cpw = M.cpw
    dim = M.dim
    code = M.code
    coef = M.coef
    h = M.h  # A00, A10, A01, A20, A11, A02 (homogeneous)
    di = (0, 1, 0, 2, 1, 0)
    dj = (0, 0, 1, 0, 1, 2)
    nq = 6 if code == APPROX_CURVATURE else 3
    ru = s - pu
    rv = r - pv
    ng = M.gx.shape[0]
    total = 0.0
    s0 = np.zeros(3)  # entries >= dim stay 0
    s_u = np.zeros(3)
    s_v = np.zeros(3)
    for ga in range(ng):
        wa = wts_u[s, ga]
        if wa == 0.0:
            continue
        for gb in range(ng):
            wb = wts_v[r, gb]
            if wb == 0.0:
                continue
            h[:] = 0.0
            for i in range(pu + 1):
                for j in range(pv + 1):
                    for q in range(nq):
                        f = ders_u[s, ga, di[q], i] * ders_v[r, gb, dj[q], j]
                        for c in range(dim):
                            h[q, c] += f * cpw[ru + i, rv + j, c]
                        h[q, 3] += f * cpw[ru + i, rv + j, dim]
            w = h[0, 3]
            for c in range(dim):
                s0[c] = h[0, c] / w
                s_u[c] = (h[1, c] - h[1, 3] * s0[c]) / w
                s_v[c] = (h[2, c] - h[2, 3] * s0[c]) / w
            if code == LENGTH:
                x = s_u[1] * s_v[2] - s_u[2] * s_v[1]
                y = s_u[2] * s_v[0] - s_u[0] * s_v[2]
                z = s_u[0] * s_v[1] - s_u[1] * s_v[0]
                f = math.sqrt(x * x + y * y + z * z)
            elif code == APPROX_LENGTH:
                f = 0.0
                for c in range(3):
                    f += coef[0] * s_u[c] * s_u[c] + coef[1] * s_v[c] * s_v[c]
            else:
                f = 0.0
                for c in range(dim):
                    suu = (h[3, c] - 2.0 * h[1, 3] * s_u[c] - h[3, 3] * s0[c]) / w
                    suv = (h[4, c] - h[1, 3] * s_v[c] - h[2, 3] * s_u[c] - h[4, 3] * s0[c]) / w
                    svv = (h[5, c] - 2.0 * h[2, 3] * s_v[c] - h[5, 3] * s0[c]) / w
                    f += (coef[2] * suu * suu + 2.0 * coef[3] * suv * suv
                          + coef[4] * svv * svv)
            total += wa * wb * f
    return total


@helper
def _integral_resum(M):
    total = 0.0
    for s in range(M.cells.shape[0]):
        for r in range(M.cells.shape[1]):
            total += M.cells[s, r]
    return total


@helper
def _integral_full(M):
    nu, nv = M.cells.shape
    pu = M.degree_u
    pv = M.degree_v
    for s in range(pu, nu):
        _nodes(M, M.knots_u, pu, s, M.ders_u, M.wts_u)
    for r in range(pv, nv):
        _nodes(M, M.knots_v, pv, r, M.ders_v, M.wts_v)
    for s in range(pu, nu):
        for r in range(pv, nv):
            M.cells[s, r] = _cell(M, s, r, M.ders_u, M.wts_u, M.ders_v, M.wts_v)
    return _integral_resum(M)


@helper
def _integral_delta(M, j, v):
    d, k = _move(M.knots_u, M.degree_u, M.knots_v, M.degree_v, M.n_free_u, j, v)
    nu, nv = M.cells.shape
    pu = M.degree_u
    pv = M.degree_v
    total = 0.0
    if d == 0:
        s0 = max(k - pu, pu)
        s1 = min(k + pu - 1, nu - 1)
        for s in range(s0, s1 + 1):
            _nodes(M, M.knots_u, pu, s, M.new_ders_u, M.new_wts_u)
        for s in range(s0, s1 + 1):
            for r in range(pv, nv):
                e = _cell(M, s, r, M.new_ders_u, M.new_wts_u, M.ders_v, M.wts_v)
                M.new_cells[s, r] = e
                total += e - M.cells[s, r]
    else:
        s0 = max(k - pv, pv)
        s1 = min(k + pv - 1, nv - 1)
        for r in range(s0, s1 + 1):
            _nodes(M, M.knots_v, pv, r, M.new_ders_v, M.new_wts_v)
        for s in range(pu, nu):
            for r in range(s0, s1 + 1):
                e = _cell(M, s, r, M.ders_u, M.wts_u, M.new_ders_v, M.new_wts_v)
                M.new_cells[s, r] = e
                total += e - M.cells[s, r]
    M.pending[0] = d
    M.pending[1] = s0
    M.pending[2] = s1
    return total


@helper
def _integral_accept(M):
    d, s0, s1 = M.pending[0], M.pending[1], M.pending[2]
    nu, nv = M.cells.shape
    ng = M.gx.shape[0]
    z = np.int64(0)
    if d == 0:
        for s in range(s0, s1 + 1):
            _copy3(M.ders_u[s], M.new_ders_u[s], z, ng - 1, z, z + 2)
        _copy2(M.wts_u, M.new_wts_u, s0, s1, z, ng - 1)
        _copy2(M.cells, M.new_cells, s0, s1, z, nv - 1)
    else:
        for r in range(s0, s1 + 1):
            _copy3(M.ders_v[r], M.new_ders_v[r], z, ng - 1, z, z + 2)
        _copy2(M.wts_v, M.new_wts_v, s0, s1, z, ng - 1)
        _copy2(M.cells, M.new_cells, z, nu - 1, s0, s1)


_metric.register(SurfaceIntegral, full=_integral_full, resum=_integral_resum,
                 delta=_integral_delta, accept=_integral_accept, reject=_reject,
                 set_free=_set_free)


# --------------------------------------------------------------------------------------------
# distance to a point
# --------------------------------------------------------------------------------------------
@helper
def _point_at(M, u, v, out, bu):
    """The patch at one parameter pair into ``out`` ``(3,)`` (``bu`` scratch ``(p_u + 1,)``)."""
    pu = M.degree_u
    pv = M.degree_v
    cpw = M.cpw
    dim = M.dim
    s = find_span(M.knots_u, pu, u)
    t = find_span(M.knots_v, pv, v)
    z = np.int64(0)
    basis_ders_work(M.knots_u, pu, s, u, z, M.buf, M.ndu, M.sa, M.left, M.right)
    for i in range(pu + 1):
        bu[i] = M.buf[0, i]
    basis_ders_work(M.knots_v, pv, t, v, z, M.buf, M.ndu, M.sa, M.left, M.right)
    acc = np.zeros(4)
    for i in range(pu + 1):
        for j in range(pv + 1):
            nij = bu[i] * M.buf[0, j]
            for c in range(dim + 1):
                acc[c] += nij * cpw[s - pu + i, t - pv + j, c]
    for c in range(3):
        out[c] = acc[c] / acc[dim] if c < dim else 0.0


@helper
def _distance_now(M):
    _all_points(M.knots_u, M.degree_u, M.grid_u, M.span_u, M.basis_u, M.knots_v, M.degree_v,
                M.grid_v, M.span_v, M.basis_v, M.cpw, M.dim, M.q, M.points, M.buf, M.ndu, M.sa,
                M.left, M.right)
    ug = M.grid_u
    vg = M.grid_v
    g = M.points
    point = M.point
    mu = ug.shape[0]
    mv = vg.shape[0]
    bd = np.inf
    ba = 0
    bb = 0
    for a in range(mu):
        for b in range(mv):
            dx = g[a, b, 0] - point[0]
            dy = g[a, b, 1] - point[1]
            dz = g[a, b, 2] - point[2]
            d = dx * dx + dy * dy + dz * dz
            if d < bd:
                bd = d
                ba = a
                bb = b
    u = ug[ba]
    v = vg[bb]
    hu = (ug[mu - 1] - ug[0]) / (mu - 1)
    hv = (vg[mv - 1] - vg[0]) / (mv - 1)
    tmp = np.empty(3)
    bu = np.empty(M.degree_u + 1)
    for _ in range(M.n_refine):
        hu *= 0.5
        hv *= 0.5
        cu = u
        cv = v
        for du in (-1.0, 0.0, 1.0):
            for dv in (-1.0, 0.0, 1.0):
                if du == 0.0 and dv == 0.0:
                    continue
                x = min(max(cu + du * hu, ug[0]), ug[mu - 1])
                y = min(max(cv + dv * hv, vg[0]), vg[mv - 1])
                _point_at(M, x, y, tmp, bu)
                dx = tmp[0] - point[0]
                dy = tmp[1] - point[1]
                dz = tmp[2] - point[2]
                d = dx * dx + dy * dy + dz * dz
                if d < bd:
                    bd = d
                    u = x
                    v = y
    return math.sqrt(bd)


@helper
def _distance_full(M):
    M.value[0] = _distance_now(M)
    return M.value[0]


@helper
def _distance_delta(M, j, v):
    """A full evaluation: the minimum has no per-cell contributions."""
    _move(M.knots_u, M.degree_u, M.knots_v, M.degree_v, M.n_free_u, j, v)
    M.value[1] = _distance_now(M)
    return M.value[1] - M.value[0]


_metric.register(SurfaceDistance, full=_distance_full, resum=value_resum,
                 delta=_distance_delta, accept=value_accept, reject=_reject,
                 set_free=_set_free)
