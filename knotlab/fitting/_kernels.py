"""Compiled kernels of the curve fit (numba): fixed-knot solves, Jacobians, the two LM pumps.

Private, trusted path (inputs validated by :mod:`knotlab.fitting.curve`): parameters ``u``
sorted and inside the domain, knots non-decreasing, arrays float64 and C-contiguous. Basis
values come from the one basis evaluator, :func:`knotlab.geometry._kernels.basis_funs`; the
Levenberg-Marquardt steps from the one engine, :mod:`knotlab.fitting._lm`, driven by the two
pumps at the end: :func:`run_knots` (the knots, variable projection) and :func:`run_joint`
(control points and log-weights of a NURBS on its true residual, with or without its knots:
the polish and the joint refinement).

B-spline or NURBS
-----------------
``z`` is Elsässer's per-point blocks ``(m, q, q)`` for a NURBS and an empty ``(0, q, q)`` array
for a B-spline; the kernels branch on its length at run time (helpers that need no blocks take
a ``rational`` flag), so one compiled specialisation serves both and a NURBS fit, which
searches the knots on the B-spline's residual first, compiles the knot pump once. Kernels
take arguments of one type each (no literal or duplicate specialisations) and allocate little;
``error_model="numpy"``: a division by zero gives inf/NaN, which the engine treats as a
rejected step, never an exception.

Cold start: three decorators (:data:`._lm._HELPER`, :data:`._lm._ENTRY`, ``inline``), all
without numba's reference counting (``_nrt=False``: no kernel here allocates an array, and the
incref/decref of every array handled was about a tenth of the compile time). A function that
only compiled code calls is a *helper*: compiled once, without the CPython and C wrappers
nobody calls (each costs compile time, most for a function of many arrays). Entry points called
from Python keep the CPython wrapper only. Only loop-free wrappers and one-liners (the record
unpacking of ``solve_knots``, ``knot_jacobian``, ``lm_next``; ``_fd_step``) and a few loops
with one call site per compiled function (``add_block``, ``_centre_clip``, ``_lm.finite``,
``_lm.raw_knots``, ``_lm.raw_chain``: as helpers, not faster) are inlined at numba-IR level
(``inline="always"``); inlining re-reads the callee's bytecode and retypes it at every call
site, which costs more compile time than a function of its own, even for a three-line loop
(measured: ``_fill``, ``_copy``, the two
bisections and ``residual_sums`` as helpers instead of inlined at their ~20 call sites, 0.5 s
of CPU less; ``_point_value`` or ``_record`` inlined, 0.3-0.5 s more; the Levenberg-Marquardt
step inlined made ``lm_next`` compile in 1.9 s, as a helper in 1.3 s; ``_knot_jacobian``
inlined into the knot pump cost 6.8 s against 5.2 s for the two). LLVM inlines the small
helpers at -O3 all the same (warm speed unchanged). A helper with one caller is written out in
it instead when that saves the helper's own compilation (the step's Cholesky solve in
``_lm._lm_next``: 0.5 s less). No ``min``/``max`` builtins (an overload compiled again in every
calling context), no literal arguments (a second specialisation) and no integer power with a
variable exponent (numba compiles a function for it). Integer and boolean loop variables start
as ``np.int64(0)``/``np.bool_(True)``, not ``0``/``True``: a literal that the loop's back edge
widens to ``int64`` costs the whole function one more round of type inference (all
constraints resolved again). Scalar functions come from :mod:`math` (``math.sqrt``, not
``np.sqrt``): numba lowers both to the same code, but a NumPy ufunc on a scalar takes longer to
type.

Unknowns
--------
Per basis function ``j`` there are ``q`` unknowns, stored at ``y[j*q : (j+1)*q]``:

* B-spline: ``q = dim``, the control point; the normal equations ``G c = N^T M`` with the Gram
  matrix ``G = sum_i N(u_i) N(u_i)^T`` ``(n, degree + 1)`` band, shared by the coordinates;
* NURBS: ``q = dim + 1``, the homogeneous control point ``(w*P, w)``; Elsässer's system (eq.
  6-12) ``sum_i N_a(u_i) N_b(u_i) Z_i`` with ``Z_i = I - c_i (M_i, 1)(M_i, 1)^T``,
  ``c_i = 1/(1 + |M_i|^2)``, plus ``lambda`` times the Gram matrix of the basis on the weight
  entries; right-hand side ``lambda sum_i N_a(u_i)`` on the weights.

Matrices are symmetric banded, stored lower: ``band[r, k] = M[r, r - k]``, bandwidth
``(degree + 1) * q - 1`` (a NURBS) or ``degree`` (the Gram matrix).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from ..geometry._kernels import basis_funs, find_span
from . import _lm as L

_RIDGE = 1e-13
#: smallest pivot (times the largest diagonal entry) of band_chol's ridge-free attempt
_PIVOT = 1e-12
_INLINE = L._INLINE
_HELPER = L._HELPER
_ENTRY = L._ENTRY


# --------------------------------------------------------------------------------------------
# basis and banded linear algebra
# --------------------------------------------------------------------------------------------
@njit(**_ENTRY)
def basis_rows(knots, degree, u, spans, vals, work):
    """Spans ``(m,)`` and the ``degree + 1`` non-zero basis values ``(m, degree + 1)`` at ``u``.

    ``work`` ``(2, degree + 1)`` is scratch.
    """
    for i in range(u.shape[0]):
        s = find_span(knots, degree, u[i])
        spans[i] = s
        basis_funs(knots, degree, s, u[i], vals[i], work)


@njit(**_HELPER)
def _fill(a, value):
    """Every entry of the 1-d or 2-d array ``a`` set to ``value`` (loops: no shape checks)."""
    b = a.reshape(a.size)
    for i in range(b.shape[0]):
        b[i] = value


@njit(**_HELPER)
def _copy(dst, src):
    """``dst[...] = src`` for C-contiguous arrays of one size (loops: no shape checks)."""
    d = dst.reshape(dst.size)
    s = src.reshape(src.size)
    for i in range(d.shape[0]):
        d[i] = s[i]


@njit(**_HELPER)
def _first_at_least(u, v):
    """The first index ``i`` with ``u[i] >= v`` (``u`` sorted)."""
    lo, hi = np.int64(0), u.shape[0]  # (not ``0``: a literal is retyped)
    while lo < hi:
        mid = (lo + hi) >> 1
        if u[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(**_HELPER)
def _first_above(u, v):
    """The first index ``i`` with ``u[i] > v`` (``u`` sorted)."""
    lo, hi = np.int64(0), u.shape[0]  # (not ``0``: a literal is retyped)
    while lo < hi:
        mid = (lo + hi) >> 1
        if u[mid] <= v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(**_HELPER)
def band_chol(band, low):
    """Lower banded Cholesky factor of an SPD band matrix into ``low``; ``False`` if it fails.

    First without a ridge, accepting every pivot above ``_PIVOT`` times the largest diagonal
    entry, so a well-posed system is solved as it is (no bias, however badly conditioned up
    to about ``1 / _PIVOT``). Only if that fails (a singular matrix, e.g. a basis function
    with no data in its support) a ridge of ``1e-13``, then ``1e-9``, then ``1e-5`` times the
    largest diagonal entry is added.
    """
    n, w = band.shape
    bw = w - 1
    big = 0.0
    for i in range(n):
        d = abs(band[i, 0])
        if d > big:  # no max(): a builtin is compiled once more in every calling context
            big = d
    if not (big > 0.0 and big < np.inf):
        return False
    for attempt in range(4):
        # (a table, not ``1e4 ** (attempt - 1)``: an integer power compiles a function more)
        ridge = 0.0 if attempt == 0 else _RIDGE * big * (
            1.0 if attempt == 1 else (1e4 if attempt == 2 else 1e8))
        floor = _PIVOT * big if attempt == 0 else ridge * 1e-3
        ok = True
        for i in range(n):
            k0 = i if i < bw else bw
            for k in range(k0, 0, -1):
                j = i - k
                s = band[i, k]
                for ll in range(i - k0, j):
                    s -= low[i, i - ll] * low[j, j - ll]
                low[i, k] = s / low[j, 0]
            s = band[i, 0] + ridge
            for ll in range(i - k0, i):
                s -= low[i, i - ll] ** 2
            if not s > floor:  # also catches NaN
                ok = False
                break
            low[i, 0] = math.sqrt(s)
        if ok:
            return True
    return False


@njit(**_HELPER)
def band_subst(low, rhs, out):
    """Solve ``L L^T x = rhs`` for one vector ``rhs`` ``(n,)`` into ``out`` ``(n,)``."""
    n, w = low.shape
    bw = w - 1
    for i in range(n):
        s = rhs[i]
        l0 = i - bw if i - bw > 0 else 0
        for ll in range(l0, i):
            s -= low[i, i - ll] * out[ll]
        out[i] = s / low[i, 0]
    for i in range(n - 1, -1, -1):
        s = out[i]
        l1 = i + bw + 1 if i + bw + 1 < n else n
        for ll in range(i + 1, l1):
            s -= low[ll, ll - i] * out[ll]
        out[i] = s / low[i, 0]


# --------------------------------------------------------------------------------------------
# the linear system of one knot vector (B-spline or Elsässer's NURBS)
# --------------------------------------------------------------------------------------------
@njit(**_INLINE)
def add_block(a_band, b_band, ja, jb, scale, blocks, t, bval, q):
    """Add ``scale * blocks[t]`` (a symmetric ``(q, q)`` block) at the basis pair ``(ja, jb)``,
    ``ja >= jb``, of Elsässer's band ``A``, and ``bval`` at its weight entry of ``B``.

    The one place that knows the band layout of ``(A, B)``; the curve's and the surface's
    assemblies (:mod:`._surface_kernels`) add their blocks here (``blocks`` 3-D and indexed, so
    no array view is made in the hot loop).
    """
    off = (ja - jb) * q
    r0 = ja * q
    for c1 in range(q):
        # columns jb*q + c2 <= r: all c2 off the diagonal block, c2 <= c1 on it
        top = q - 1 if ja > jb else c1
        for c2 in range(top + 1):
            a_band[r0 + c1, off + c1 - c2] += scale * blocks[t, c1, c2]
    b_band[r0 + q - 1, off] += bval


@njit(**_HELPER)
def _add_point(a_band, b_band, rhs, s, nv, degree, y_data, z_data, i, q, sign):
    """Add (``sign=1``) or remove (``-1``) point ``i`` with basis ``nv`` on span ``s``."""
    p = degree
    bspline = z_data.shape[0] == 0
    for a in range(p + 1):
        ja = s - p + a
        na = nv[a] * sign
        if bspline:  # the Gram matrix G (n, p + 1), shared by the coordinates
            for c in range(q):
                rhs[ja * q + c] += na * y_data[i, c]
            for b in range(a + 1):
                a_band[ja, a - b] += na * nv[b]
        else:
            rhs[ja * q + q - 1] += na
            for b in range(a + 1):
                nn = na * nv[b]
                add_block(a_band, b_band, ja, s - p + b, nn, z_data, i, nn, q)


@njit(**_HELPER)
def _assemble(spans, vals, degree, y_data, z_data, q, a_band, b_band, rhs):
    """Band matrices ``A`` (and Elsässer's ``B``) and the right-hand side ``r`` (overwritten)."""
    _fill(a_band, 0.0)
    _fill(b_band, 0.0)
    _fill(rhs, 0.0)
    for i in range(spans.shape[0]):
        _add_point(a_band, b_band, rhs, spans[i], vals[i], degree, y_data, z_data, i, q, 1.0)


@njit(**_HELPER)
def _solve(a_band, b_band, rhs, q, rational, lam0, wtol, y, low, mat, r):
    """Coefficients ``y``; returns the ``lambda`` used (``0`` for a B-spline), ``-1`` failed.

    For a NURBS, ``lambda`` starts at ``lam0`` and grows tenfold until every weight exceeds
    ``wtol`` times the largest (as ``lambda -> inf`` the weights tend to the least-squares fit
    of 1, which is exactly 1). ``low``, ``mat``, ``r`` are scratch (:class:`SolveScratch`).
    """
    if not rational:  # G c = r for each coordinate (r: (n,) scratch)
        if not band_chol(a_band, low):
            return -1.0
        for c in range(q):
            for j in range(r.shape[0]):
                r[j] = rhs[j * q + c]
            band_subst(low, r, r)
            for j in range(r.shape[0]):
                y[j * q + c] = r[j]
        return 0.0
    lam = lam0
    n = rhs.shape[0] // q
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
                if w > wmax:
                    wmax = w
                if w < wmin:
                    wmin = w
            if wmax > 0 and wmin > wtol * wmax:
                return lam
        lam *= 10.0
    return -1.0


@njit(**_HELPER)
def _point_value(s, nv, degree, y, q, rational, out):
    """The curve's point ``(dim,)`` into ``out[:dim]`` from basis ``nv`` on span ``s``."""
    p = degree
    for c in range(q):
        out[c] = 0.0
    base0 = (s - p) * q
    for a in range(p + 1):
        b = nv[a]
        for c in range(q):
            out[c] += b * y[base0 + a * q + c]
    if rational:
        inv = 1.0 / out[q - 1]
        for c in range(q - 1):
            out[c] *= inv


class SolveScratch(NamedTuple):
    """Buffers of :func:`solve_knots`: the band system ``a_band``, ``b_band`` (``(1, 1)`` for a
    B-spline), ``rhs``, a Cholesky factor ``low``, ``mat``/``rr`` for Elsässer's ``lambda``
    loop, a point ``buf`` ``(q,)``, basis scratch ``work`` ``(2, p + 1)`` and ``nv``
    ``(p + 1,)``."""

    a_band: np.ndarray
    b_band: np.ndarray
    rhs: np.ndarray
    low: np.ndarray
    mat: np.ndarray
    rr: np.ndarray
    buf: np.ndarray
    work: np.ndarray
    nv: np.ndarray


def solve_scratch(n_basis: int, degree: int, dim: int, rational: bool) -> SolveScratch:
    """:class:`SolveScratch` for ``n_basis`` basis functions."""
    q = dim + (1 if rational else 0)
    nq = n_basis * q
    band = (nq, (degree + 1) * q) if rational else (n_basis, degree + 1)
    big = band if rational else (1, 1)
    return SolveScratch(np.zeros(band), np.zeros(big), np.zeros(nq), np.zeros(band),
                        np.zeros(big), np.zeros(nq if rational else n_basis), np.zeros(q),
                        np.zeros((2, degree + 1)), np.zeros(degree + 1))


@njit(**_INLINE)
def solve_knots(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res, sc):
    """Basis, solve and residuals ``X(u_i) - M_i`` at one knot vector into ``spans, vals, y,
    res`` (``sc``: :class:`SolveScratch`). Returns the ``lambda`` of Elsässer's solve (``0`` for
    a B-spline), ``-1`` if it failed."""
    return _solve_knots(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res,
                        sc.a_band, sc.b_band, sc.rhs, sc.low, sc.mat, sc.rr, sc.buf, sc.work)


@njit(**_ENTRY)
def _solve_knots(knots, degree, u, y_data, z_data, lam0, wtol, spans, vals, y, res, a_band,
                 b_band, rhs, low, mat, rr, buf, work):
    """:func:`solve_knots` on the scratch arrays (compiled helpers take arrays, not records)."""
    p = degree
    m, dim = y_data.shape
    rational = z_data.shape[0] > 0
    q = dim + 1 if rational else dim
    basis_rows(knots, p, u, spans, vals, work)
    _assemble(spans, vals, p, y_data, z_data, q, a_band, b_band, rhs)
    lam = _solve(a_band, b_band, rhs, q, rational, lam0, wtol, y, low, mat, rr)
    if lam >= 0:
        for i in range(m):
            _point_value(spans[i], vals[i], p, y, q, rational, buf)
            for c in range(dim):
                res[i, c] = buf[c] - y_data[i, c]
    return lam


@njit(**_ENTRY)
def lsq_qr(spans, vals, degree, y_data, y, res, rb, cb, h, yi):
    """B-spline least squares by Givens rotations of the design matrix's rows (FITPACK's way,
    no normal equations: accurate for a badly conditioned basis), coefficients ``y``
    ``(n * dim,)`` and residuals ``res`` ``(m, dim)``; ``False`` if the basis is singular.

    Scratch: the upper band ``rb`` ``(n, p + 1)``, the rotated right-hand side ``cb``
    ``(n, dim)``, a row ``h`` ``(p + 1,)`` and its data ``yi`` ``(dim,)``.
    """
    p = degree
    n, dim = cb.shape
    _fill(rb, 0.0)
    _fill(cb, 0.0)
    big = 0.0
    for i in range(spans.shape[0]):
        s0 = spans[i] - p
        for a in range(p + 1):
            h[a] = vals[i, a]
        for c in range(dim):
            yi[c] = y_data[i, c]
        for a in range(p + 1):
            j = s0 + a
            if h[a] == 0.0:
                continue
            piv = rb[j, 0]
            if piv == 0.0:  # an empty row of R takes the rest of this row
                for k in range(p + 1 - a):
                    rb[j, k] = h[a + k]
                for c in range(dim):
                    cb[j, c] = yi[c]
                break
            rr = math.hypot(piv, h[a])
            cs, sn = piv / rr, h[a] / rr
            rb[j, 0] = rr
            for k in range(1, p + 1 - a):
                tmp = rb[j, k]
                rb[j, k] = cs * tmp + sn * h[a + k]
                h[a + k] = cs * h[a + k] - sn * tmp
            for c in range(dim):
                tmp = cb[j, c]
                cb[j, c] = cs * tmp + sn * yi[c]
                yi[c] = cs * yi[c] - sn * tmp
    for j in range(n):
        d = abs(rb[j, 0])
        if d > big:
            big = d
    for j in range(n - 1, -1, -1):
        if not abs(rb[j, 0]) > 1e-10 * big:  # also catches NaN
            return False
        for c in range(dim):
            acc = cb[j, c]
            kend = n - j if n - j < p + 1 else p + 1
            for k in range(1, kend):
                acc -= rb[j, k] * y[(j + k) * dim + c]
            y[j * dim + c] = acc / rb[j, 0]
    for i in range(spans.shape[0]):
        s0 = spans[i] - p
        for c in range(dim):
            acc = -y_data[i, c]
            for a in range(p + 1):
                acc += vals[i, a] * y[(s0 + a) * dim + c]
            res[i, c] = acc
    return True


@njit(**_INLINE)
def _fd_step(knots, j, h):
    """Forward-difference step of knot ``j``: ``h``, or ``-h`` where the next knot is closer
    than ``h``; ``0`` if neither keeps the knots ordered."""
    if knots[j] + h > knots[j + 1]:
        h = -h
    if knots[j] + h < knots[j - 1]:
        return 0.0
    return h


class JacobianScratch(NamedTuple):
    """Buffers of :func:`knot_jacobian` for ``K`` interior knots: the updated system ``a2``,
    ``b2``, ``r2``, the columns' coefficients ``ys`` ``(K, n_basis*q)``, ``ok``, ``lo``, ``hi``
    (int), moved knot vectors ``kts``, ``step``, ``yk``, the outputs ``jtj`` ``(K, K)``,
    ``jtr``, ``colsum`` ``(K,)``, a row buffer ``row`` ``(K, dim)`` and the progress ``prog``
    (next column, next point) of a Jacobian computed over several calls."""

    a2: np.ndarray
    b2: np.ndarray
    r2: np.ndarray
    ys: np.ndarray
    ok: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    kts: np.ndarray
    step: np.ndarray
    yk: np.ndarray
    jtj: np.ndarray
    jtr: np.ndarray
    colsum: np.ndarray
    row: np.ndarray
    prog: np.ndarray


def jacobian_scratch(n_knots: int, degree: int, dim: int, rational: bool) -> JacobianScratch:
    """:class:`JacobianScratch` for ``n_knots`` interior knots."""
    q = dim + (1 if rational else 0)
    n_basis = n_knots + degree + 1
    nq = n_basis * q
    band = (nq, (degree + 1) * q) if rational else (n_basis, degree + 1)
    nk = n_knots
    return JacobianScratch(
        np.zeros(band), np.zeros(band if rational else (1, 1)), np.zeros(nq),
        np.zeros((nk, nq)), np.zeros(nk, np.int64), np.zeros(nk, np.int64),
        np.zeros(nk, np.int64), np.zeros((nk, n_basis + degree + 1)), np.zeros(nk),
        np.zeros(nq), np.zeros((nk, nk)), np.zeros(nk), np.zeros(nk), np.zeros((nk, dim)),
        np.zeros(2, np.int64))


@njit(**_INLINE)
def knot_jacobian(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res, sc, jc,
                  w_window, w_point, budget):
    """Forward-difference Jacobian products of the residuals w.r.t. the interior knots.

    Each interior knot moves by ``h`` (sign chosen so the knots stay ordered); only the points
    in the support window of the moved knot get new basis values, the band system is updated
    there and solved again (a NURBS at the base state's ``lambda``: the derivative of one smooth
    branch); then one pass over the points accumulates ``JtJ (K, K)``, ``Jtr (K,)`` and the
    column sums ``sum_i J_i (K,)`` into ``jc`` (:class:`JacobianScratch`) without storing
    ``J``. ``spans, vals, y, res`` are the base state from :func:`solve_knots` (whose scratch
    ``sc`` is reused).

    Resumable: ``jc.prog`` holds the next column and the next point; the call stops once it has
    spent ``budget`` work units (``w_window`` per point of a column's window, ``w_point`` per
    point and column of the accumulation) and a later call continues. Returns
    ``(done, n_solves, work)``; a column whose solve failed is zero.
    """
    return _knot_jacobian(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res,
                          sc.a_band, sc.b_band, sc.rhs, sc.low, sc.mat, sc.rr, sc.buf, sc.work,
                          sc.nv, jc.a2, jc.b2, jc.r2, jc.ys, jc.ok, jc.lo, jc.hi, jc.kts,
                          jc.step, jc.yk, jc.jtj, jc.jtr, jc.colsum, jc.row, jc.prog, w_window,
                          w_point, budget)


@njit(**_HELPER)
def _knot_jacobian(knots, degree, u, y_data, z_data, lam, h, spans, vals, y, res, a_band,
                   b_band, rhs, low, mat, rr, buf, work, nv, a2, b2, r2, ys, ok, lo, hi, kts,
                   step, yk, jtj, jtr, colsum, row, prog, w_window, w_point, budget):
    """:func:`knot_jacobian` on the scratch arrays."""
    p = degree
    n_basis = knots.shape[0] - p - 1
    nk = n_basis - p - 1
    m, dim = y_data.shape
    rational = z_data.shape[0] > 0
    q = dim + 1 if rational else dim
    nq = n_basis * q
    n_solves = np.int64(0)
    spent = np.int64(0)
    if prog[0] == 0 and prog[1] == 0:
        _assemble(spans, vals, p, y_data, z_data, q, a_band, b_band, rhs)
        _fill(jtj, 0.0)
        _fill(jtr, 0.0)
        _fill(colsum, 0.0)
        _fill(row, 0.0)
    while prog[0] < nk and spent < budget:
        k = prog[0]
        prog[0] = k + 1
        ok[k] = 0
        lo[k] = 0
        hi[k] = 0
        step[k] = 0.0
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
        _copy(a2, a_band)
        _copy(b2, b_band)
        _copy(r2, rhs)
        for i in range(lo[k], hi[k]):
            _add_point(a2, b2, r2, spans[i], vals[i], p, y_data, z_data, i, q, -1.0)
            s = find_span(kn, p, u[i])
            basis_funs(kn, p, s, u[i], nv, work)
            _add_point(a2, b2, r2, s, nv, p, y_data, z_data, i, q, 1.0)
        n_solves += 1
        spent += w_window * (hi[k] - lo[k])
        if _solve(a2, b2, r2, q, rational, lam, 0.0, yk, low, mat, rr) >= 0:
            for r in range(nq):
                ys[k, r] = yk[r]
            ok[k] = 1
    while prog[0] == nk and prog[1] < m and spent < budget:
        i = prog[1]
        prog[1] = i + 1
        spent += w_point * nk
        for k in range(nk):
            if ok[k] == 0:
                continue
            if lo[k] <= i < hi[k]:
                kn = kts[k]
                s = find_span(kn, p, u[i])
                basis_funs(kn, p, s, u[i], nv, work)
                _point_value(s, nv, p, ys[k], q, rational, buf)
            else:
                _point_value(spans[i], vals[i], p, ys[k], q, rational, buf)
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
    if prog[0] < nk or prog[1] < m:
        return False, n_solves, spent
    for a in range(nk):
        for b in range(a):
            jtj[b, a] = jtj[a, b]
    prog[0] = 0
    prog[1] = 0
    return True, n_solves, spent


# --------------------------------------------------------------------------------------------
# a NURBS on its true residual, variables (knots, P, s = log w)
# --------------------------------------------------------------------------------------------
@njit(**_HELPER)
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


@njit(**_HELPER)
def _rational_cost(spans, vals, degree, pts, logw, y_data, w, nw, x):
    """``(sum |X_i - M_i|^2, sum (X_i - M_i))``; ``inf`` where a weight sum is not positive.

    ``w`` ``(n,)``, ``nw`` ``(p + 1,)``, ``x`` ``(dim,)`` are scratch.
    """
    p = degree
    m, dim = y_data.shape
    for a in range(w.shape[0]):
        w[a] = math.exp(logw[a])
    cost = 0.0
    ressum = 0.0
    for i in range(m):
        if not _rational_point(vals[i], p, w, pts, spans[i] - p, nw, x) > 0:
            return np.inf, 0.0
        for c in range(dim):
            r = x[c] - y_data[i, c]
            cost += r * r
            ressum += r
    return cost, ressum


class JointScratch(NamedTuple):
    """Buffers of :func:`joint_normal` and the joint pump's cost: the outputs ``jtj``, ``jtr``,
    ``colsum``, the knot columns' ``lo``, ``hi`` (int), ``step``, ``kts``, basis ``work``,
    ``nb``, ``nw``, points ``x``, ``xk``, a row's columns ``cols`` (int) and entries ``jv``,
    the weights ``w``, the control-point columns ``pbase`` (int) of a point."""

    jtj: np.ndarray
    jtr: np.ndarray
    colsum: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    step: np.ndarray
    kts: np.ndarray
    work: np.ndarray
    nb: np.ndarray
    nw: np.ndarray
    x: np.ndarray
    xk: np.ndarray
    cols: np.ndarray
    jv: np.ndarray
    w: np.ndarray
    pbase: np.ndarray


def joint_scratch(n_basis: int, n_free: int, degree: int, dim: int) -> JointScratch:
    """:class:`JointScratch` for ``n_basis`` basis functions and ``n_free`` free knots."""
    nvar = n_free + n_basis * (dim + 1)
    p1 = degree + 1
    ne = 2 * p1 + n_free
    return JointScratch(
        np.zeros((nvar, nvar)), np.zeros(nvar), np.zeros(nvar), np.zeros(n_free, np.int64),
        np.zeros(n_free, np.int64), np.zeros(n_free), np.zeros((n_free, n_basis + p1)),
        np.zeros((2, p1)), np.zeros(p1), np.zeros(p1), np.zeros(dim), np.zeros(dim),
        np.zeros(ne, np.int64), np.zeros((ne, dim)), np.zeros(n_basis), np.zeros(p1, np.int64))


@njit(**_INLINE)
def joint_normal(knots, degree, u, n_free, h, pts, logw, y_data, js):
    """Cost, ``JtJ``, ``Jtr``, column sums and residual sum of the true NURBS residuals.

    Unknowns, in column order: the first ``n_free`` interior knots (0: knots fixed, the
    polish), ``P[a, c]`` at ``K + a*dim + c``, ``log w[a]`` at ``K + n*dim + a``. Knot columns are
    forward differences (step ``h``, sign flipped where the next knot is closer) over the
    support window of the moved knot only; control point and weight columns are analytic.
    ``JtJ``, ``Jtr`` and the column sums go to ``js`` (:class:`JointScratch`). Returns
    ``(cost, ressum)``; ``cost`` is ``inf`` if a weight sum is not positive.
    """
    return _joint_normal(knots, degree, u, n_free, h, pts, logw, y_data, js.jtj, js.jtr,
                         js.colsum, js.lo, js.hi, js.step, js.kts, js.work, js.nb, js.nw, js.x,
                         js.xk, js.cols, js.jv, js.w, js.pbase)


@njit(**_HELPER)
def _joint_normal(knots, degree, u, n_free, h, pts, logw, y_data, jtj, jtr, colsum, lo, hi,
                  step, kts, work, nb, nw, x, xk, cols, jv, w, pbase):
    """:func:`joint_normal` on the scratch arrays."""
    p = degree
    m, dim = y_data.shape
    n = pts.shape[0]
    nk = n_free
    _fill(jtj, 0.0)
    _fill(jtr, 0.0)
    _fill(colsum, 0.0)
    for a in range(n):
        w[a] = math.exp(logw[a])
    ressum = 0.0
    for k in range(nk):
        lo[k] = 0
        hi[k] = 0
        step[k] = 0.0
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
    cost = 0.0
    for i in range(m):
        s = find_span(knots, p, u[i])
        basis_funs(knots, p, s, u[i], nb, work)
        s0 = s - p
        if not _rational_point(nb, p, w, pts, s0, nw, x) > 0:
            return np.inf, ressum
        # entries of this point's Jacobian rows (one row per coordinate)
        e = np.int64(0)  # not ``0``: a Literal[int](0) would compile add_residual_row twice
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
    return cost, ressum


@njit(**_HELPER)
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
    :func:`solve_knots` returns them; homogeneous for a NURBS), ``rss`` (R,), ``solves`` (R,)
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
    ``theta`` the free interior knots, ``gaps`` Jupp's gaps, ``tgrad`` grad Tail in the knots,
    ``tgrad_vars`` in the variables, ``dmat`` d knots / d variables, ``sc`` floats
    (lambda, Tail, residual sum), ``cnt`` ints (linear solves, work), and the kernels'
    scratch: ``solve`` (:class:`SolveScratch`) and ``jac`` (:class:`JacobianScratch` for the
    knot pump, :class:`JointScratch` for the joint pump).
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
    solve: SolveScratch
    jac: JacobianScratch | JointScratch


LAM, TL, SSUM = 0, 1, 2
SOLVES, WORK = 0, 1


@njit(**_HELPER)
def residual_sums(res):
    """``(sum r^2, sum r)`` of the residuals ``res`` ``(m, dim)`` (a pump's trial cost)."""
    rss = 0.0
    ssum = 0.0
    for i in range(res.shape[0]):
        for c in range(res.shape[1]):
            rss += res[i, c] ** 2
            ssum += res[i, c]
    return rss, ssum


@njit(**_HELPER)
def homogeneous_into(v, start, n, dim, coef):
    """Homogeneous coefficients ``(w P, w)`` into ``coef`` ``(n*(dim+1),)`` from the
    true-residual variables ``v[start:] = (P (n*dim), log w (n))``, the weights scaled to
    geometric mean 1 (what the true-residual pumps record)."""
    w0 = start + n * dim
    mean = 0.0
    for a in range(n):
        mean += v[w0 + a]
    mean /= n
    for a in range(n):
        wa = math.exp(v[w0 + a] - mean)
        for c in range(dim):
            coef[a * (dim + 1) + c] = v[start + a * dim + c] * wa
        coef[a * (dim + 1) + dim] = wa


@njit(**_HELPER)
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


@njit(**_ENTRY)
def run_knots(st, ws, rec, u, y_data, z_data, degree, raw, alpha, eps, lam0, wtol, h,
              max_solves, w_cost, w_window, w_point, budget):
    """Levenberg-Marquardt over the interior knots (variable projection) for ``budget`` work.

    The variables are Jupp's log gaps (``raw`` false) or the paper's raw knots (``raw`` true;
    sorted and clipped for the basis while ``Tail`` sees them as they are; a run-time flag
    like ``z``'s length, one specialisation for all four cases); residuals ``S + alpha Tail``
    (eq. 17) of the coefficients that :func:`solve_knots` solves for. Stops when the run ends, after
    ``max_solves`` linear solves in all (``BUDGET``), when ``rec`` is full, or once ``budget``
    work units were spent in this call (then a later call resumes exactly, also in the middle
    of a Jacobian); a cost evaluation costs ``w_cost`` units per point, the Jacobian as
    :func:`knot_jacobian` counts it.
    """
    m, dim = y_data.shape
    p = degree
    n_res = m * dim
    x_sc, cnt = ws.sc, ws.cnt
    spent = np.int64(0)
    while spent < budget:
        status = st.i[L.STATUS]
        if status != L.NEED_COST and status != L.NEED_NORMAL:
            break
        if cnt[SOLVES] >= max_solves and ws.jac.prog[0] + ws.jac.prog[1] == 0:
            st.i[L.STATUS] = L.BUDGET  # (never in the middle of a Jacobian)
            break
        if status == L.NEED_COST:
            x = st.trial
            if not raw:
                L.jupp_to_knots(x, ws.theta, ws.gaps)
            else:
                L.raw_knots(x, ws.theta)
            for j in range(ws.theta.shape[0]):
                ws.kn[p + 1 + j] = ws.theta[j]
            lam = -1.0
            if L.finite(ws.theta):
                lam = solve_knots(ws.kn, p, u, y_data, z_data, lam0, wtol, ws.spans, ws.vals,
                                  ws.coef, ws.res, ws.solve)
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost * m
            spent += w_cost * m
            cost = np.inf
            rss = np.inf
            tl = 0.0
            ssum = 0.0
            if lam >= 0:
                rss, ssum = residual_sums(ws.res)
                tl = L.tail(x if raw else ws.theta, eps, ws.tgrad)
                cost = L.penalised_cost(rss, ssum, n_res, tl, alpha)
            if L.lm_next(st, cost, rss):
                x_sc[LAM], x_sc[TL], x_sc[SSUM] = lam, tl, ssum
                if _record(rec, ws.theta, ws.coef, rss, cnt):
                    break
        else:
            done, nj, w = knot_jacobian(ws.kn, p, u, y_data, z_data, x_sc[LAM], h, ws.spans,
                                        ws.vals, ws.coef, ws.res, ws.solve, ws.jac, w_window,
                                        w_point, budget - spent)
            cnt[SOLVES] += nj
            cnt[WORK] += w
            spent += w
            if not done:  # the rest of the Jacobian in the next call
                break
            if not raw:
                L.jupp_chain(ws.gaps, ws.tgrad, ws.dmat, ws.tgrad_vars)
            else:
                L.raw_chain(st.x, ws.dmat)
                for j in range(ws.tgrad.shape[0]):
                    ws.tgrad_vars[j] = ws.tgrad[j]
            L.normal_equations(st, ws.jac.jtj, ws.jac.jtr, ws.jac.colsum, x_sc[SSUM],
                               st.f[L.RSS], n_res, ws.dmat, x_sc[TL], ws.tgrad_vars, alpha)
            L.lm_next(st, 0.0, 0.0)


@njit(**_INLINE)
def _centre_clip(v, start, log_wmax):
    """Centre ``v[start:]`` (log-weights) at zero mean and clip it to ``+-log_wmax``."""
    n = v.shape[0] - start
    mean = 0.0
    for r in range(start, v.shape[0]):
        mean += v[r]
    mean /= n
    for r in range(start, v.shape[0]):
        t = v[r] - mean
        t = -log_wmax if -log_wmax > t else t
        v[r] = log_wmax if log_wmax < t else t


@njit(**_ENTRY)
def run_joint(st, ws, rec, u, y_data, degree, alpha, eps, h, log_wmax, w_cost, w_normal,
              budget):
    """Levenberg-Marquardt on a NURBS's true residual ``S_i = X(t_i) - M_i``.

    Variables ``(z (K), P (n*dim), log w (n))``: Jupp's log gaps of the ``K = len(ws.theta)``
    free interior knots (``K = 0``: knots fixed, the polish; ``ws.kn``, ``ws.spans`` and
    ``ws.vals`` then hold the fixed basis), the control points and the log-weights, which stay
    within ``log_wmax`` of their mean. With free knots the residuals are penalised as in eq. 17.
    Records carry the homogeneous coefficients ``(w P, w)``.
    """
    m, dim = y_data.shape
    p = degree
    nf = ws.theta.shape[0]  # free knots
    n = ws.kn.shape[0] - p - 1
    w0 = nf + n * dim
    n_res = m * dim
    x_sc, cnt, js = ws.sc, ws.cnt, ws.jac
    spent = np.int64(0)
    while spent < budget:
        status = st.i[L.STATUS]
        if status == L.NEED_COST:
            v = st.trial
            if st.i[L.STARTED]:
                _centre_clip(v, w0, log_wmax)
            rss, ssum, tl = np.inf, 0.0, 0.0
            if L.finite(v):
                if nf > 0:
                    L.jupp_to_knots(v[:nf], ws.theta, ws.gaps)
                    for j in range(nf):
                        ws.kn[p + 1 + j] = ws.theta[j]
                    basis_rows(ws.kn, p, u, ws.spans, ws.vals, js.work)
                    tl = L.tail(ws.theta, eps, ws.tgrad)
                rss, ssum = _rational_cost(ws.spans, ws.vals, p, v[nf:w0].reshape((n, dim)),
                                           v[w0:], y_data, js.w, js.nw, js.x)
            cost = L.penalised_cost(rss, ssum, n_res, tl, alpha)
            cnt[SOLVES] += 1
            cnt[WORK] += w_cost * m
            spent += w_cost * m
            if L.lm_next(st, cost, rss):
                x_sc[TL], x_sc[SSUM] = tl, ssum
                homogeneous_into(v, nf, n, dim, ws.coef)
                if _record(rec, ws.theta, ws.coef, rss, cnt):
                    break
        elif status == L.NEED_NORMAL:
            v = st.x
            rss, ressum = joint_normal(ws.kn, p, u, nf, h, v[nf:w0].reshape((n, dim)), v[w0:],
                                       y_data, js)
            cnt[SOLVES] += 1 if 1 > nf else nf
            cnt[WORK] += w_normal * m
            spent += w_normal * m
            if nf > 0:
                L.jupp_chain(ws.gaps, ws.tgrad, ws.dmat, ws.tgrad_vars)
            L.normal_equations(st, js.jtj, js.jtr, js.colsum, ressum, rss, n_res, ws.dmat,
                               x_sc[TL], ws.tgrad_vars, alpha)
            L.lm_next(st, 0.0, 0.0)
        else:
            break
