"""The machinery behind :mod:`knotlab.fitting.curve`: checked data, the variable-projection
problem
over the knots, Levenberg-Marquardt, and the polish of a NURBS on the true residual.

Private. Inside, parameters are mapped to the unit interval (the paper's domain, Remark 1) and
the points to zero mean and unit RMS; ``alpha`` and ``eps`` act in these units.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve
from . import _kernels as FK

#: weights must exceed this fraction of the largest weight in Elsässer's solve
WTOL = 1e-3
#: lambda (relative to trace(A)/trace(B)) that Elsässer's solve starts from
LAMBDA0 = 1e-2
#: the polish keeps log-weights within +-LOG_WMAX of their mean (weight ratio <= 1e6)
LOG_WMAX = float(np.log(1e3))
#: forward-difference step of the knot Jacobian, in unit-interval knot units
FD_STEP = 1e-7


# --------------------------------------------------------------------------------------------
# data
# --------------------------------------------------------------------------------------------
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
    if not np.ptp(t) > 0:
        raise ValueError(f"params are all equal ({t[0]}); they must span an interval")
    return t, p


def check_schoenberg_whitney(u: np.ndarray, knots: np.ndarray, degree: int) -> None:
    """Raise ``ValueError`` unless sorted ``u`` has a subsequence with ``u_j`` inside supp N_j."""
    n = knots.shape[0] - degree - 1
    uniq = np.unique(u)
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
                f"inside the support [{lo:g}, {hi:g}] of basis function {j}"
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
        self.center = self.p.mean(axis=0)
        d = self.p - self.center
        s = float(np.sqrt(np.mean(np.sum(d * d, axis=1))))
        self.scale = s if s > 0 else 1.0
        self.y = np.ascontiguousarray(d / self.scale)
        self.m, self.dim = self.y.shape
        self._z: dict[bool, np.ndarray] = {}

    def subsample(self, size: int) -> Data:
        """Every ``m/size``-th point (ends kept), same domain: for a coarse search."""
        idx = np.unique(np.linspace(0, self.m - 1, size).round().astype(np.int64))
        return Data(self.t[idx], self.p[idx], (self.a, self.a + self.width))

    def z(self, rational: bool) -> np.ndarray:
        """Per-point blocks ``Z_i`` (F and c of the paper, eq. 19), computed once per data set."""
        if rational not in self._z:
            if rational:
                h = np.hstack([self.y, np.ones((self.m, 1))])
                c = 1.0 / (1.0 + np.sum(self.y**2, axis=1))
                z = np.eye(self.dim + 1)[None] - c[:, None, None] * h[:, :, None] * h[:, None, :]
            else:
                z = np.zeros((self.m, 1, 1))
            self._z[rational] = np.ascontiguousarray(z)
        return self._z[rational]

    def full_knots(self, theta: np.ndarray, degree: int) -> np.ndarray:
        """Clamped unit-interval knot vector around the interior knots ``theta``."""
        return np.concatenate([np.zeros(degree + 1), theta, np.ones(degree + 1)])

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
        knots = self.full_knots(theta, degree) * self.width + self.a
        return NurbsCurve._trusted(pts * self.scale + self.center, w, knots, degree)

    def rss_units(self, rss_unit: float) -> float:
        """An rss of the normalised data in the caller's units."""
        return float(rss_unit * self.scale**2)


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
    FK.jupp_to_knots(np.ascontiguousarray(z, dtype=float), out)
    return out


def elsasser_lambda0(data: Data, kn: np.ndarray, degree: int) -> float:
    """Starting ``lambda``: ``LAMBDA0 * trace(A) / trace(B)`` at the knot vector ``kn``."""
    m = data.m
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((m, degree + 1))
    FK.basis_rows(kn, degree, data.u, spans, vals)
    a, b, _ = FK.assemble(spans, vals, degree, kn.shape[0] - degree - 1, data.y, data.z(True),
                          True, data.dim + 1)
    return LAMBDA0 * float(a[:, 0].sum() / max(b[:, 0].sum(), 1e-300))


class KnotProblem:
    """Residuals ``S(T) + alpha * Tail(T)`` (eq. 17/18) over the interior knots.

    ``mode="raw"``: the variables are the knots themselves (the paper); the basis uses them
    sorted and clipped to [0, 1] while ``Tail`` sees them as they are. ``mode="jupp"``: the
    variables are Jupp's log gaps, so the knots stay ordered and ``Tail`` keeps them ``eps``
    apart. ``Tail`` includes the gaps to the domain ends.
    """

    def __init__(self, data: Data, n_knots: int, degree: int, rational: bool, alpha: float,
                 eps: float, mode: str = "jupp"):
        self.data, self.k, self.degree, self.rational = data, n_knots, degree, rational
        self.alpha, self.eps, self.mode = float(alpha), float(eps), mode
        self.z = data.z(rational)
        self.n_solves = 0
        equi = np.arange(1, n_knots + 1) / (n_knots + 1)
        self.lam0 = elsasser_lambda0(data, data.full_knots(equi, degree), degree) \
            if rational else 0.0

    def knots_of(self, x: np.ndarray) -> np.ndarray:
        """Interior unit-interval knots (sorted, clipped) for the variables ``x``."""
        if self.mode == "jupp":
            return jupp_to_knots(x)
        return np.sort(np.clip(x, 0.0, 1.0))

    def variables_of(self, theta: np.ndarray) -> np.ndarray:
        """Variables for the interior knots ``theta`` (strictly inside (0, 1), increasing)."""
        if self.mode == "jupp":
            return knots_to_jupp(theta)
        return np.array(theta, dtype=float)

    def run(self, x0: np.ndarray, *, ftol: float = 1e-10, max_iter: int = 200,
            max_solves: int = 10**9) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Levenberg-Marquardt from ``x0``: accepted iterates ``(xs, costs, rss, n_solves)``."""
        d = self.data
        xs, costs, rss, solves = FK.lm(
            np.ascontiguousarray(x0, dtype=float), self.mode == "jupp", self.degree, d.u, d.y,
            self.z, self.rational, self.lam0, WTOL, self.alpha, self.eps, FD_STEP, ftol,
            max_iter, max_solves)
        solves = solves + self.n_solves
        if solves.size:
            self.n_solves = int(solves[-1])
        return xs, costs, rss, solves


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
def solve_fixed(data: Data, kn: np.ndarray, degree: int, rational: bool, lam0: float | None = None
                ) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Coefficients, rss (normalised) and the basis at the unit-interval knot vector ``kn``."""
    m = data.m
    spans = np.empty(m, dtype=np.int64)
    vals = np.empty((m, degree + 1))
    res = np.empty((m, data.dim))
    n = kn.shape[0] - degree - 1
    q = data.dim + (1 if rational else 0)
    y = np.empty(n * q)
    z = data.z(rational)
    if rational and lam0 is None:
        lam0 = elsasser_lambda0(data, kn, degree)
    lam = FK.evaluate(kn, degree, data.u, data.y, z, rational, lam0 or 0.0, WTOL, spans, vals,
                      y, res)
    if lam < 0:
        raise ValueError("the least-squares system is singular for these knots and parameters")
    return y, float(np.sum(res**2)), spans, vals


def _damped_step(v: np.ndarray, cost: float, hmat: np.ndarray, grad: np.ndarray, mu: float,
                 nu: float, w0: int, trial: Callable[[np.ndarray], tuple]
                 ) -> tuple[np.ndarray | None, tuple, float, float, int]:
    """One Levenberg-Marquardt step (Marquardt scaling) that lowers ``cost``, or none.

    The damping ``mu`` grows by ``nu`` (doubling ``nu``) until the step is accepted or
    ``nu >= 2**30``. The log-weights ``v[w0:]`` of a trial point are centred and clipped to
    ``+-LOG_WMAX``; ``trial(vn)`` returns a tuple whose first entry is the cost at ``vn``.
    Returns ``(vn, trial(vn), mu, nu, n_trials)``, with ``vn = None`` if no step was accepted;
    ``n_trials`` counts the trial points evaluated (finite or not).
    """
    diag = np.maximum(np.diag(hmat), 1e-12 * max(np.max(np.diag(hmat)), 1e-300))
    n_trials = 0
    while nu < 2.0**30:
        try:
            step = np.linalg.solve(hmat + mu * np.diag(diag), -grad)
        except np.linalg.LinAlgError:
            mu *= nu
            nu *= 2.0
            continue
        vn = v + step
        sn = vn[w0:] - vn[w0:].mean()
        vn[w0:] = np.clip(sn, -LOG_WMAX, LOG_WMAX)
        n_trials += 1
        if np.all(np.isfinite(vn)):
            with np.errstate(all="ignore"):
                out = trial(vn)
            if np.isfinite(out[0]) and out[0] < cost:
                return vn, out, max(mu / 3.0, 1e-12), 2.0, n_trials
        mu *= nu
        nu *= 2.0
    return None, (), mu, nu, n_trials


def polish(data: Data, kn: np.ndarray, degree: int, y0: np.ndarray, spans: np.ndarray,
           vals: np.ndarray, max_iter: int = 100) -> tuple[np.ndarray, float]:
    """Levenberg-Marquardt on ``(P, log w)`` minimising the true residual ``sum |X(t_i) - M_i|^2``.

    ``y0`` are homogeneous coefficients ``(n*(dim+1),)`` with positive weights; the weights stay
    positive (``w = exp(s)``) and ``|s - mean(s)| <= LOG_WMAX`` (steps are projected there, so
    no weight degenerates to 0). The cost never increases. Returns the homogeneous coefficients
    and the rss (normalised units).
    """
    dim = data.dim
    c = y0.reshape(-1, dim + 1)
    w = c[:, -1]
    n = w.shape[0]
    s = np.log(w)
    v = np.concatenate([(c[:, :-1] / w[:, None]).ravel(), s - s.mean()])

    v, cost = FK.polish_lm(spans, vals, degree, np.ascontiguousarray(v), n, data.y, LOG_WMAX,
                           max_iter)
    pts = v[: n * dim].reshape(n, dim)
    w = np.exp(v[n * dim:])
    w = w / np.exp(np.mean(np.log(w)))
    return np.hstack([pts * w[:, None], w[:, None]]).ravel(), float(cost)


def joint_refine(data: Data, theta: np.ndarray, y0: np.ndarray, degree: int, alpha: float,
                 eps: float, max_iter: int = 50, ftol: float = 1e-10
                 ) -> Iterator[tuple[np.ndarray, np.ndarray, float, int]]:
    """Levenberg-Marquardt on knots (Jupp's log gaps), control points and log-weights together.

    The true residual ``S_i = X(t_i) - M_i`` of the NURBS, penalised as in eq. 17:
    ``sum (S_i + alpha Tail)^2``. Starts from unit-interval interior knots ``theta`` and
    homogeneous coefficients ``y0`` (positive weights); log-weights stay within ``LOG_WMAX``
    of their mean. Yields ``(theta, y, rss, n_evaluations)`` at the start and after every
    accepted step (the cost never increases).
    """
    k, dim = theta.shape[0], data.dim
    c = y0.reshape(-1, dim + 1)
    n = c.shape[0]
    w = c[:, -1]
    s = np.log(w)
    v = np.concatenate([knots_to_jupp(theta), (c[:, :-1] / w[:, None]).ravel(), s - s.mean()])
    free = np.arange(degree + 1, degree + 1 + k, dtype=np.int64)
    n_res = data.m * dim
    spans = np.empty(data.m, dtype=np.int64)
    vals = np.empty((data.m, degree + 1))
    tgrad = np.empty(k)

    def split(v):
        th = np.empty(k)
        g = FK.jupp_to_knots(v[:k], th)
        return th, g, v[k: k + n * dim].reshape(n, dim), np.ascontiguousarray(v[k + n * dim:])

    def penal(th, rss, ssum):
        tl = float(FK.tail(th, eps, tgrad))
        return rss + 2 * alpha * tl * ssum + n_res * (alpha * tl) ** 2, tl

    def cost_at(v):
        th, _, pts, lw = split(v)
        kn = data.full_knots(th, degree)
        FK.basis_rows(kn, degree, data.u, spans, vals)
        rss, _, _, ssum = FK.polish_normal(spans, vals, degree, pts, lw, data.y, False)
        return penal(th, rss, ssum)[0], rss

    def hom(v):
        th, _, pts, lw = split(v)
        ww = np.exp(lw - lw.mean())
        return th, np.hstack([pts * ww[:, None], ww[:, None]]).ravel()

    def normal(v):
        th, g, pts, lw = split(v)
        kn = data.full_knots(th, degree)
        rss, h, grad, cs, ssum = FK.joint_normal(kn, degree, data.u, free, FD_STEP, pts, lw,
                                                  data.y)
        cost, tl = penal(th, rss, ssum)
        dmat = np.eye(h.shape[0])
        dmat[:k, :k] = FK.jupp_jacobian(g)
        h = dmat.T @ h @ dmat
        grad = dmat.T @ grad
        cs = dmat.T @ cs
        tg = np.zeros(h.shape[0])
        tg[:k] = dmat[:k, :k].T @ tgrad
        h = h + alpha * (np.outer(cs, tg) + np.outer(tg, cs)) + n_res * alpha**2 * np.outer(tg, tg)
        grad = grad + alpha * tl * cs + alpha * tg * ssum + n_res * alpha**2 * tl * tg
        return cost, rss, h, grad

    n_eval = 1
    cost, rss, hmat, grad = normal(v)
    if not np.isfinite(cost):
        return
    yield (*hom(v), rss, n_eval)
    mu, nu = 1e-6, 2.0
    for _ in range(max_iter):
        vn, out, mu, nu, tries = _damped_step(v, cost, hmat, grad, mu, nu, k + n * dim, cost_at)
        n_eval += tries
        if vn is None:
            return
        cn, rn = out
        done = cost - cn <= ftol * cost or rn <= 1e-28 * n_res
        v = vn
        cost, rss, hmat, grad = normal(v)
        n_eval += k
        yield (*hom(v), rss, n_eval)
        if done:
            return
