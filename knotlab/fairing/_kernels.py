"""Compiled fairing energies and the Metropolis annealing chunk (numba), private.

Everything is built on the one basis evaluator of :mod:`knotlab.geometry._kernels` (``find_span``,
``basis_funs``, ``basis_ders``); this module only combines basis values with control points
and measures the result.

A problem is passed around as one tuple ``P`` (see :func:`knotlab.fairing.problem.FairingProblem`):

``(kind, code, pu, pv, dim, closed, nfu, ku, kv, cpw2, cpw3, ug, vg, point, gx, gw, n_refine)``

* ``kind`` 0 = curve, 1 = surface; ``code`` the metric (``METRIC_CODES``);
* ``ku``, ``kv`` the *working* knot vectors (the free knots are written into them in place;
  for a curve ``kv`` is a dummy);
* ``cpw2`` ``(n, dim + 1)`` homogeneous control points of a curve, ``cpw3`` ``(nu, nv, dim + 1)``
  of a surface (the other one is a dummy);
* ``ug``, ``vg`` the fixed tessellation grids; ``point`` ``(3,)`` for the distance metric;
* ``gx``, ``gw`` Gauss-Legendre nodes and weights on ``[-1, 1]``.

Points are always handled with three coordinates (lower dimensions padded with zeros), so cross
products and angles need no special cases.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..geometry._kernels import basis_ders, basis_funs, find_span, surface_points

CURVATURE = 0
DISTANCE = 1
LENGTH = 2
APPROX_LENGTH = 3
APPROX_CURVATURE = 4
ELASTIC = 5
METRIC_CODES = {
    "curvature": CURVATURE,
    "distance": DISTANCE,
    "length": LENGTH,
    "approx_length": APPROX_LENGTH,
    "approx_curvature": APPROX_CURVATURE,
    "elastic": ELASTIC,
}

_DEG = 180.0 / math.pi


# --------------------------------------------------------------------------------------------
# small geometry helpers
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _atan2p(y, x):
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


@njit(cache=True, nogil=True)
def _curve_point(knots, p, cpw, dim, u, out, i, nb, work, acc):
    """The curve point at ``u`` into ``out[i, :3]`` (padded with zeros)."""
    s = find_span(knots, p, u)
    basis_funs(knots, p, s, u, nb, work)
    for c in range(dim + 1):
        acc[c] = 0.0
    for j in range(p + 1):
        b = nb[j]
        row = s - p + j
        for c in range(dim + 1):
            acc[c] += b * cpw[row, c]
    inv = 1.0 / acc[dim]
    for c in range(3):
        out[i, c] = acc[c] * inv if c < dim else 0.0


@njit(cache=True, nogil=True)
def _chord_angle(px, py, pz, dx, dy, dz, planar):
    """Angle between two chords in radians (the planar case without the 3-D cross product)."""
    if planar:
        return _atan2p(abs(px * dy - py * dx), px * dx + py * dy)
    cx = py * dz - pz * dy
    cy = pz * dx - px * dz
    cz = px * dy - py * dx
    return _atan2p(math.sqrt(cx * cx + cy * cy + cz * cz), px * dx + py * dy + pz * dz)


@njit(cache=True, nogil=True)
def _angle(ax, ay, az, bx, by, bz):
    """Angle between two 3-D vectors in degrees (0 if either is zero: atan2(0, 0) = 0)."""
    return _chord_angle(ax, ay, az, bx, by, bz, False) * _DEG


@njit(cache=True, nogil=True)
def _curve_turning(knots, p, cpw, dim, ug, closed, nb, work):
    """Phi: the total turning (degrees) of the polyline through the curve at ``ug``.

    One fused pass (points are not stored; the span walks along the sorted grid). Zero-length
    chords are skipped: the angle is measured between the neighbouring non-zero chords.
    ``closed`` adds the angle at the joint between the last and the first chord.
    """
    m = ug.shape[0]
    n_basis = knots.shape[0] - p - 1
    planar = dim < 3
    total = 0.0
    have = False
    qx = qy = qz = 0.0  # previous point
    px = py = pz = 0.0  # previous non-zero chord
    fx = fy = fz = 0.0  # first non-zero chord
    s = find_span(knots, p, ug[0])
    for i in range(m):
        u = ug[i]
        while s < n_basis - 1 and u >= knots[s + 1]:
            s += 1
        basis_funs(knots, p, s, u, nb, work)
        ax = ay = az = aw = 0.0
        for j in range(p + 1):
            b = nb[j]
            r = s - p + j
            aw += b * cpw[r, dim]
            ax += b * cpw[r, 0]
            if dim > 1:
                ay += b * cpw[r, 1]
                if dim > 2:
                    az += b * cpw[r, 2]
        inv = 1.0 / aw
        x = ax * inv
        y = ay * inv
        z = az * inv
        if i > 0:
            dx = x - qx
            dy = y - qy
            dz = z - qz
            if dx * dx + dy * dy + dz * dz != 0.0:
                if have:
                    total += _chord_angle(px, py, pz, dx, dy, dz, planar)
                else:
                    fx, fy, fz = dx, dy, dz
                    have = True
                px, py, pz = dx, dy, dz
        qx, qy, qz = x, y, z
    if closed and have:
        total += _chord_angle(px, py, pz, fx, fy, fz, planar)
    return total * _DEG


@njit(cache=True, nogil=True)
def _dist2(pts, i, point):
    dx = pts[i, 0] - point[0]
    dy = pts[i, 1] - point[1]
    dz = pts[i, 2] - point[2]
    return dx * dx + dy * dy + dz * dz


# --------------------------------------------------------------------------------------------
# curves
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _curve_gauss(code, knots, p, cpw, dim, gx, gw, ders):
    """Integral over the domain of |C'|, |C'|^2, |C''|^2 or kappa^2 ds (Gauss per span)."""
    n_basis = knots.shape[0] - p - 1
    total = 0.0
    h0 = np.empty(4)
    h1 = np.empty(4)
    h2 = np.empty(4)
    c0 = np.empty(3)
    c1 = np.empty(3)
    c2 = np.empty(3)
    for s in range(p, n_basis):
        a = knots[s]
        b = knots[s + 1]
        if b <= a:
            continue
        half = 0.5 * (b - a)
        mid = 0.5 * (a + b)
        for g in range(gx.shape[0]):
            u = mid + half * gx[g]
            basis_ders(knots, p, s, u, 2, ders)
            h0[:] = 0.0
            h1[:] = 0.0
            h2[:] = 0.0
            c0[:] = 0.0
            c1[:] = 0.0
            c2[:] = 0.0
            for j in range(p + 1):
                row = s - p + j
                for c in range(dim):
                    q = cpw[row, c]
                    h0[c] += ders[0, j] * q
                    h1[c] += ders[1, j] * q
                    h2[c] += ders[2, j] * q
                q = cpw[row, dim]
                h0[3] += ders[0, j] * q
                h1[3] += ders[1, j] * q
                h2[3] += ders[2, j] * q
            w0 = h0[3]
            w1 = h1[3]
            w2 = h2[3]
            for c in range(dim):
                c0[c] = h0[c] / w0
                c1[c] = (h1[c] - w1 * c0[c]) / w0
                c2[c] = (h2[c] - 2.0 * w1 * c1[c] - w2 * c0[c]) / w0
            s1 = c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2]
            if code == LENGTH:
                f = math.sqrt(s1)
            elif code == APPROX_LENGTH:
                f = s1
            elif code == APPROX_CURVATURE:
                f = c2[0] * c2[0] + c2[1] * c2[1] + c2[2] * c2[2]
            else:  # ELASTIC: |C' x C''|^2 / |C'|^5
                if s1 == 0.0:
                    f = 0.0
                else:
                    x = c1[1] * c2[2] - c1[2] * c2[1]
                    y = c1[2] * c2[0] - c1[0] * c2[2]
                    z = c1[0] * c2[1] - c1[1] * c2[0]
                    f = (x * x + y * y + z * z) / (s1 * s1 * math.sqrt(s1))
            total += half * gw[g] * f
    return total


@njit(cache=True, nogil=True)
def _curve_distance(knots, p, cpw, dim, ug, point, pts, nb, work, acc, n_refine):
    """Minimum distance from ``point`` over the tessellation, refined by a halving line search."""
    m = ug.shape[0]
    best = 0
    bd = _dist2(pts, 0, point)
    for i in range(1, m):
        d = _dist2(pts, i, point)
        if d < bd:
            bd = d
            best = i
    lo = ug[0]
    hi = ug[m - 1]
    u = ug[best]
    h = (hi - lo) / (m - 1)
    tmp = np.empty((1, 3))
    for _ in range(n_refine):
        h *= 0.5
        for sgn in (-1.0, 1.0):
            v = min(max(u + sgn * h, lo), hi)
            _curve_point(knots, p, cpw, dim, v, tmp, 0, nb, work, acc)
            d = _dist2(tmp, 0, point)
            if d < bd:
                bd = d
                u = v
    return math.sqrt(bd)


# --------------------------------------------------------------------------------------------
# surfaces
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def _surface_point(ku, pu, kv, pv, cpw, dim, u, v, out, nbu, wu, nbv, wv, acc):
    s = find_span(ku, pu, u)
    basis_funs(ku, pu, s, u, nbu, wu)
    t = find_span(kv, pv, v)
    basis_funs(kv, pv, t, v, nbv, wv)
    for c in range(dim + 1):
        acc[c] = 0.0
    for i in range(pu + 1):
        for j in range(pv + 1):
            nij = nbu[i] * nbv[j]
            for c in range(dim + 1):
                acc[c] += nij * cpw[s - pu + i, t - pv + j, c]
    for c in range(3):
        out[0, 0, c] = acc[c] / acc[dim] if c < dim else 0.0


@njit(cache=True, nogil=True)
def _facet_turning(g):
    """Psi: sum over neighbouring facets of (|d alpha| + |d beta|) / 2, degrees.

    Facet normals are the cross products of the quads' diagonals; a degenerate facet has a zero
    normal and contributes 0 (atan2(0, 0) = 0), never NaN.
    """
    mu = g.shape[0] - 1
    mv = g.shape[1] - 1
    nrm = np.empty((mu, mv, 3))
    for a in range(mu):
        for b in range(mv):
            dx = g[a + 1, b + 1, 0] - g[a, b, 0]
            dy = g[a + 1, b + 1, 1] - g[a, b, 1]
            dz = g[a + 1, b + 1, 2] - g[a, b, 2]
            ex = g[a, b + 1, 0] - g[a + 1, b, 0]
            ey = g[a, b + 1, 1] - g[a + 1, b, 1]
            ez = g[a, b + 1, 2] - g[a + 1, b, 2]
            nrm[a, b, 0] = dy * ez - dz * ey
            nrm[a, b, 1] = dz * ex - dx * ez
            nrm[a, b, 2] = dx * ey - dy * ex
    total = 0.0
    for a in range(mu):
        for b in range(mv):
            if a + 1 < mu:
                total += _angle(nrm[a, b, 0], nrm[a, b, 1], nrm[a, b, 2],
                                nrm[a + 1, b, 0], nrm[a + 1, b, 1], nrm[a + 1, b, 2])
            if b + 1 < mv:
                total += _angle(nrm[a, b, 0], nrm[a, b, 1], nrm[a, b, 2],
                                nrm[a, b + 1, 0], nrm[a, b + 1, 1], nrm[a, b + 1, 2])
    return 0.5 * total


@njit(cache=True, nogil=True)
def _surface_distance(ku, pu, kv, pv, cpw, dim, ug, vg, point, g, nbu, wu, nbv, wv, acc,
                      n_refine):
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
    tmp = np.empty((1, 1, 3))
    for _ in range(n_refine):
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
                _surface_point(ku, pu, kv, pv, cpw, dim, x, y, tmp, nbu, wu, nbv, wv, acc)
                dx = tmp[0, 0, 0] - point[0]
                dy = tmp[0, 0, 1] - point[1]
                dz = tmp[0, 0, 2] - point[2]
                d = dx * dx + dy * dy + dz * dz
                if d < bd:
                    bd = d
                    u = x
                    v = y
    return math.sqrt(bd)


@njit(cache=True, nogil=True)
def _span_nodes(knots, p, gx, gw):
    """Gauss nodes on every non-empty span: (spans, nodes, weights), each (n_nodes,)."""
    n_basis = knots.shape[0] - p - 1
    cnt = 0
    for s in range(p, n_basis):
        if knots[s + 1] > knots[s]:
            cnt += 1
    ng = gx.shape[0]
    spans = np.empty(cnt * ng, dtype=np.int64)
    nodes = np.empty(cnt * ng)
    wts = np.empty(cnt * ng)
    k = 0
    for s in range(p, n_basis):
        a = knots[s]
        b = knots[s + 1]
        if b <= a:
            continue
        for g in range(ng):
            spans[k] = s
            nodes[k] = 0.5 * (a + b) + 0.5 * (b - a) * gx[g]
            wts[k] = 0.5 * (b - a) * gw[g]
            k += 1
    return spans, nodes, wts


@njit(cache=True, nogil=True)
def _surface_gauss(code, ku, pu, kv, pv, cpw, dim, gx, gw):
    """Area, Dirichlet energy |Su|^2+|Sv|^2 or thin-plate |Suu|^2+2|Suv|^2+|Svv|^2 (Gauss)."""
    su, xu, wu = _span_nodes(ku, pu, gx, gw)
    sv, xv, wv = _span_nodes(kv, pv, gx, gw)
    nd = 2 if code == APPROX_CURVATURE else 1
    bu = np.empty((xu.shape[0], nd + 1, pu + 1))
    bv = np.empty((xv.shape[0], nd + 1, pv + 1))
    for i in range(xu.shape[0]):
        basis_ders(ku, pu, su[i], xu[i], nd, bu[i])
    for i in range(xv.shape[0]):
        basis_ders(kv, pv, sv[i], xv[i], nd, bv[i])
    h = np.empty((6, 4))  # A00, A10, A01, A20, A11, A02 (homogeneous)
    di = (0, 1, 0, 2, 1, 0)
    dj = (0, 0, 1, 0, 1, 2)
    nq = 6 if nd == 2 else 3
    s0 = np.zeros(3)  # entries >= dim stay 0
    s_u = np.zeros(3)
    s_v = np.zeros(3)
    total = 0.0
    for a in range(xu.shape[0]):
        ru = su[a] - pu
        for b in range(xv.shape[0]):
            rv = sv[b] - pv
            for q in range(nq):
                for c in range(4):
                    h[q, c] = 0.0
            for i in range(pu + 1):
                for j in range(pv + 1):
                    for q in range(nq):
                        f = bu[a, di[q], i] * bv[b, dj[q], j]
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
                    f += s_u[c] * s_u[c] + s_v[c] * s_v[c]
            else:
                f = 0.0
                for c in range(dim):
                    suu = (h[3, c] - 2.0 * h[1, 3] * s_u[c] - h[3, 3] * s0[c]) / w
                    suv = (h[4, c] - h[1, 3] * s_v[c] - h[2, 3] * s_u[c] - h[4, 3] * s0[c]) / w
                    svv = (h[5, c] - 2.0 * h[2, 3] * s_v[c] - h[5, 3] * s0[c]) / w
                    f += suu * suu + 2.0 * suv * suv + svv * svv
            total += wu[a] * wv[b] * f
    return total


# --------------------------------------------------------------------------------------------
# dispatch
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def workspace(P):
    """Scratch arrays for :func:`energy_of` (allocated once per chunk or batch)."""
    pu = P[2]
    pv = P[3]
    m = P[11].shape[0]
    mv = P[12].shape[0]
    if P[0] == 0:
        pts = np.empty((m, 3))
        grid = np.empty((1, 1, 3))
    else:
        pts = np.empty((1, 3))
        grid = np.zeros((m, mv, 3))  # a patch in fewer than 3 coordinates stays 0 beyond dim
    return (
        pts,
        grid,
        np.empty(pu + 1),
        np.empty((2, pu + 1)),
        np.empty(pv + 1),
        np.empty((2, pv + 1)),
        np.empty(4),
        np.empty((3, pu + 1)),
    )


@njit(cache=True, nogil=True)
def energy_of(P, W):
    """The metric of the problem's current working knots ``P[7]``, ``P[8]``."""
    kind = P[0]
    code = P[1]
    pu = P[2]
    pv = P[3]
    dim = P[4]
    closed = P[5]
    ku = P[7]
    kv = P[8]
    ug = P[11]
    vg = P[12]
    point = P[13]
    gx = P[14]
    gw = P[15]
    n_refine = P[16]
    pts, grid, nbu, wu, nbv, wv, acc, ders = W
    if kind == 0:
        cpw = P[9]
        if code == CURVATURE:
            return _curve_turning(ku, pu, cpw, dim, ug, closed, nbu, wu)
        if code == DISTANCE:
            for i in range(ug.shape[0]):
                _curve_point(ku, pu, cpw, dim, ug[i], pts, i, nbu, wu, acc)
            return _curve_distance(ku, pu, cpw, dim, ug, point, pts, nbu, wu, acc, n_refine)
        return _curve_gauss(code, ku, pu, cpw, dim, gx, gw, ders)
    cpw3 = P[10]
    if code == CURVATURE or code == DISTANCE:
        surface_points(ku, pu, kv, pv, cpw3, ug, vg, grid[:, :, :dim])  # the one evaluator
        if code == CURVATURE:
            return _facet_turning(grid)
        return _surface_distance(ku, pu, kv, pv, cpw3, dim, ug, vg, point, grid, nbu, wu, nbv,
                                 wv, acc, n_refine)
    return _surface_gauss(code, ku, pu, kv, pv, cpw3, dim, gx, gw)


@njit(cache=True, nogil=True)
def set_free(P, x):
    """Write the free knots ``x`` into the working knot vectors."""
    pu = P[2]
    pv = P[3]
    nfu = P[6]
    ku = P[7]
    kv = P[8]
    for i in range(nfu):
        ku[pu + 1 + i] = x[i]
    for i in range(nfu, x.shape[0]):
        kv[pv + 1 + i - nfu] = x[i]


@njit(cache=True, nogil=True)
def feasible(P, x, lower, upper):
    """Inside the box and strictly increasing within each direction (ends included)."""
    pu = P[2]
    pv = P[3]
    nfu = P[6]
    ku = P[7]
    kv = P[8]
    n = x.shape[0]
    for i in range(n):
        if not (lower[i] <= x[i] <= upper[i]):
            return False
    # u block
    prev = ku[pu]
    for i in range(nfu):
        if not x[i] > prev:
            return False
        prev = x[i]
    if nfu > 0 and not ku[ku.shape[0] - pu - 1] > prev:
        return False
    if n > nfu:
        prev = kv[pv]
        for i in range(nfu, n):
            if not x[i] > prev:
                return False
            prev = x[i]
        if not kv[kv.shape[0] - pv - 1] > prev:
            return False
    return True


@njit(cache=True, nogil=True)
def energy_batch(P, X, lower, upper):
    """Energies of the rows of ``X`` ``(m, n)``; ``inf`` for infeasible rows."""
    W = workspace(P)
    out = np.empty(X.shape[0])
    for r in range(X.shape[0]):
        x = X[r]
        if not feasible(P, x, lower, upper):
            out[r] = np.inf
            continue
        set_free(P, x)
        out[r] = energy_of(P, W)
    return out


# --------------------------------------------------------------------------------------------
# the Metropolis chunk
# --------------------------------------------------------------------------------------------
@njit(cache=True, nogil=True)
def propose(x, xn, draws_row, move_all, step, members, offsets, blk):
    """Write the proposal into ``xn`` (a copy of ``x``) from one row of uniforms."""
    lo = offsets[blk]
    size = offsets[blk + 1] - lo
    for i in range(x.shape[0]):
        xn[i] = x[i]
    if move_all:
        for q in range(size):
            j = members[lo + q]
            xn[j] = x[j] + step * (2.0 * draws_row[j] - 1.0)
    else:
        q = min(int(draws_row[0] * size), size - 1)
        j = members[lo + q]
        xn[j] = x[j] + step * (2.0 * draws_row[1] - 1.0)


@njit(cache=True, nogil=True)
def anneal_chunk(P, x, e, best_x, best_e, lower, upper, temps, kb, draws, sweeps, move_all,
                 step, members, offsets, it0, block_iterations):
    """Run ``len(temps)`` annealing iterations (``sweeps`` Metropolis steps each) in place.

    Returns ``(energy, best_energy, n_accepted, n_proposed, n_evaluations, status)``; status 1
    means the energy was NaN (``x`` then holds the state before the offending proposal).
    """
    W = workspace(P)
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
        for _ in range(sweeps):
            d = draws[row]
            row += 1
            n_prop += 1
            propose(x, xn, d, move_all, step, members, offsets, blk)
            if not feasible(P, xn, lower, upper):
                continue
            set_free(P, xn)
            en = energy_of(P, W)
            n_eval += 1
            if math.isnan(en):
                set_free(P, x)
                return e, best_e, n_acc, n_prop, n_eval, 1
            de = en - e
            if de <= 0.0 or d[acc_col] < math.exp(-de / kt):
                for i in range(n):
                    x[i] = xn[i]
                e = en
                n_acc += 1
                if en < best_e:
                    best_e = en
                    for i in range(n):
                        best_x[i] = xn[i]
    set_free(P, x)
    return e, best_e, n_acc, n_prop, n_eval, 0
