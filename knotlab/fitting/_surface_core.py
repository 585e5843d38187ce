"""The machinery behind :mod:`knotlab.fitting.surface`: normalised surface data (gridded or
scattered), the knot problem over both knot vectors, the fixed-knot fit with its polish, the
joint refinement, and :class:`SurfaceKind`, which plugs them into the curve's global search
(:func:`knotlab.fitting._search.search`).

Private. As for curves (:mod:`._core`), parameters are mapped to the unit square and the values
to zero mean and unit RMS; ``alpha`` and ``eps`` act in these units. Free knots are one flat
array ``theta``: the ``n_knots[0]`` u-interior knots, then the ``n_knots[1]`` v-interior ones.
Every iterative piece is a chunked generator driven by :class:`._core.LMRun`.
"""

from __future__ import annotations

from collections.abc import Generator
from typing import NamedTuple

import numpy as np

from ..geometry.nurbs import NurbsSurface
from . import _core as C
from . import _kernels as FK
from . import _lm as L
from . import _search as S
from . import _surface_kernels as K

Pair = tuple[int, int]
#: LM steps of the polish on fixed knots: a surface's many weights creep for long (often at the
#: LOG_WMAX bound) and the joint refinement of the final choice continues from the polish
POLISH_ITER = 30


class SurfaceData:
    """Sorted, normalised surface data and their :class:`~._surface_kernels.Layout`.

    Parameters
    ----------
    u, v : ndarray
        Gridded: the axes ``(mu,)``, ``(mv,)``, strictly increasing. Scattered: ``(m,)`` each.
    p : ndarray, shape (m, dim)
        The values; gridded: row-major over the grid (``k = i mv + j``).
    grid : bool
    domain : ((u0, u1), (v0, v1)), optional
        Default: the data's ranges.
    """

    def __init__(self, u: np.ndarray, v: np.ndarray, p: np.ndarray, grid: bool,
                 domain: tuple[tuple[float, float], tuple[float, float]] | None = None):
        self.u, self.v, self.p, self.grid = u, v, p, grid
        (au, bu), (av, bv) = domain or ((float(u.min()), float(u.max())),
                                        (float(v.min()), float(v.max())))
        self.a = (au, av)
        self.width = (bu - au, bv - av)
        uu = np.clip((u - au) / self.width[0], 0.0, 1.0)
        vv = np.clip((v - av) / self.width[1], 0.0, 1.0)
        if grid:
            mu, mv = u.shape[0], v.shape[0]
            ut, vt = uu, vv
            iu = np.repeat(np.arange(mu), mv)
            iv = np.tile(np.arange(mv), mu)
        else:
            ut, iu = np.unique(uu, return_inverse=True)
            vt, iv = np.unique(vv, return_inverse=True)
        iu = iu.astype(np.int64)
        iv = iv.astype(np.int64)
        order = np.argsort(iu, kind="stable").astype(np.int64)
        ptr = np.concatenate([[0], np.cumsum(np.bincount(iu, minlength=ut.shape[0]))])
        self.layout = K.Layout(np.ascontiguousarray(ut, dtype=float),
                               np.ascontiguousarray(vt, dtype=float), iu, iv, order,
                               ptr.astype(np.int64))
        self.center, s = C._center_scale(p)
        self.scale = s if s > 0 else 1.0
        self.y = np.ascontiguousarray((p - self.center) / self.scale)
        self.m, self.dim = self.y.shape
        self._z: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """Distinct u and v parameters."""
        return self.layout.ut.shape[0], self.layout.vt.shape[0]

    def subsample(self, size: int) -> SurfaceData:
        """About ``size`` points, same domain: every r-th row and column of a grid (ends kept),
        evenly spaced points of scattered data (for a coarse search)."""
        dom = ((self.a[0], self.a[0] + self.width[0]), (self.a[1], self.a[1] + self.width[1]))
        if self.grid:
            mu, mv = self.shape
            r = np.sqrt(self.m / size)
            iu = np.unique(np.linspace(0, mu - 1, max(2, int(mu / r))).round().astype(int))
            iv = np.unique(np.linspace(0, mv - 1, max(2, int(mv / r))).round().astype(int))
            p = self.p.reshape(mu, mv, -1)[np.ix_(iu, iv)].reshape(-1, self.dim)
            return SurfaceData(self.u[iu], self.v[iv], p, True, dom)
        idx = np.unique(np.linspace(0, self.m - 1, size).round().astype(np.int64))
        return SurfaceData(self.u[idx], self.v[idx], self.p[idx], False, dom)

    def z(self, rational: bool) -> np.ndarray:
        """Elsässer's per-point factors ``(m, dim + 1)`` (:func:`._core.elsasser_factors`);
        for a B-spline an empty ``(0, dim + 1)`` array (the kernels branch on it at run time,
        so one compiled kernel serves both)."""
        if not rational:
            return np.zeros((0, self.dim + 1))
        if self._z is None:
            self._z = C.elsasser_factors(self.y)
        return self._z

    @staticmethod
    def split(theta: np.ndarray, n_knots: Pair) -> tuple[np.ndarray, np.ndarray]:
        """``theta`` as its u and v interior knots."""
        return theta[: n_knots[0]], theta[n_knots[0]:]

    def full_knots(self, theta: np.ndarray, n_knots: Pair, degree: Pair
                   ) -> tuple[np.ndarray, np.ndarray]:
        """Clamped unit-interval knot vectors around ``theta``."""
        tu, tv = self.split(theta, n_knots)
        return (np.concatenate([np.zeros(degree[0] + 1), tu, np.ones(degree[0] + 1)]),
                np.concatenate([np.zeros(degree[1] + 1), tv, np.ones(degree[1] + 1)]))

    def knots_units(self, theta: np.ndarray, n_knots: Pair) -> np.ndarray:
        """Unit-interval free knots (u then v) in the caller's units."""
        tu, tv = self.split(theta, n_knots)
        return np.concatenate([tu * self.width[0] + self.a[0], tv * self.width[1] + self.a[1]])

    def surface(self, theta: np.ndarray, coef: np.ndarray, n_knots: Pair, degree: Pair,
                rational: bool) -> NurbsSurface:
        """The fitted surface in the caller's units."""
        ku, kv = self.full_knots(theta, n_knots, degree)
        nbu, nbv = ku.shape[0] - degree[0] - 1, kv.shape[0] - degree[1] - 1
        q = self.dim + (1 if rational else 0)
        c = coef.reshape(nbu, nbv, q)
        if rational:
            w = c[..., -1]
            pts = c[..., :-1] / w[..., None]
            w = w / np.exp(np.mean(np.log(w)))
        else:
            w = np.ones((nbu, nbv))
            pts = c
        return NurbsSurface._trusted(pts * self.scale + self.center, w,
                                     ku * self.width[0] + self.a[0],
                                     kv * self.width[1] + self.a[1], degree[0], degree[1])

    def rss_units(self, rss_unit: float) -> float:
        """An rss of the normalised data in the caller's units."""
        return float(rss_unit * self.scale**2)

    def rss_of(self, theta: np.ndarray, coef: np.ndarray, n_knots: Pair, degree: Pair,
               rational: bool) -> float:
        """The rss (normalised units) of the coefficients ``coef`` on ``theta``, all points."""
        ku, kv = self.full_knots(theta, n_knots, degree)
        res = np.empty_like(self.y)
        K.surface_residuals(ku, degree[0], kv, degree[1], self.layout, self.y,
                            np.ascontiguousarray(coef), rational, res)
        return float(np.sum(res**2))


# --------------------------------------------------------------------------------------------
# work units (a unit is about a nanosecond; they decide where runs are cut, never results)
# --------------------------------------------------------------------------------------------
class Work(NamedTuple):
    """Work units of one solve, one knot normal-equation assembly, one true-residual cost and
    one true-residual normal-equation step (with its LM factorisation)."""

    solve: int
    normal: int
    true_cost: int
    true_normal: int


def work(data: SurfaceData, n_knots: Pair, degree: Pair, rational: bool, n_free: int = 0
         ) -> Work:
    """:class:`Work` estimates for one problem (operation counts; see :class:`._core.Weights`)."""
    (nku, nkv), (pu, pv) = n_knots, degree
    nbu, nbv = nku + pu + 1, nkv + pv + 1
    q = data.dim + (1 if rational else 0)
    m, (mu, mv) = data.m, data.shape
    ne = (pu + 1) * (pv + 1)
    tri_v, tri_u = (pv + 1) * (pv + 2) // 2, (pu + 1) * (pu + 2) // 2
    qq = q * q if rational else 1
    if m < K.ROW_SUMS * mu:  # rows of single points: summed per knot cell
        nr = ne * (q if rational else 1)
        assemble = m * (nr * (nr + 1) // 4 + ne * (ne + 1) // 2 + ne * q * 3) + \
            (nku + 1) * (nkv + 1) * ne * ne * (qq + 2)
    else:  # row sums, then one spread per row
        assemble = m * (tri_v * (qq + 1) + ne * q * 2 + 2 * (pu + pv)) + \
            mu * tri_u * nbv * (2 * pv + 1) * (qq + 1)
    assemble += 20 * (mu + mv) * (pu + pv)
    nq = nbu * nbv * (q if rational else 1)
    bwq = (pu * nbv + pv + 1) * (q if rational else 1)
    chol = nq * bwq * bwq // 2 * (2 if rational else 1)
    nk = nku + nkv
    normal = nk * nk * m * data.dim + 2000 * nk * nk
    nvar = n_free + nbu * nbv * (data.dim + 1)
    true_cost = m * ne * (data.dim + 4) * 2
    e = 2 * ne + n_free
    true_normal = m * data.dim * e * e * 2 + nvar**3 // 6 + m * n_free * ne * 4
    return Work(int(assemble + chol), int(normal), int(true_cost), int(true_normal))


# --------------------------------------------------------------------------------------------
# buffers
# --------------------------------------------------------------------------------------------
def workspace(data: SurfaceData, n_knots: Pair, degree: Pair, n_coef: int, cnt: np.ndarray,
              n_jac: int) -> K.Workspace:
    """A pump's buffers (knot vectors equidistant until the pump sets them)."""
    (nku, nkv), (pu, pv) = n_knots, degree
    ku, kv = data.full_knots(equidistant(n_knots), n_knots, degree)
    mu, mv = data.shape
    nk = nku + nkv

    def basis() -> K.Basis:
        return K.Basis(np.zeros(mu, np.int64), np.zeros((mu, pu + 1)), np.zeros(mv, np.int64),
                       np.zeros((mv, pv + 1)))

    res = (data.m, data.dim)
    return K.Workspace(ku, kv, basis(), basis(), np.zeros(n_coef), np.zeros(res),
                       np.zeros(n_coef), np.zeros(res), np.zeros((n_jac, data.m * data.dim)),
                       np.zeros(nku), np.zeros(nkv), np.zeros(nku), np.zeros(nkv),
                       np.zeros(nk), np.zeros(nku + 1), np.zeros(nkv + 1), np.zeros(nku),
                       np.zeros(nkv), np.zeros((nku, nku)), np.zeros((nkv, nkv)),
                       np.zeros(nku), np.zeros(nkv), np.zeros((nk, nk)), np.zeros(nk),
                       np.zeros(3), np.zeros(1, np.int64), cnt, np.zeros((2, max(pu, pv) + 1)))


def _fixed_workspace(data: SurfaceData, theta: np.ndarray, n_knots: Pair, degree: Pair,
                     n_coef: int, cnt: np.ndarray) -> K.Workspace:
    """A workspace on the fixed knots ``theta`` with their basis tables."""
    ws = workspace(data, n_knots, degree, n_coef, cnt, 0)
    ku, kv = data.full_knots(theta, n_knots, degree)
    ws.ku[:], ws.kv[:] = ku, kv
    ws.theta[:] = theta
    ws.theta_u[:], ws.theta_v[:] = data.split(theta, n_knots)
    FK.basis_rows(ws.ku, degree[0], data.layout.ut, ws.bs.su, ws.bs.bu, ws.work)
    FK.basis_rows(ws.kv, degree[1], data.layout.vt, ws.bs.sv, ws.bs.bv, ws.work)
    return ws


def _n_coef(n_knots: Pair, degree: Pair, q: int) -> int:
    return (n_knots[0] + degree[0] + 1) * (n_knots[1] + degree[1] + 1) * q


def _records(nk: int, n_coef: int, size: int) -> FK.Records:
    return C._records(nk, n_coef, size)


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
def solve_fixed(data: SurfaceData, theta: np.ndarray, n_knots: Pair, degree: Pair,
                rational: bool, lam0: float | None = None) -> tuple[np.ndarray, float]:
    """Coefficients and rss (normalised) of the linear solve on the unit-square knots
    ``theta``: the B-spline's Gram solve or Elsässer's (``lam0``: its starting ``lambda``).

    Raises ``ValueError`` if the system is singular even with a ridge.
    """
    q = data.dim + (1 if rational else 0)
    ws = _fixed_workspace(data, theta, n_knots, degree, _n_coef(n_knots, degree, q), C.counter())
    (pu, pv), lay = degree, data.layout
    nbu, nbv = ws.ku.shape[0] - pu - 1, ws.kv.shape[0] - pv - 1
    z = data.z(rational)
    if rational and lam0 is None:
        lam0 = float(K.lambda0(ws.bs, pu, pv, nbu, nbv, lay, z, C.LAMBDA0))
    lam = K.solve(ws.bs, pu, pv, nbu, nbv, lay, data.y, z, lam0 or 0.0, C.WTOL, ws.coef, ws.res)
    rss = float(np.sum(ws.res**2)) if lam >= 0 else np.inf
    if not np.isfinite(rss):
        raise ValueError("the least-squares system is singular for these knots and parameters")
    return ws.coef.copy(), rss


def polish(data: SurfaceData, theta: np.ndarray, n_knots: Pair, degree: Pair, y0: np.ndarray,
           cnt: np.ndarray, max_iter: int = POLISH_ITER
           ) -> Generator[None, None, tuple[np.ndarray, float]]:
    """The polish (:func:`._core.polish_run`) of homogeneous ``y0`` on the knots ``theta``."""
    ws = _fixed_workspace(data, theta, n_knots, degree, y0.shape[0], cnt)
    rec = _records(0, y0.shape[0], 0)
    w = work(data, n_knots, degree, True)
    lay, y, (pu, pv) = data.layout, data.y, degree

    def pump(state: L.LMState, budget: int) -> None:
        K.run_true(state, ws, rec, lay, y, pu, pv, 0, 0.0, 0.0, C.FD_STEP, C.LOG_WMAX,
                   w.true_cost, w.true_normal, budget)

    return (yield from C.polish_run(y0, data.dim, pump, rec, cnt, max_iter))


def fixed(data: SurfaceData, n_knots: Pair, theta: np.ndarray, degree: Pair, rational: bool,
          cnt: np.ndarray, hint: np.ndarray | None = None
          ) -> Generator[None, None, tuple[np.ndarray, float]]:
    """The least-squares fit on the unit-square knots ``theta`` (as :func:`._core.fixed`): a
    B-spline's Gram solve, or for a NURBS the better of Elsässer's solution and the B-spline
    fit, polished on the true residual (``hint`` too). Raises ``ValueError`` if singular."""
    w = work(data, n_knots, degree, rational)
    yb, rb = solve_fixed(data, theta, n_knots, degree, False)
    cnt[:2] += (1, work(data, n_knots, degree, False).solve)
    if not rational:
        return yb, rb

    def elsasser() -> tuple[np.ndarray, float]:
        cnt[:2] += (1, 2 * w.solve)  # lambda0, then the solve
        return solve_fixed(data, theta, n_knots, degree, True)

    return (yield from C.nurbs_fixed(
        yb, rb, data.dim, elsasser,
        lambda y0: polish(data, theta, n_knots, degree, y0, cnt), hint))


# --------------------------------------------------------------------------------------------
# the knot problem and the joint refinement
# --------------------------------------------------------------------------------------------
def jupp(theta: np.ndarray, n_knots: Pair) -> np.ndarray:
    """Jupp's log gaps of each direction's interior knots, u then v."""
    return np.concatenate([C.knots_to_jupp(theta[: n_knots[0]]),
                           C.knots_to_jupp(theta[n_knots[0]:])])


class SurfaceKnotProblem:
    """Residuals ``S(T) + alpha (Tail_u + Tail_v)`` over both knot vectors (as
    :class:`._core.KnotProblem`, Jupp's variables in each direction)."""

    def __init__(self, data: SurfaceData, n_knots: Pair, degree: Pair, rational: bool,
                 alpha: float, eps: float, cnt: np.ndarray):
        self.data, self.n_knots, self.degree, self.rational = data, n_knots, degree, rational
        self.alpha, self.eps = float(alpha), float(eps)
        self.z = data.z(rational)
        self.cnt = cnt
        q = data.dim + (1 if rational else 0)
        self.n_coef = _n_coef(n_knots, degree, q)
        self.work = work(data, n_knots, degree, rational)
        self.lam0 = 0.0
        if rational:
            ws = _fixed_workspace(data, equidistant(n_knots), n_knots, degree,
                                  self.n_coef, cnt)
            (pu, pv) = degree
            self.lam0 = float(K.lambda0(ws.bs, pu, pv, ws.ku.shape[0] - pu - 1,
                                        ws.kv.shape[0] - pv - 1, data.layout, self.z,
                                        C.LAMBDA0))
            cnt[1] += self.work.solve

    @property
    def n_solves(self) -> int:
        """Linear solves so far (all runs of the search)."""
        return int(self.cnt[0])

    def variables_of(self, theta: np.ndarray) -> np.ndarray:
        """Jupp's variables of the free knots ``theta`` (strictly inside (0, 1), increasing)."""
        return jupp(theta, self.n_knots)

    def run(self, x0: np.ndarray, *, ftol: float, max_iter: int, max_solves: int,
            records: int = 64) -> C.LMRun:
        """Levenberg-Marquardt from ``x0``, stopping after ``max_solves`` solves in all."""
        d, nk = self.data, sum(self.n_knots)
        ws = workspace(d, self.n_knots, self.degree, self.n_coef, self.cnt, nk)
        rec = _records(nk, self.n_coef, records)
        st = L.lm_state(x0, ftol=ftol, max_iter=max_iter)
        lay, y, z, (pu, pv) = d.layout, d.y, self.z, self.degree
        alpha, eps, lam0, w = self.alpha, self.eps, self.lam0, self.work

        def pump(state: L.LMState, budget: int) -> None:
            K.run_knots(state, ws, rec, lay, y, z, pu, pv, alpha, eps, lam0, C.WTOL, C.FD_STEP,
                        max_solves, w.solve, w.normal, budget)

        return C.LMRun(pump, st, rec, self.cnt)


def joint_refine(data: SurfaceData, n_knots: Pair, theta: np.ndarray, y0: np.ndarray,
                 degree: Pair, alpha: float, eps: float, cnt: np.ndarray, max_iter: int = 50,
                 ftol: float = 1e-10) -> Generator[C.Step | None, None, None]:
    """Levenberg-Marquardt on both knot vectors, control points and log-weights together (as
    :func:`._core.joint_refine`): a :class:`~._core.Step` for the start and every accepted
    step, :data:`~._core.PROGRESS` after a chunk without one."""
    nk = sum(n_knots)
    ws = workspace(data, n_knots, degree, y0.shape[0], cnt, 0)
    rec = _records(nk, y0.shape[0], 16)
    st = C.joint_state(jupp(theta, n_knots), y0, data.dim, 1e-28 * data.m * data.dim, max_iter,
                       ftol)
    w = work(data, n_knots, degree, True, nk)
    lay, y, (pu, pv) = data.layout, data.y, degree

    def pump(state: L.LMState, budget: int) -> None:
        K.run_true(state, ws, rec, lay, y, pu, pv, nk, alpha, eps, C.FD_STEP, C.LOG_WMAX,
                   w.true_cost, w.true_normal, budget)

    yield from C.LMRun(pump, st, rec, cnt).steps()


def equidistant(n_knots: Pair) -> np.ndarray:
    """Equidistant free knots in each direction, u then v."""
    return np.concatenate([S.CurveKind.equidistant(n_knots[0]),
                           S.CurveKind.equidistant(n_knots[1])])


def random_start(rng: np.random.Generator, n_knots: Pair, eps: float) -> np.ndarray:
    """Random free knots (:func:`._search.random_start` in each direction), u then v."""
    return np.concatenate([S.random_start(rng, n_knots[0], eps),
                           S.random_start(rng, n_knots[1], eps)])


class SurfaceKind:
    """What the search (:func:`._search.search`) needs of a surface fit; ``n_knots`` and
    ``degree`` are ``(u, v)`` pairs."""

    equidistant = staticmethod(equidistant)
    random_start = staticmethod(random_start)

    parts = staticmethod(SurfaceData.split)  # the knot vectors kept eps apart: u, v

    @staticmethod
    def problem(data: SurfaceData, n_knots: Pair, degree: Pair, rational: bool, alpha: float,
                eps: float, mode: str, cnt: np.ndarray) -> SurfaceKnotProblem:
        if mode != "jupp":
            raise ValueError(f"a surface's knot search runs in Jupp's variables, not {mode!r}")
        return SurfaceKnotProblem(data, n_knots, degree, rational, alpha, eps, cnt)

    fixed = staticmethod(fixed)
    joint_refine = staticmethod(joint_refine)
