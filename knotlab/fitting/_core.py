"""The machinery behind :mod:`knotlab.fitting.curve`: checked data, Levenberg-Marquardt runs in
chunks of bounded work, the fixed-knot fit, the polish and the joint refinement of a NURBS.

Private. Inside, parameters are mapped to the unit interval (the paper's domain, Remark 1) and
the points to zero mean and unit RMS; ``alpha`` and ``eps`` act in these units.

Every iterative piece is a generator that yields :data:`PROGRESS` whenever :data:`CHUNK_WORK`
work units (about a nanosecond each) were done since the search last yielded a state, so a
caller can stop between two chunks, and returns its result (``y = yield from ...``). The chunks
never change the computation: a run resumes exactly where it stopped.
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any, NamedTuple

import numpy as np

from ..geometry.nurbs import NurbsCurve
from . import _kernels as FK
from . import _lm as L

#: weights must exceed this fraction of the largest weight in Elsässer's solve
WTOL = 1e-3
#: lambda (relative to trace(A)/trace(B)) that Elsässer's solve starts from
LAMBDA0 = 1e-2
#: the polish keeps log-weights within +-LOG_WMAX of their mean (weight ratio <= 1e6)
LOG_WMAX = float(np.log(1e3))
#: forward-difference step of the knot Jacobian, in unit-interval knot units
FD_STEP = 1e-7
#: work units between two states (a unit is about a CPU nanosecond: 0.02 s), whatever the data size
CHUNK_WORK = 20_000_000
#: the largest sum of squared deviations of the points accepted (so every rss is finite)
MAX_SQUARES = 1e300
#: what a chunked generator yields between two chunks
PROGRESS = None


# --------------------------------------------------------------------------------------------
# data
# --------------------------------------------------------------------------------------------
def _center_scale(p: np.ndarray) -> tuple[np.ndarray, float]:
    """Mean and RMS distance to it of the rows of ``p``, without overflow for huge values."""
    big = float(np.max(np.abs(p)))
    if big == 0.0:
        return np.zeros(p.shape[1]), 0.0
    center = np.mean(p / big, axis=0) * big
    d = p - center
    dbig = float(np.max(np.abs(d)))
    if dbig == 0.0:
        return center, 0.0
    return center, dbig * float(np.sqrt(np.mean(np.sum((d / dbig) ** 2, axis=1))))


def check_data(params: Any, points: Any) -> tuple[np.ndarray, np.ndarray]:
    """Validated ``(t (m,), points (m, dim))`` as float arrays (copies)."""
    try:
        p = np.array(points, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"points must be an array of numbers: {exc}") from None
    if p.ndim == 1:
        p = p[:, None]
    if p.ndim != 2 or p.shape[1] < 1:
        raise ValueError(f"points must have shape (m,) or (m, dim), got {p.shape}")
    try:
        t = np.array(params, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"params must be an array of numbers: {exc}") from None
    if t.ndim != 1:
        raise ValueError(f"params must be one-dimensional, got shape {t.shape}")
    if t.shape[0] != p.shape[0]:
        raise ValueError(
            f"params and points must have the same length, got {t.shape[0]} and {p.shape[0]}"
        )
    for name, a in (("params", t), ("points", p)):
        bad = ~np.isfinite(a)
        if bad.any():
            idx = np.unravel_index(int(np.argmax(bad)), a.shape)
            raise ValueError(
                f"{name} must be finite; {name}[{', '.join(map(str, idx))}]={a[idx]}"
            )
    if t.shape[0] < 2:
        raise ValueError(f"need at least 2 data points, got {t.shape[0]}")
    check_span("params", t)
    check_squares("points are", p, "the points")
    return t, p


def check_span(label: str, t: np.ndarray) -> None:
    """Raise ``ValueError`` unless the parameters ``t`` span an interval of finite width
    ("params are all equal (0.5); they must span an interval")."""
    with np.errstate(over="ignore"):
        width = float(np.max(t) - np.min(t))
    if not width > 0:
        raise ValueError(f"{label} are all equal ({t[0]}); they must span an interval")
    if not np.isfinite(width):
        raise ValueError(f"{label} span more than the float range ([{t.min()}, {t.max()}])")


def check_squares(subject: str, p: np.ndarray, what: str) -> None:
    """Raise ``ValueError`` if the squared distances of the rows of ``p`` to their mean add up
    to more than :data:`MAX_SQUARES` (sums of squared residuals could overflow); the message
    starts "``subject`` too large" and ends "rescale ``what``"."""
    _, s = _center_scale(p)
    if s > 0 and np.log10(p.shape[0]) + 2 * np.log10(s) > np.log10(MAX_SQUARES):
        raise ValueError(
            f"{subject} too large for a least-squares fit: their squared distances to the mean "
            f"add up to about 1e{np.log10(p.shape[0]) + 2 * np.log10(s):.0f} (more than "
            f"{MAX_SQUARES:g}), so sums of squared residuals could overflow; rescale {what}"
        )


def information(n_obs: int, n_par: int, rss: float) -> tuple[float, float, float]:
    """``(AIC, BIC, GCV)`` of a least-squares fit with ``n_par`` parameters on ``n_obs``
    observations: ``N log(rss/N) + 2 p``, ``N log(rss/N) + p log N``, ``N rss / (N - p)^2``
    (the criteria of ``n_knots="auto"``, curves and surfaces alike)."""
    r = max(rss, 1e-300) / n_obs
    aic = n_obs * np.log(r) + 2 * n_par
    bic = n_obs * np.log(r) + n_par * np.log(n_obs)
    gcv = n_obs * rss / (n_obs - n_par) ** 2 if n_obs > n_par else np.inf
    return float(aic), float(bic), float(gcv)


def elsasser_factors(y: np.ndarray) -> np.ndarray:
    """``f_i = sqrt(c_i) h_i`` with ``h_i = (M_i, 1)``, ``c_i = 1/(1 + |M_i|^2)`` (F and c,
    eq. 19), shape ``(m, dim + 1)``: Elsässer's block is ``Z_i = I - f_i f_i^T``."""
    h = np.hstack([y, np.ones((y.shape[0], 1))])
    return np.ascontiguousarray(h / np.sqrt(1.0 + np.sum(y**2, axis=1))[:, None])


def elsasser_blocks(y: np.ndarray) -> np.ndarray:
    """Elsässer's per-point blocks ``Z_i = I - c_i h_i h_i^T`` (:func:`elsasser_factors`),
    shape ``(m, dim + 1, dim + 1)``."""
    m, dim = y.shape
    h = np.hstack([y, np.ones((m, 1))])
    c = 1.0 / (1.0 + np.sum(y**2, axis=1))
    z = np.eye(dim + 1)[None] - c[:, None, None] * h[:, :, None] * h[:, None, :]
    return np.ascontiguousarray(z)


def check_schoenberg_whitney(t: np.ndarray, knots: np.ndarray, degree: int) -> None:
    """Raise ``ValueError`` unless sorted ``t`` has a subsequence with ``t_j`` inside supp N_j.

    ``t`` and ``knots`` in the caller's units (the message quotes them).
    """
    n = knots.shape[0] - degree - 1
    uniq = np.unique(t)
    if uniq.shape[0] < n:
        raise ValueError(
            f"too few distinct parameters for the basis: {uniq.shape[0]} < n_basis={n} "
            f"(n_knots + degree + 1); the fit needs at least one data point per basis function"
        )
    i = 0
    for j in range(n):
        lo, hi = knots[j], knots[j + degree + 1]
        # open support, closed at the ends of the domain
        while i < uniq.shape[0] and not (
            (uniq[i] > lo or (j == 0 and uniq[i] >= lo))
            and (uniq[i] < hi or (j == n - 1 and uniq[i] <= hi))
        ):
            if uniq[i] >= hi:
                break
            i += 1
        if i >= uniq.shape[0] or not (uniq[i] < hi or (j == n - 1 and uniq[i] <= hi)):
            raise ValueError(
                f"the knots violate the Schoenberg-Whitney condition: no data parameter left "
                f"inside the support [{lo:.10g}, {hi:.10g}] of basis function {j}"
            )
        i += 1


class Data:
    """Sorted, normalised data: ``u`` in [0, 1] (m,), ``y`` (m, dim) zero mean, unit RMS."""

    def __init__(self, t: np.ndarray, p: np.ndarray, domain: tuple[float, float] | None = None):
        order = np.argsort(t, kind="stable")
        self.t = t[order]
        self.p = p[order]
        a, b = (float(self.t[0]), float(self.t[-1])) if domain is None else domain
        self.a, self.width = a, b - a
        self.u = np.ascontiguousarray(np.clip((self.t - a) / self.width, 0.0, 1.0))
        self.center, s = _center_scale(self.p)
        self.scale = s if s > 0 else 1.0
        self.y = np.ascontiguousarray((self.p - self.center) / self.scale)
        self.m, self.dim = self.y.shape
        self._z: dict[bool, np.ndarray | None] = {}

    def subsample(self, size: int) -> Data:
        """Every ``m/size``-th point (ends kept), same domain: for a coarse search."""
        idx = np.unique(np.linspace(0, self.m - 1, size).round().astype(np.int64))
        return Data(self.t[idx], self.p[idx], (self.a, self.a + self.width))

    def z(self, rational: bool) -> np.ndarray:
        """Elsässer's per-point blocks ``Z_i`` ``(m, dim + 1, dim + 1)`` (F and c, eq. 19) once
        per data set; for a B-spline an empty ``(0, dim + 1, dim + 1)`` array (the kernels branch
        on its length at run time, so one compiled kernel serves both)."""
        if not rational:
            return np.zeros((0, self.dim + 1, self.dim + 1))
        if True not in self._z:
            self._z[True] = elsasser_blocks(self.y)
        return self._z[True]

    def full_knots(self, theta: np.ndarray, degree: int) -> np.ndarray:
        """Clamped unit-interval knot vector around the interior knots ``theta``."""
        return np.concatenate([np.zeros(degree + 1), theta, np.ones(degree + 1)])

    def knots_units(self, theta: np.ndarray) -> np.ndarray:
        """Unit-interval knots in the caller's parameter units."""
        return theta * self.width + self.a

    def curve(self, theta: np.ndarray, y: np.ndarray, degree: int, rational: bool) -> NurbsCurve:
        """The fitted curve in the caller's units from unit-interval knots and coefficients."""
        q = self.dim + (1 if rational else 0)
        c = y.reshape(-1, q)
        if rational:
            w = c[:, -1]
            pts = c[:, :-1] / w[:, None]
            w = w / np.exp(np.mean(np.log(w)))
        else:
            w = np.ones(c.shape[0])
            pts = c
        knots = self.knots_units(self.full_knots(theta, degree))
        return NurbsCurve._trusted(pts * self.scale + self.center, w, knots, degree)

    def rss_units(self, rss_unit: float) -> float:
        """An rss of the normalised data in the caller's units."""
        return float(rss_unit * self.scale**2)


# --------------------------------------------------------------------------------------------
# Levenberg-Marquardt runs in chunks
# --------------------------------------------------------------------------------------------
class Weights(NamedTuple):
    """Work units per data point of each kind of step (a unit is about a nanosecond).

    Estimates of the operation counts of the kernels, calibrated on this project's machine
    (cubic, 10 knots, 1e5 points): they only decide where a run is cut into chunks, never what
    it computes.
    """

    solve: int  # one fixed-knot solve (B-spline, or Elsässer's for a NURBS)
    solve_bspline: int
    jac_window: int  # the knot Jacobian: per point of a column's support window ...
    jac_point: int  # ... and per point and column of the accumulation
    joint_cost: int  # a NURBS's true residual (polish, joint refinement)
    joint_normal: int


def weights(degree: int, dim: int, n_knots: int, rational: bool, n_free: int = 0) -> Weights:
    """:class:`Weights` for one problem (``n_free`` free knots in the joint problem)."""
    p1 = degree + 1
    q = dim + 1
    bspline = 3 * p1 * (p1 + dim)
    nurbs = 2 * p1 * (p1 + 1) * q * q
    solve = nurbs if rational else bspline
    e = p1 + min(n_free, p1 + 1)  # Jacobian entries of a point in the joint problem
    return Weights(solve, bspline, solve, 20 * p1 * (q if rational else dim),
                   (p1 * p1 if n_free else 0) + 5 * p1 * q, 5 * e * e * dim + 2 * n_free)


class Step(NamedTuple):
    """One accepted iterate of a run: unit-interval knots, coefficients, rss (normalised units),
    running counts of linear solves and of work."""

    theta: np.ndarray
    coef: np.ndarray
    rss: float
    n_solves: int
    work: int


class LMRun:
    """One Levenberg-Marquardt run of a compiled pump (:mod:`._lm`), advanced chunk by chunk.

    Parameters
    ----------
    pump : callable
        ``pump(state, budget)``: runs the compiled pump on the :class:`~._lm.LMState` for at
        most ``budget`` work units (a closure over the problem's arrays).
    state : LMState
        From :func:`._lm.lm_state`.
    records : Records
        The pump's record buffer.
    cnt : ndarray
        The search's running count (:func:`counter`) that the pump advances.
    """

    def __init__(self, pump: Callable[[L.LMState, int], None], state: L.LMState,
                 records: FK.Records, cnt: np.ndarray):
        self._pump, self.state, self._rec, self._cnt = pump, state, records, cnt

    @property
    def done(self) -> bool:
        """Whether the run has ended (converged, stalled, out of iterations or of budget)."""
        return int(self.state.i[L.STATUS]) not in (L.NEED_COST, L.NEED_NORMAL)

    @property
    def cost(self) -> float:
        """Cost of the current iterate."""
        return float(self.state.f[L.COST])

    def advance(self) -> list[Step]:
        """Run for the work left until the next state is due (:func:`budget`) and at most one
        step more; the iterates accepted meanwhile."""
        rec = self._rec
        rec.n[0] = 0
        self._pump(self.state, budget(self._cnt))
        n = int(rec.n[0])
        return [Step(rec.theta[r].copy(), rec.coef[r].copy(), float(rec.rss[r]),
                     int(rec.solves[r]), int(rec.work[r])) for r in range(n)]

    def steps(self) -> Generator[Step | None, None, None]:
        """Every accepted iterate, and :data:`PROGRESS` whenever a state is due (:func:`due`)."""
        while not self.done:
            got = self.advance()
            if not got and due(self._cnt):
                yield PROGRESS
            yield from got


def counter(n_solves: int = 0, work: int = 0) -> np.ndarray:
    """A running count ``[linear solves, work, work when the last state was yielded]`` shared
    by the runs of one search."""
    return np.array([n_solves, work, work], dtype=np.int64)


def budget(cnt: np.ndarray) -> int:
    """Work left before the next state is due: :data:`CHUNK_WORK` after the last one."""
    return max(1, int(CHUNK_WORK - (cnt[1] - cnt[2])))


def due(cnt: np.ndarray) -> bool:
    """Whether :data:`CHUNK_WORK` work units were done since the last state was yielded."""
    return bool(cnt[1] - cnt[2] >= CHUNK_WORK)


def mark(cnt: np.ndarray) -> None:
    """Note that a state is yielded now."""
    cnt[2] = cnt[1]


def _workspace(data: Data, kn: np.ndarray, n_free: int, degree: int, rational: bool,
               cnt: np.ndarray, joint: bool = False, spans: np.ndarray | None = None,
               vals: np.ndarray | None = None) -> FK.Workspace:
    """A pump's buffers: the knot pump's, or (``joint``) the joint pump's with ``n_free`` free
    knots of the knot vector ``kn``."""
    m, dim = data.m, data.dim
    n_basis = kn.shape[0] - degree - 1
    q = dim + (1 if rational else 0)
    jac = FK.joint_scratch(n_basis, n_free, degree, dim) if joint else \
        FK.jacobian_scratch(n_free, degree, dim, rational)
    return FK.Workspace(
        kn.copy(), np.zeros(m, np.int64) if spans is None else spans,
        np.zeros((m, degree + 1)) if vals is None else vals, np.zeros(n_basis * q),
        np.zeros((m, dim)), np.zeros(n_free), np.zeros(n_free + 1), np.zeros(n_free),
        np.zeros(n_free), np.zeros((n_free, n_free)), np.zeros(3), cnt,
        FK.solve_scratch(1 if joint else n_basis, degree, dim, rational and not joint), jac)


def _records(n_knots: int, n_coef: int, size: int) -> FK.Records:
    return FK.Records(np.zeros((size, n_knots)), np.zeros((size, n_coef)), np.zeros(size),
                      np.zeros(size, np.int64), np.zeros(size, np.int64), np.zeros(1, np.int64))


# --------------------------------------------------------------------------------------------
# the knot problem (variable projection)
# --------------------------------------------------------------------------------------------
def knots_to_jupp(theta: np.ndarray) -> np.ndarray:
    """Jupp's log gaps ``z_j = log(g_j / g_{j-1})`` of interior knots strictly inside (0, 1)."""
    g = np.diff(np.concatenate([[0.0], theta, [1.0]]))
    return np.diff(np.log(g))


def jupp_to_knots(z: np.ndarray) -> np.ndarray:
    """Inverse of :func:`knots_to_jupp`."""
    out = np.empty(z.shape[0])
    L.jupp_to_knots(np.ascontiguousarray(z, dtype=float), out, np.empty(z.shape[0] + 1))
    return out


def basis(data: Data, kn: np.ndarray, degree: int) -> tuple[np.ndarray, np.ndarray]:
    """Spans ``(m,)`` and non-zero basis values ``(m, degree + 1)`` of the data at ``kn``."""
    spans = np.empty(data.m, dtype=np.int64)
    vals = np.empty((data.m, degree + 1))
    FK.basis_rows(kn, degree, data.u, spans, vals, np.empty((2, degree + 1)))
    return spans, vals


def squared_residuals(data: Data, theta: np.ndarray, curve: NurbsCurve) -> np.ndarray:
    """``|curve(t_i) - M_i|^2`` ``(m,)`` of a fitted curve on unit-interval interior knots
    ``theta`` (normalised units: the caller's over ``data.scale**2``).

    The fit's own basis (:func:`basis`, compiled in every fit) times the homogeneous
    coefficients, in NumPy: evaluating the :class:`NurbsCurve` would compile the geometry
    kernels (about 2 s of a cold start) for this one cold-path call.
    """
    p = curve.degree
    spans, vals = basis(data, data.full_knots(theta, p), p)
    w = curve.weights
    hom = np.hstack([(curve.control_points - data.center) / data.scale * w[:, None], w[:, None]])
    h = np.einsum("ia,iaq->iq", vals, hom[spans[:, None] - p + np.arange(p + 1)])
    return np.sum((h[:, :-1] / h[:, -1:] - data.y) ** 2, axis=1)


def elsasser_lambda0(data: Data, kn: np.ndarray, degree: int) -> float:
    """Starting ``lambda``: ``LAMBDA0 * trace(A) / trace(B)`` at the knot vector ``kn``.

    ``trace(A) = sum_i sum_a N_a(u_i)^2 trace(Z_i)``, ``trace(B) = sum_i sum_a N_a(u_i)^2``.
    """
    _, vals = basis(data, kn, degree)
    n2 = np.sum(vals**2, axis=1)
    z = data.z(True)
    tr_z = np.trace(z, axis1=1, axis2=2)
    return LAMBDA0 * float(np.dot(n2, tr_z) / max(n2.sum(), 1e-300))


class KnotProblem:
    """Residuals ``S(T) + alpha * Tail(T)`` (eq. 17/18) over the interior knots.

    ``mode="raw"``: the variables are the knots themselves (the paper); the basis uses them
    sorted and clipped to [0, 1] while ``Tail`` sees them as they are. ``mode="jupp"``: the
    variables are Jupp's log gaps, so the knots stay ordered and ``Tail`` keeps them ``eps``
    apart. ``Tail`` includes the gaps to the domain ends. ``cnt``: the search's running count.
    """

    def __init__(self, data: Data, n_knots: int, degree: int, rational: bool, alpha: float,
                 eps: float, mode: str = "jupp", cnt: np.ndarray | None = None):
        self.data, self.n_knots, self.degree, self.rational = data, n_knots, degree, rational
        self.alpha, self.eps, self.mode = float(alpha), float(eps), mode
        self.z = data.z(rational)
        self.cnt = counter() if cnt is None else cnt
        equi = np.arange(1, n_knots + 1) / (n_knots + 1)
        self.lam0 = 0.0
        if rational:
            self.lam0 = elsasser_lambda0(data, data.full_knots(equi, degree), degree)
            self.cnt[1] += weights(degree, data.dim, n_knots, True).solve * data.m
        self.n_coef = (n_knots + degree + 1) * (data.dim + (1 if rational else 0))

    @property
    def n_solves(self) -> int:
        """Linear solves so far (all runs of the search)."""
        return int(self.cnt[0])

    def variables_of(self, theta: np.ndarray) -> np.ndarray:
        """Variables for the interior knots ``theta`` (strictly inside (0, 1), increasing)."""
        if self.mode == "jupp":
            return knots_to_jupp(theta)
        return np.array(theta, dtype=float)

    def run(self, x0: np.ndarray, *, ftol: float, max_iter: int, max_solves: int,
            records: int = 64) -> LMRun:
        """Levenberg-Marquardt from ``x0``, stopping after ``max_solves`` solves in all."""
        d = self.data
        equi = d.full_knots(np.linspace(0, 1, self.n_knots + 2)[1:-1], self.degree)
        ws = _workspace(d, equi, self.n_knots, self.degree, self.rational, self.cnt)
        rec = _records(self.n_knots, self.n_coef, records)
        st = L.lm_state(x0, ftol=ftol, max_iter=max_iter)
        raw = self.mode != "jupp"
        z, p, alpha, eps, lam0 = self.z, self.degree, self.alpha, self.eps, self.lam0

        w = weights(p, d.dim, self.n_knots, self.rational)

        def pump(state: L.LMState, budget: int) -> None:
            FK.run_knots(state, ws, rec, d.u, d.y, z, p, raw, alpha, eps, lam0, WTOL, FD_STEP,
                         max_solves, w.solve, w.jac_window, w.jac_point, budget)

        return LMRun(pump, st, rec, self.cnt)


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
def solve_fixed(data: Data, kn: np.ndarray, degree: int, rational: bool, lam0: float | None = None
                ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Coefficients, rss (normalised) and the basis at the unit-interval knot vector ``kn``.

    A B-spline is solved by Givens QR of the design matrix (:func:`._kernels.lsq_qr`, as
    FITPACK and SciPy's ``make_lsq_spline``), exact however badly conditioned the basis; the
    knot search's band Cholesky of the Gram matrix is its fallback for a singular basis.

    Raises ``ValueError`` if the system is singular even with a ridge (Elsässer: no
    ``lambda`` gives positive weights).
    """
    m = data.m
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((m, degree + 1))
    res = np.empty((m, data.dim))
    n = kn.shape[0] - degree - 1
    y = np.empty(n * (data.dim + (1 if rational else 0)))
    if rational and lam0 is None:
        lam0 = elsasser_lambda0(data, kn, degree)
    sc = FK.solve_scratch(n, degree, data.dim, rational)
    # the array form, as the knot search calls it (no second compiled entry point)
    lam = FK._solve_knots(kn, degree, data.u, data.y, data.z(rational), lam0 or 0.0, WTOL,
                          spans, vals, y, res, *sc[:-1])
    if not rational:  # Givens QR on the basis just computed: no normal equations' bias
        yq, rq = np.empty_like(y), np.empty_like(res)
        if FK.lsq_qr(spans, vals, degree, data.y, yq, rq, np.empty((n, degree + 1)),
                     np.empty((n, data.dim)), np.empty(degree + 1), np.empty(data.dim)):
            y, res, lam = yq, rq, 0.0
    rss = float(np.sum(res**2)) if lam >= 0 else np.inf
    if not np.isfinite(rss):
        raise ValueError("the least-squares system is singular for these knots and parameters")
    return y, rss, spans, vals


def homogeneous(c: np.ndarray, dim: int) -> np.ndarray:
    """B-spline coefficients ``(n*dim,)`` as homogeneous NURBS coefficients (weights 1)."""
    pts = c.reshape(-1, dim)
    return np.hstack([pts, np.ones((pts.shape[0], 1))]).ravel()


def true_vars(y0: np.ndarray, dim: int) -> np.ndarray:
    """Homogeneous coefficients ``(n*(dim+1),)`` as the true-residual variables
    ``(P (n*dim), log w - mean (n))`` of the polish and the joint refinement."""
    c = y0.reshape(-1, dim + 1)
    w = c[:, -1]
    s = np.log(w)
    return np.concatenate([(c[:, :-1] / w[:, None]).ravel(), s - s.mean()])


def homogeneous_of(v: np.ndarray, n: int, dim: int) -> np.ndarray:
    """Inverse of :func:`true_vars`: homogeneous coefficients, weights of geometric mean 1."""
    pts = v[: n * dim].reshape(n, dim)
    w = np.exp(v[n * dim:])
    w = w / np.exp(np.mean(np.log(w)))
    return np.hstack([pts * w[:, None], w[:, None]]).ravel()


def polish_run(y0: np.ndarray, dim: int, pump: Callable[[L.LMState, int], None],
               rec: FK.Records, cnt: np.ndarray, max_iter: int
               ) -> Generator[None, None, tuple[np.ndarray, float]]:
    """The polish's Levenberg-Marquardt on ``(P, log w)`` from homogeneous ``y0``, driven by a
    problem's compiled ``pump`` (curve: :func:`polish`; surface: :mod:`._surface_core`) that
    records into ``rec`` and counts into ``cnt``.

    Yields :data:`PROGRESS` whenever a state is due; returns the homogeneous coefficients and
    the rss (normalised units).
    """
    v = true_vars(y0, dim)
    st = L.lm_state(v, ftol=1e-14, max_iter=max_iter, xtol=0.0, rss_floor=1e-30, mu0=1e-6,
                    nielsen=False)
    run = LMRun(pump, st, rec, cnt)
    while not run.done:
        run.advance()
        if due(cnt):
            yield PROGRESS
    return homogeneous_of(st.x, v.shape[0] // (dim + 1), dim), float(st.f[L.RSS])


def joint_state(z: np.ndarray, y0: np.ndarray, dim: int, rss_floor: float, max_iter: int,
                ftol: float) -> L.LMState:
    """The joint refinement's start: knot variables ``z`` then :func:`true_vars` of ``y0``."""
    v = np.concatenate([z, true_vars(y0, dim)])
    return L.lm_state(v, ftol=ftol, max_iter=max_iter, xtol=0.0, rss_floor=rss_floor,
                      mu0=1e-6, nielsen=False)


def polish(data: Data, kn: np.ndarray, degree: int, y0: np.ndarray, spans: np.ndarray,
           vals: np.ndarray, cnt: np.ndarray, max_iter: int = 100
           ) -> Generator[None, None, tuple[np.ndarray, float]]:
    """Levenberg-Marquardt on ``(P, log w)`` minimising the true residual ``sum |X(t_i) - M_i|^2``.

    ``y0`` are homogeneous coefficients ``(n*(dim+1),)`` with positive weights; the weights stay
    positive (``w = exp(s)``) and ``|s - mean(s)| <= LOG_WMAX``. The cost never increases.
    Yields :data:`PROGRESS` between chunks; returns the homogeneous coefficients and the rss
    (normalised units).
    """
    dim = data.dim
    n = y0.shape[0] // (dim + 1)
    ws = _workspace(data, kn, 0, degree, True, cnt, joint=True, spans=spans, vals=vals)
    rec = _records(0, n * (dim + 1), 128)
    u, y = data.u, data.y
    wt = weights(degree, dim, n - degree - 1, True)

    def pump(state: L.LMState, budget: int) -> None:
        FK.run_joint(state, ws, rec, u, y, degree, 0.0, 0.0, FD_STEP, LOG_WMAX, wt.joint_cost,
                     wt.joint_normal, budget)

    return (yield from polish_run(y0, dim, pump, rec, cnt, max_iter))


def nurbs_fixed(yb: np.ndarray, rb: float, dim: int, elsasser: Callable[[], tuple],
                polisher: Callable[[np.ndarray], Generator], hint: np.ndarray | None,
                both: bool = False) -> Generator[None, None, tuple[np.ndarray, float]]:
    """A NURBS on fixed knots: the better of Elsässer's solution (``elsasser()``, which may
    raise ``ValueError``) and the B-spline fit ``(yb, rb)``, polished on the true residual
    (``polisher(y0)``, a chunked generator); ``hint`` polished too and kept if better.

    ``both``: the B-spline fit is polished too when Elsässer's solution was the start, and the
    better polish kept. A polish from Elsässer's solution can end in a local minimum of the
    weights far above the B-spline start's (titanium, knots 865.7, 895.8, 923.9: rss 0.028
    against 0.0012); the second polish costs up to as much as the first, so the search, which
    ranks many knot vectors, does without it, and :func:`~.curve.fixed_knot_fit` uses it."""
    hb = homogeneous(yb, dim)
    try:
        ye, re = elsasser()
    except ValueError:
        ye, re = hb, rb
    from_elsasser = re < rb
    y, rss = yield from polisher(ye if from_elsasser else hb)
    for extra in (hint, hb if both and from_elsasser else None):
        if extra is not None:
            ya, ra = yield from polisher(extra)
            if ra < rss:
                y, rss = ya, ra
    return y, rss


def fixed(data: Data, theta: np.ndarray, degree: int, rational: bool, cnt: np.ndarray,
          hint: np.ndarray | None = None, both: bool = False
          ) -> Generator[None, None, tuple[np.ndarray, float]]:
    """The least-squares fit on unit-interval interior knots ``theta``: ``(coef, rss)``.

    A B-spline: the Gram solve. A NURBS: the better of Elsässer's solution and the B-spline
    fit, polished on the true residual (so never worse than the B-spline); ``hint``:
    homogeneous coefficients on these knots, also polished and kept if better; ``both``: as
    in :func:`nurbs_fixed`. Yields
    :data:`PROGRESS` between chunks of the polish. Raises ``ValueError`` if singular.
    """
    kn = data.full_knots(theta, degree)
    w = weights(degree, data.dim, theta.shape[0], rational)
    yb, rb, spans, vals = solve_fixed(data, kn, degree, False)
    cnt[:2] += (1, w.solve_bspline * data.m)
    if not rational:
        return yb, rb

    def elsasser() -> tuple[np.ndarray, float]:
        cnt[:2] += (1, 2 * w.solve * data.m)  # lambda0, then the solve
        ye, re, _, _ = solve_fixed(data, kn, degree, True)
        return ye, re

    return (yield from nurbs_fixed(yb, rb, data.dim, elsasser,
                                   lambda y0: polish(data, kn, degree, y0, spans, vals, cnt),
                                   hint, both))


def finish(gen: Generator[Any, None, Any]) -> Any:
    """Run a chunked generator to its end and return its result."""
    while True:
        try:
            next(gen)
        except StopIteration as stop:
            return stop.value


def joint_refine(data: Data, theta: np.ndarray, y0: np.ndarray, degree: int, alpha: float,
                 eps: float, cnt: np.ndarray, max_iter: int = 50, ftol: float = 1e-10
                 ) -> Generator[Step | None, None, None]:
    """Levenberg-Marquardt on knots (Jupp's log gaps), control points and log-weights together.

    The true residual ``S_i = X(t_i) - M_i`` of the NURBS, penalised as in eq. 17:
    ``sum (S_i + alpha Tail)^2``. Starts from unit-interval interior knots ``theta`` and
    homogeneous coefficients ``y0`` (positive weights); log-weights stay within ``LOG_WMAX``
    of their mean. Yields a :class:`Step` for the start and for every accepted step (the cost
    never increases), :data:`PROGRESS` after a chunk without one.
    """
    n_free, dim = theta.shape[0], data.dim
    n_coef = y0.shape[0]
    ws = _workspace(data, data.full_knots(theta, degree), n_free, degree, True, cnt,
                    joint=True)
    rec = _records(n_free, n_coef, 16)
    st = joint_state(knots_to_jupp(theta), y0, dim, 1e-28 * data.m * dim, max_iter, ftol)
    u, y = data.u, data.y
    w = weights(degree, dim, n_free, True, n_free=n_free)

    def pump(state: L.LMState, budget: int) -> None:
        FK.run_joint(state, ws, rec, u, y, degree, alpha, eps, FD_STEP, LOG_WMAX, w.joint_cost,
                     w.joint_normal, budget)

    yield from LMRun(pump, st, rec, cnt).steps()
