"""Compiled curve energies, full and incremental (numba), private.

Four record classes (see :mod:`knotlab.fairing._metric` for the interface), built by
:func:`knotlab.fairing.energy.build_record`:

* :class:`CurveTurning` -- the curvature integral ``Phi``: the total turning of the polyline
  through the curve at the fixed tessellation grid. Cached: the points and, per chord, its angle
  to the previous non-zero chord. :class:`ClosedCurveTurning` adds the angle at the joint of a
  closed curve (its own class, so that open curves, the common case, compile none of it).
* :class:`CurveIntegral` -- the Gauss integrals (length, ``int |C'|^2``, ``int |C''|^2``,
  elastic energy). Cached: the integral over every knot span.
* :class:`CurveDistance` -- the distance to a point: a minimum, not a sum, so every evaluation
  is a full one.

Moving the free knot ``t_K`` (``K = degree + 1 + j``) changes the curve on
``[t_{K-p}, t_{K+p}]`` only (the ``2p`` spans whose de Boor triangles contain ``t_K``), so a
single-knot move costs the same on a 7-point and on a 20,000-point curve. Points, chords and
span integrals are computed by the same code in a full and in an incremental evaluation, so the
cached contributions are the very numbers a full evaluation gives; only the running sum of the
samplers rounds differently, and :func:`knotlab.fairing._metric.resum` restores it.

Everything is built on the one basis evaluator of :mod:`knotlab.geometry._kernels`. Points are
handled with three coordinates (lower dimensions padded with zeros).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ..geometry._kernels import basis_ders_work, basis_funs, find_span
from . import _metric
from ._metric import DEG, chord_angle, helper, inlined, value_accept, value_resum, window

LENGTH = 0
APPROX_LENGTH = 1
APPROX_CURVATURE = 2
ELASTIC = 3
#: Integrand codes of :class:`CurveIntegral` by metric name.
INTEGRANDS = {"length": LENGTH, "approx_length": APPROX_LENGTH,
              "approx_curvature": APPROX_CURVATURE, "elastic": ELASTIC}


class CurveTurning(NamedTuple):
    """The curvature integral of a curve (degrees) and its caches.

    ``grid`` ``(m,)`` are the tessellation parameters; ``points`` ``(m, 3)`` the curve there;
    ``turns`` ``(m - 1,)`` per chord ``c`` (points ``c`` to ``c + 1``) the angle in radians to
    the previous non-zero chord (0 for a zero chord or the first non-zero one);
    ``closing`` ``(2,)`` the closing angle now and pending (:class:`ClosedCurveTurning` only;
    unused here). ``new_points``, ``new_turns`` and ``pending`` (``i0, i1, c0, c1``: the changed
    points and chords) hold a proposal; ``nb``, ``work`` are basis scratch.
    """

    knots: np.ndarray
    degree: int
    cpw: np.ndarray
    dim: int
    grid: np.ndarray
    points: np.ndarray
    turns: np.ndarray
    closing: np.ndarray
    new_points: np.ndarray
    new_turns: np.ndarray
    pending: np.ndarray
    nb: np.ndarray
    work: np.ndarray


class ClosedCurveTurning(CurveTurning):
    """:class:`CurveTurning` of a closed curve: the energy also counts the angle at the joint of
    the last and the first non-zero chord (``closing``)."""

    __slots__ = ()


class CurveIntegral(NamedTuple):
    """A Gauss integral over the curve's domain and its per-span caches.

    ``code`` one of :data:`INTEGRANDS`; ``scale`` the factor that makes the integral invariant
    under ``t -> a t + b`` (``h`` for ``int |C'|^2 dt``, ``h**3`` for ``int |C''|^2 dt``, 1
    otherwise; ``h`` the mean knot span); ``gx``, ``gw`` Gauss-Legendre nodes and weights on
    ``[-1, 1]``; ``spans`` ``(n_basis,)`` the integral over span ``s`` (0 for empty spans);
    ``new_spans`` and ``pending`` (``s0, s1``) a proposal; ``ders``, ``ndu``, ``a``, ``left``,
    ``right`` basis scratch, ``h`` ``(5, 4)`` scratch for the homogeneous derivatives.
    """

    knots: np.ndarray
    degree: int
    cpw: np.ndarray
    dim: int
    code: int
    scale: float
    gx: np.ndarray
    gw: np.ndarray
    spans: np.ndarray
    new_spans: np.ndarray
    pending: np.ndarray
    ders: np.ndarray
    ndu: np.ndarray
    a: np.ndarray
    left: np.ndarray
    right: np.ndarray
    h: np.ndarray


class CurveDistance(NamedTuple):
    """Distance from ``point`` ``(3,)`` to the curve: the minimum over the tessellation ``grid``,
    refined by ``n_refine`` halving steps. ``value`` ``(2,)`` now and pending; ``points``
    ``(m, 3)``, ``nb``, ``work``, ``acc`` scratch."""

    knots: np.ndarray
    degree: int
    cpw: np.ndarray
    dim: int
    grid: np.ndarray
    point: np.ndarray
    n_refine: int
    value: np.ndarray
    points: np.ndarray
    nb: np.ndarray
    work: np.ndarray
    acc: np.ndarray


# --------------------------------------------------------------------------------------------
# shared by the three
# --------------------------------------------------------------------------------------------
@helper
def _set_free(M, x):
    p = M.degree
    for i in range(x.shape[0]):
        M.knots[p + 1 + i] = x[i]


@helper
def _reject(M, j, v_old):
    M.knots[M.degree + 1 + j] = v_old


@helper
def _points(knots, p, cpw, dim, grid, nb, work, i0, i1, out):
    """The curve at ``grid[i0..i1]`` (inclusive) into ``out[i0..i1]``, padded to 3 coordinates.

    The span walks along the sorted grid from the one :func:`find_span` gives at ``grid[i0]``,
    so every point gets the same span (and the same bits) in a full and in a partial pass.
    (The helpers take arrays, not records: a function taking a record passes all of its
    fields, which costs compile time.)
    """
    n_basis = knots.shape[0] - p - 1
    s = find_span(knots, p, grid[i0])
    for i in range(i0, i1 + 1):
        u = grid[i]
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
        out[i, 0] = ax * inv
        out[i, 1] = ay * inv
        out[i, 2] = az * inv


# --------------------------------------------------------------------------------------------
# the curvature integral
# --------------------------------------------------------------------------------------------
@helper
def _turns(pts, newp, turns, planar, i0, i1, c0, out):
    """Angles of the chords from ``c0`` on, points ``i0..i1`` read from ``new_points``.

    Writes ``out[c]`` for ``c = c0 .. c1`` where ``c1`` is the first non-zero chord after
    ``i1`` (or the last chord) and returns ``(c1, old sum, new sum)`` over that range.
    """
    last = pts.shape[0] - 2
    have = False
    px = py = pz = 0.0
    c = c0 - 1
    while c >= 0:  # the previous non-zero chord (points before i0 are unchanged)
        px = pts[c + 1, 0] - pts[c, 0]
        py = pts[c + 1, 1] - pts[c, 1]
        pz = pts[c + 1, 2] - pts[c, 2]
        if px * px + py * py + pz * pz != 0.0:
            have = True
            break
        c -= 1
    old = 0.0
    new = 0.0
    if c0 >= i0:  # the point the chords start from
        qx, qy, qz = newp[c0, 0], newp[c0, 1], newp[c0, 2]
    else:
        qx, qy, qz = pts[c0, 0], pts[c0, 1], pts[c0, 2]
    c = c0
    while c <= last:
        if c < i1:
            x, y, z = newp[c + 1, 0], newp[c + 1, 1], newp[c + 1, 2]
        else:
            x, y, z = pts[c + 1, 0], pts[c + 1, 1], pts[c + 1, 2]
        dx = x - qx
        dy = y - qy
        dz = z - qz
        qx, qy, qz = x, y, z
        t = 0.0
        nonzero = dx * dx + dy * dy + dz * dz != 0.0
        if nonzero:
            if have:
                t = chord_angle(px, py, pz, dx, dy, dz, planar)
            have = True
            px, py, pz = dx, dy, dz
        old += turns[c]
        new += t
        out[c] = t
        if c > i1 and nonzero:
            break
        c += 1
    return (c if c < last else last), old, new  # no min(): one compilation less


@helper
def _closing(pts, newp, planar, i0, i1):
    """The angle at the joint of the last and the first non-zero chord (points ``i0..i1`` from
    ``newp``); 0 when every chord is zero."""
    m = pts.shape[0]
    fx = fy = fz = 0.0
    found = False
    for c in range(m - 1):
        a = newp if i0 <= c <= i1 else pts
        b = newp if i0 <= c + 1 <= i1 else pts
        fx = b[c + 1, 0] - a[c, 0]
        fy = b[c + 1, 1] - a[c, 1]
        fz = b[c + 1, 2] - a[c, 2]
        if fx * fx + fy * fy + fz * fz != 0.0:
            found = True
            break
    if not found:
        return 0.0
    for c in range(m - 2, -1, -1):
        a = newp if i0 <= c <= i1 else pts
        b = newp if i0 <= c + 1 <= i1 else pts
        lx = b[c + 1, 0] - a[c, 0]
        ly = b[c + 1, 1] - a[c, 1]
        lz = b[c + 1, 2] - a[c, 2]
        if lx * lx + ly * ly + lz * lz != 0.0:
            return chord_angle(lx, ly, lz, fx, fy, fz, planar)
    return 0.0


@inlined
def _turn_sum(turns):
    total = 0.0
    for c in range(turns.shape[0]):
        total += turns[c]
    return total


@helper
def _turning_resum(M):
    return _turn_sum(M.turns) * DEG


@helper
def _turning_full(M):
    m = M.grid.shape[0]
    z = np.int64(0)
    _points(M.knots, M.degree, M.cpw, M.dim, M.grid, M.nb, M.work, z, m - 1, M.new_points)
    _turns(M.points, M.new_points, M.turns, M.dim < 3, z, m - 1, z, M.turns)
    for i in range(m):
        for c in range(3):
            M.points[i, c] = M.new_points[i, c]
    return _turn_sum(M.turns) * DEG  # not _turning_resum(M): that is compiled for resum too


@inlined
def _turning_change(M, j, v):
    """Move free knot ``j`` to ``v``: the new points and chord angles into the pending buffers;
    returns ``(new - old, i0, i1)``, the change of the chords' turning in radians and the
    points ``i0..i1`` that moved (none if ``i0 > i1``)."""
    p = M.degree
    k = p + 1 + j
    M.knots[k] = v
    i0, i1 = window(M.grid, M.knots[k - p], M.knots[k + p])
    pend = M.pending
    if i0 > i1:  # no tessellation point sees the move
        pend[0] = 1
        pend[1] = 0
        pend[2] = 1
        pend[3] = 0
        return 0.0, i0, i1
    _points(M.knots, M.degree, M.cpw, M.dim, M.grid, M.nb, M.work, i0, i1, M.new_points)
    c0 = i0 - 1 if i0 > 0 else i0  # i0 >= 0; no max(): one compilation less
    c1, old, new = _turns(M.points, M.new_points, M.turns, M.dim < 3, i0, i1, c0, M.new_turns)
    pend[0] = i0
    pend[1] = i1
    pend[2] = c0
    pend[3] = c1
    return new - old, i0, i1


@helper
def _turning_delta(M, j, v):
    return _turning_change(M, j, v)[0] * DEG


@helper
def _turning_accept(M):
    pend = M.pending
    for i in range(pend[0], pend[1] + 1):
        for c in range(3):
            M.points[i, c] = M.new_points[i, c]
    for c in range(pend[2], pend[3] + 1):
        M.turns[c] = M.new_turns[c]


_metric.register(CurveTurning, full=_turning_full, resum=_turning_resum, delta=_turning_delta,
                 accept=_turning_accept, reject=_reject, set_free=_set_free)


@helper
def _closed_resum(M):
    return (_turn_sum(M.turns) + M.closing[0]) * DEG


@helper
def _closed_full(M):
    _turning_full(M)
    z = np.int64(0)
    M.closing[0] = _closing(M.points, M.new_points, M.dim < 3, z, z - 1)
    return (_turn_sum(M.turns) + M.closing[0]) * DEG


@helper
def _closed_delta(M, j, v):
    d, i0, i1 = _turning_change(M, j, v)
    if i0 > i1:
        M.closing[1] = M.closing[0]
        return 0.0
    M.closing[1] = _closing(M.points, M.new_points, M.dim < 3, i0, i1)
    return (d + (M.closing[1] - M.closing[0])) * DEG


@helper
def _closed_accept(M):
    _turning_accept(M)
    M.closing[0] = M.closing[1]


_metric.register(ClosedCurveTurning, full=_closed_full, resum=_closed_resum,
                 delta=_closed_delta, accept=_closed_accept, reject=_reject,
                 set_free=_set_free)


# --------------------------------------------------------------------------------------------
# Gauss integrals
# --------------------------------------------------------------------------------------------
@helper
def _span_integral(M, s):
    """The integrand of ``M.code`` over span ``s`` (Gauss-Legendre), unscaled; 0 if empty."""
    knots = M.knots
    p = M.degree
    cpw = M.cpw
    dim = M.dim
    a = knots[s]
    b = knots[s + 1]
    if b <= a:
        return 0.0
    ders = M.ders
    code = M.code
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    total = 0.0
    h0 = M.h[0]
    h1 = M.h[1]
    h2 = M.h[2]
    nd = np.int64(2)
    c1 = M.h[3]
    c2 = M.h[4]
    for g in range(M.gx.shape[0]):
        u = mid + half * M.gx[g]
        basis_ders_work(knots, p, s, u, nd, ders, M.ndu, M.a, M.left, M.right)
        M.h[:] = 0.0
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
            c0 = h0[c] / w0
            c1[c] = (h1[c] - w1 * c0) / w0
            c2[c] = (h2[c] - 2.0 * w1 * c1[c] - w2 * c0) / w0
        s1 = c1[0] * c1[0] + c1[1] * c1[1] + c1[2] * c1[2]
        if code == LENGTH:
            f = math.sqrt(s1)
        elif code == APPROX_LENGTH:
            f = s1
        elif code == APPROX_CURVATURE:
            f = c2[0] * c2[0] + c2[1] * c2[1] + c2[2] * c2[2]
        elif s1 == 0.0:  # ELASTIC at a stationary point
            f = 0.0
        else:  # ELASTIC: |C' x C''|^2 / |C'|^5
            x = c1[1] * c2[2] - c1[2] * c2[1]
            y = c1[2] * c2[0] - c1[0] * c2[2]
            z = c1[0] * c2[1] - c1[1] * c2[0]
            f = (x * x + y * y + z * z) / (s1 * s1 * math.sqrt(s1))
        total += half * M.gw[g] * f
    return total


@helper
def _integral_resum(M):
    total = 0.0
    for s in range(M.spans.shape[0]):
        total += M.spans[s]
    return M.scale * total


@helper
def _integral_full(M):
    p = M.degree
    for s in range(p, M.spans.shape[0]):
        M.spans[s] = _span_integral(M, s)
    return _integral_resum(M)


@helper
def _integral_delta(M, j, v):
    p = M.degree
    k = p + 1 + j
    M.knots[k] = v
    s0 = max(k - p, p)
    s1 = min(k + p - 1, M.spans.shape[0] - 1)
    d = 0.0
    for s in range(s0, s1 + 1):
        e = _span_integral(M, s)
        M.new_spans[s] = e
        d += e - M.spans[s]
    M.pending[0] = s0
    M.pending[1] = s1
    return M.scale * d


@helper
def _integral_accept(M):
    for s in range(M.pending[0], M.pending[1] + 1):
        M.spans[s] = M.new_spans[s]


_metric.register(CurveIntegral, full=_integral_full, resum=_integral_resum,
                 delta=_integral_delta, accept=_integral_accept, reject=_reject,
                 set_free=_set_free)


# --------------------------------------------------------------------------------------------
# distance to a point
# --------------------------------------------------------------------------------------------
@helper
def _point_at(M, u, out):
    """The curve at one parameter ``u`` into ``out`` ``(3,)``."""
    knots = M.knots
    p = M.degree
    cpw = M.cpw
    dim = M.dim
    acc = M.acc
    s = find_span(knots, p, u)
    basis_funs(knots, p, s, u, M.nb, M.work)
    for c in range(dim + 1):
        acc[c] = 0.0
    for j in range(p + 1):
        b = M.nb[j]
        row = s - p + j
        for c in range(dim + 1):
            acc[c] += b * cpw[row, c]
    inv = 1.0 / acc[dim]
    for c in range(3):
        out[c] = acc[c] * inv if c < dim else 0.0


@helper
def _distance_now(M):
    """Minimum distance from ``point`` over the tessellation, refined by a halving search."""
    grid = M.grid
    m = grid.shape[0]
    pts = M.points
    point = M.point
    _points(M.knots, M.degree, M.cpw, M.dim, grid, M.nb, M.work, np.int64(0), m - 1, pts)
    best = 0
    bd = np.inf
    for i in range(m):
        dx = pts[i, 0] - point[0]
        dy = pts[i, 1] - point[1]
        dz = pts[i, 2] - point[2]
        d = dx * dx + dy * dy + dz * dz
        if d < bd:
            bd = d
            best = i
    lo = grid[0]
    hi = grid[m - 1]
    u = grid[best]
    h = (hi - lo) / (m - 1)
    tmp = np.empty(3)
    for _ in range(M.n_refine):
        h *= 0.5
        for sgn in (-1.0, 1.0):
            x = min(max(u + sgn * h, lo), hi)
            _point_at(M, x, tmp)
            dx = tmp[0] - point[0]
            dy = tmp[1] - point[1]
            dz = tmp[2] - point[2]
            d = dx * dx + dy * dy + dz * dz
            if d < bd:
                bd = d
                u = x
    return math.sqrt(bd)


@helper
def _distance_full(M):
    M.value[0] = _distance_now(M)
    return M.value[0]


@helper
def _distance_delta(M, j, v):
    """A full evaluation: the minimum has no per-span contributions."""
    M.knots[M.degree + 1 + j] = v
    M.value[1] = _distance_now(M)
    return M.value[1] - M.value[0]


_metric.register(CurveDistance, full=_distance_full, resum=value_resum, delta=_distance_delta,
                 accept=value_accept, reject=_reject, set_free=_set_free)
