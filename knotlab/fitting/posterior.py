"""The posterior of the knots of a free-knot fit: how well the data fix each knot.

:func:`sample_knot_posterior` runs the emcee ensemble
(:class:`~knotlab.fairing.ensemble.EnsembleSampler`)
on ``exp(-rss(knots) / (2 sigma^2))``, the control points and weights profiled out by
:func:`~knotlab.fitting.curve.fixed_knot_fit`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import integer, positive_integer
from ..fairing.ensemble import EnsembleSampler, integrated_time
from .curve import fixed_knot_fit

__all__ = ["KnotPosterior", "sample_knot_posterior"]


class _Constant:
    """A schedule at one temperature, never ending (the sampler stops at its budget)."""

    n_iterations = 2**62

    def __init__(self, temperature: float) -> None:
        self.temperature = temperature

    def temperatures(self, start: int, stop: int) -> np.ndarray:
        return np.full(max(0, min(stop, self.n_iterations) - start), self.temperature)


class _KnotLikelihood:
    """``rss(knots) / (2 sigma^2)`` as a problem over the interior knots (T = k = 1)."""

    def __init__(self, t, p, knots, degree, rational, sigma2, domain) -> None:
        self.t, self.p = t, p
        self.degree, self.rational, self.sigma2 = degree, rational, sigma2
        self.x0 = np.asarray(knots, dtype=float)
        self.ndim = self.x0.size
        self.a, self.b = domain
        self.lower = np.full(self.ndim, self.a)
        self.upper = np.full(self.ndim, self.b)

    def in_bounds(self, x: np.ndarray) -> bool:
        x = np.asarray(x, dtype=float)
        return bool(
            np.all(np.isfinite(x)) and x[0] > self.a and x[-1] < self.b and np.all(np.diff(x) > 0)
        )

    def rss(self, x: np.ndarray) -> float:
        if not self.in_bounds(x):
            return math.inf
        try:
            c = fixed_knot_fit(self.t, self.p, x, self.degree, self.rational)
        except ValueError:  # Schoenberg-Whitney violated: no fit on these knots
            return math.inf
        return float(np.sum((c.evaluate(self.t) - self.p) ** 2))

    def energy(self, x: np.ndarray) -> float:
        return self.rss(x) / (2.0 * self.sigma2)

    def energy_batch(self, X: np.ndarray) -> np.ndarray:
        return np.array([self.energy(x) for x in X])


@dataclass(frozen=True)
class KnotPosterior:
    """Samples of the interior knots of a free-knot fit under ``exp(-rss / (2 sigma^2))``.

    Attributes
    ----------
    samples : ndarray, shape (n_samples, n_knots)
        Walker positions after burn-in, ``n_samples = n_walkers * (n_steps - burn)``.
    rss : ndarray, shape (n_samples,)
        Their residual sums of squares.
    free_knots : ndarray, shape (n_knots,)
        The fitted knots (the start).
    sigma : float
        Noise level used.
    mean, std : ndarray, shape (n_knots,)
        Posterior mean and standard deviation of each knot.
    interval : ndarray, shape (2, n_knots)
        Central 90 % interval (5 % and 95 % quantiles) of each knot.
    acceptance : float
        Acceptance fraction after burn-in.
    autocorr_time : float
        Integrated autocorrelation time after burn-in (steps, max over knots); may be nan.
    n_evaluations : int
        Likelihood evaluations (fixed-knot fits), burn-in included.
    seconds : float
    """

    samples: np.ndarray
    rss: np.ndarray
    free_knots: np.ndarray
    sigma: float
    mean: np.ndarray
    std: np.ndarray
    interval: np.ndarray
    acceptance: float
    autocorr_time: float
    n_evaluations: int
    seconds: float


def sample_knot_posterior(
    fit_result: Any,
    params: Any,
    points: Any,
    *,
    sigma: float | None = None,
    degree: int | None = None,
    rational: bool | None = None,
    n_walkers: int | None = None,
    n_steps: int = 400,
    burn: int = 100,
    moves: Any = None,
    init_scale: float = 1e-3,
    rng: Any = None,
) -> KnotPosterior:
    """Sample the knots of a free-knot fit at its noise level, to see how well each is fixed.

    The log-likelihood of interior knots ``x`` is ``-rss(x) / (2 sigma^2)``, ``rss(x)`` the
    residual of :func:`knotlab.fitting.curve.fixed_knot_fit` on ``x`` (control points and weights
    profiled out); the prior is uniform over strictly increasing knots inside the data's
    domain (``-inf`` where the fit on ``x`` is impossible, e.g. Schoenberg-Whitney). The default
    noise level is the fit's: ``sigma^2 = rss / (N - p)``, ``N = m * dim`` observations and ``p``
    the fitted parameters (control-point coordinates, free weights, knots), as in the fit's
    AIC/BIC. Walkers start in a ball around the fitted knots (``init_scale`` times the distance
    to the domain's ends); the ensemble is :class:`EnsembleSampler` at ``T = k = 1``.

    Parameters
    ----------
    fit_result : FitResult
        A result of :func:`knotlab.fit`.
    params : array_like, shape (m,) or str
        The data parameters (a method name uses ``fit_result.params``).
    points : array_like, shape (m, dim) or (m,)
    sigma : float, optional
        Noise standard deviation; default from the fit as above.
    degree, rational : optional
        Default: those of ``fit_result.curve`` (rational if its weights are not all equal).
        Each rational likelihood evaluation runs the NURBS polish: about 100 times slower than
        a B-spline's linear solve.
    n_walkers, moves :
        As :class:`EnsembleSampler`.
    n_steps, burn : int
        Ensemble steps in all, and how many of them to drop.
    init_scale : float
    rng : numpy.random.Generator, int or None

    Returns
    -------
    KnotPosterior
    """
    start = time.perf_counter()
    curve = fit_result.curve
    knots = np.asarray(curve.interior_knots, dtype=float)
    if knots.size == 0:
        raise ValueError("fit_result has no interior knots to sample")
    t = np.asarray(fit_result.params if isinstance(params, str) else params, dtype=float)
    p = np.asarray(points, dtype=float)
    p = p.reshape(len(p), -1)
    if t.shape != (len(p),):
        raise ValueError(f"params must have shape ({len(p)},) like points; got {t.shape}")
    n_steps = positive_integer("n_steps", n_steps)
    burn = integer("burn", burn, low=0, high=n_steps - 1)  # [0, n_steps)
    degree = curve.degree if degree is None else degree
    if rational is None:
        rational = bool(np.ptp(curve.weights) > 0)
    rss_fit = float(fit_result.rss)
    if sigma is None:
        n_obs = p.size
        n_basis = knots.size + degree + 1
        n_par = n_basis * p.shape[1] + (n_basis - 1 if rational else 0) + knots.size
        if n_obs <= n_par or rss_fit <= 0:
            raise ValueError(
                f"cannot estimate sigma from the fit (N={n_obs} observations, {n_par} "
                f"parameters, rss={rss_fit}); pass sigma="
            )
        sigma = math.sqrt(rss_fit / (n_obs - n_par))
    sigma = float(sigma)
    if not (math.isfinite(sigma) and sigma > 0):
        raise ValueError(f"sigma must be positive and finite; got {sigma}")
    a, b = curve.domain
    like = _KnotLikelihood(t, p, knots, degree, bool(rational), sigma**2, (a, b))
    ens = EnsembleSampler(
        n_walkers,
        moves,
        init_scale=init_scale,
        vectorize=False,
        max_evaluations=None,
    )
    w = ens.walkers_for(knots.size)
    ens.max_evaluations = w * (n_steps + 1)
    states = list(ens.states(like, _Constant(1.0), rng, every=1, k=1.0))
    kept = states[burn:]
    chain = np.stack([st.walkers for st in kept])  # (steps, walkers, n_knots)
    samples = chain.reshape(-1, knots.size)
    rss = np.concatenate([st.walker_energies for st in kept]) * 2.0 * sigma**2
    return KnotPosterior(
        samples=samples,
        rss=rss,
        free_knots=knots.copy(),
        sigma=sigma,
        mean=samples.mean(axis=0),
        std=samples.std(axis=0),
        interval=np.quantile(samples, [0.05, 0.95], axis=0),
        acceptance=float(np.mean([st.acceptance for st in kept])),
        autocorr_time=integrated_time(chain),
        n_evaluations=int(states[-1].n_evaluations),
        seconds=time.perf_counter() - start,
    )
