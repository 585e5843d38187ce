"""Tests of :mod:`knotlab.fairing.ensemble`: the emcee sampler behind the annealing interface."""

from __future__ import annotations

import emcee
import numpy as np
import pytest
from scipy import stats

import knotlab as kl
from knotlab.fairing.anneal import GeometricCooling, State
from knotlab.fairing.ensemble import EnsembleSampler, EnsembleState, integrated_time, make_moves
from knotlab.fairing.problem import FairingProblem


class Quadratic:
    """Stand-in problem: ``E(x) = a * sum((x - c)**2)`` on a box; counts energy rows."""

    def __init__(self, ndim=1, c=0.0, a=1.0, lower=-10.0, upper=10.0):
        self.ndim = ndim
        self.c, self.a = c, a
        self.x0 = np.full(ndim, float(c))
        self.lower = np.full(ndim, float(lower))
        self.upper = np.full(ndim, float(upper))
        self.rows = 0

    def energy(self, x):
        self.rows += 1
        return float(self.a * np.sum((np.asarray(x) - self.c) ** 2))

    def energy_batch(self, X):
        X = np.asarray(X)
        self.rows += len(X)
        return self.a * np.sum((X - self.c) ** 2, axis=1)

    def in_bounds(self, x):
        return bool(np.all((x >= self.lower) & (x <= self.upper)))

    def shape_at(self, x):
        return x


class Constant:
    """A schedule at one fixed temperature for ``n_iterations`` ticks."""

    def __init__(self, t, n_iterations):
        self.t, self.n_iterations = t, n_iterations

    def temperatures(self, start, stop):
        stop = min(stop, self.n_iterations)
        return np.full(max(0, stop - start), self.t)


def regular(states):
    """The states every ``every`` steps and the last (no time-driven progress states)."""
    return [s for s in states if not s.progress]


def _samples(problem, sampler, t, steps, rng, burn=200):
    """Walker positions of every step after ``burn``; (n, ndim)."""
    sched = Constant(t, 10**9)
    s = EnsembleSampler(
        sampler.n_walkers, sampler.moves, init_scale=1.0, max_evaluations=sampler.n_walkers * steps
    )
    states = list(s.states(problem, sched, rng=rng, every=1))
    return np.concatenate([st.walkers for st in states[burn:]])


@pytest.mark.parametrize(
    ("moves", "steps"),
    [
        ("stretch", 1000),
        ("de", 1000),
        ([("de", 0.8), ("desnooker", 0.2)], 1000),
        ("walk", 300),  # slower per step, mixes faster
        ("kde", 120),  # independence proposals: slow per step (scipy KDE), nearly uncorrelated
    ],
)
def test_fixed_temperature_gaussian(moves, steps):
    # E = a (x - c)^2 at temperature T (k = 1): x ~ N(c, T / (2a)); emcee's own style of test
    a, c, t = 2.0, 0.7, 0.5
    problem = Quadratic(1, c=c, a=a, lower=c - 5.0, upper=c + 5.0)
    x = _samples(problem, EnsembleSampler(32, moves), t, steps, rng=42, burn=20)[:, 0]
    var = t / (2 * a)
    assert abs(x.mean() - c) < 0.1 * np.sqrt(var)
    assert abs(x.var() / var - 1) < 0.1


def test_fixed_temperature_truncated():
    # the box cuts the Gaussian: samples follow the truncated normal and never leave the box
    a, t = 0.5, 1.0  # N(0, 1)
    problem = Quadratic(1, c=0.0, a=a, lower=-0.5, upper=1.5)
    problem.x0 = np.array([0.5])
    x = _samples(problem, EnsembleSampler(32), t, 1500, rng=3)[:, 0]
    assert x.min() >= -0.5 and x.max() <= 1.5
    ref = stats.truncnorm(-0.5, 1.5)
    assert abs(x.mean() - ref.mean()) < 0.03
    assert abs(x.var() / ref.var() - 1) < 0.08


def test_fixed_temperature_2d_k():
    # k and T enter as k * T; in 2-D both coordinates have variance k T / (2a)
    a, t, kb = 1.0, 0.25, 4.0
    problem = Quadratic(2, c=1.0, a=a)
    s = EnsembleSampler(16, init_scale=1.0, max_evaluations=16 * 1500)
    states = list(s.states(problem, Constant(t, 10**9), rng=5, every=1, k=kb))
    x = np.concatenate([st.walkers for st in states[200:]])
    assert np.allclose(x.mean(axis=0), 1.0, atol=0.1)
    assert np.allclose(x.var(axis=0), kb * t / (2 * a), rtol=0.1)
    assert abs(np.corrcoef(x.T)[0, 1]) < 0.1


def test_same_seed_same_states():
    problem = Quadratic(3, c=0.5, a=1.0, lower=0.0, upper=1.0)
    sched = GeometricCooling(1.0, 0.99, 1e-3)
    s = EnsembleSampler(moves=[("de", 0.8), ("desnooker", 0.2)])
    a = regular(s.states(problem, sched, rng=7, every=10))
    b = regular(s.states(problem, sched, rng=np.random.default_rng(7), every=10))
    c = regular(s.states(problem, sched, rng=8, every=10))
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.walkers, y.walkers)
        assert x.best_energy == y.best_energy and x.acceptance == y.acceptance
    assert not np.array_equal(a[-1].walkers, c[-1].walkers)


def test_global_numpy_state_untouched():
    np.random.seed(0)  # noqa: NPY002 - the point: emcee must not touch it
    before = np.random.get_state()[1].copy()  # noqa: NPY002
    list(EnsembleSampler().states(Quadratic(2), GeometricCooling(1.0, 0.9, 1e-2), rng=1))
    assert np.array_equal(np.random.get_state()[1], before)  # noqa: NPY002


def test_counts_schedule_and_best():
    problem = Quadratic(4, c=0.3, a=1.0, lower=0.0, upper=1.0)
    sched = GeometricCooling(2.0, 0.995, 1e-3)
    s = EnsembleSampler()
    w = s.walkers_for(4)
    assert w == 8
    states = regular(s.states(problem, sched, rng=0, every=7))
    last = states[-1]
    assert all(isinstance(st, EnsembleState) and isinstance(st, State) for st in states)
    # one iteration = one ensemble step = n_walkers proposals, plus the initial ensemble
    assert [st.n_evaluations for st in states] == [w * (st.iteration + 1) for st in states]
    assert problem.rows <= last.n_evaluations
    # the schedule is indexed by evaluations: ceil(n_iterations / w) steps in all
    assert last.iteration == -(-sched.n_iterations // w)
    assert [st.iteration for st in states[:-1]] == list(range(7, last.iteration, 7))
    temps = [st.temperature for st in states]
    assert temps == sorted(temps, reverse=True)
    assert temps[-1] == pytest.approx(sched.temperatures(w * (last.iteration - 1), 10**9)[0])
    best = [st.best_energy for st in states]
    assert best == sorted(best, reverse=True)
    assert last.best_energy == pytest.approx(problem.energy(last.best_free_knots), rel=1e-12)
    assert last.best_energy <= last.energy <= last.mean_energy
    assert last.best_energy < 1e-3  # annealed to the minimum
    assert all(0 <= st.acceptance <= 1 for st in states)


def test_max_evaluations_and_step_unit():
    problem = Quadratic(2)
    sched = GeometricCooling(1.0, 0.999, 1e-3)
    states = list(EnsembleSampler(max_evaluations=1000).states(problem, sched, rng=0, every=50))
    assert states[-1].n_evaluations <= 1000
    assert states[-1].n_evaluations > 1000 - 8
    sched = GeometricCooling(1.0, 0.99, 1e-3)
    states = list(EnsembleSampler(schedule_unit="step").states(problem, sched, rng=0, every=500))
    assert states[-1].iteration == sched.n_iterations
    assert len([s for s in states if not s.progress]) == 2


def test_autocorr_time():
    rng = np.random.default_rng(0)
    # AR(1) chains, rho = 0.8: tau = (1 + rho) / (1 - rho) = 9
    n, w = 20000, 4
    x = np.zeros((n, w, 1))
    eps = rng.standard_normal((n, w, 1))
    for i in range(1, n):
        x[i] = 0.8 * x[i - 1] + eps[i]
    assert integrated_time(x) == pytest.approx(9.0, rel=0.15)
    assert np.isnan(integrated_time(x[:5]))
    assert np.isnan(integrated_time(np.ones((100, 4, 2))))
    states = list(
        EnsembleSampler(8, init_scale=1.0, max_evaluations=8 * 400).states(
            Quadratic(2), Constant(1.0, 10**9), rng=1, every=200
        )
    )
    assert all(1.0 < st.autocorr_time < 200 for st in states)


def _wave():
    x = np.arange(9.0)
    return kl.NurbsCurve(np.c_[x, 2 * np.sin(x)])


def test_fairing_problem_bounds_and_order():
    # bound 0.8 > 0.5: the boxes overlap, so the order constraint bites
    problem = FairingProblem(_wave(), bound=0.8)
    sched = GeometricCooling(5.0, 0.99, 1e-2)
    states = list(EnsembleSampler(init_scale=1.0).states(problem, sched, rng=2, every=5))
    for st in states:
        for x in np.vstack([st.walkers, st.best_free_knots]):
            assert np.all(x >= problem.lower) and np.all(x <= problem.upper)
            assert np.all(np.diff(np.r_[0.0, x, 6.0]) > 0)
            assert problem.in_bounds(x)
    last = states[-1]
    assert last.best_energy == problem.energy(last.best_free_knots)
    assert last.best_energy < problem.energy(problem.x0)


def test_vectorize_false_matches():
    problem = FairingProblem(_wave())
    sched = GeometricCooling(1.0, 0.98, 1e-2)
    a = list(EnsembleSampler().states(problem, sched, rng=4))[-1]
    b = list(EnsembleSampler(vectorize=False).states(problem, sched, rng=4))[-1]
    assert np.allclose(a.walkers, b.walkers, rtol=0, atol=1e-9)
    assert a.best_energy == pytest.approx(b.best_energy, rel=1e-12)


def test_make_moves():
    m = make_moves([("de", 0.8), ("desnooker", 0.2)])
    assert [type(x) for x, _ in m] == [emcee.moves.DEMove, emcee.moves.DESnookerMove]
    assert [w for _, w in m] == [0.8, 0.2]
    own = emcee.moves.StretchMove(a=3.0)
    assert make_moves(own)[0][0] is own
    default = make_moves(None)
    assert [type(x) for x, _ in default] == [emcee.moves.DEMove, emcee.moves.DESnookerMove]
    assert isinstance(make_moves("stretch")[0][0], emcee.moves.StretchMove)
    assert isinstance(make_moves("DE-Snooker")[0][0], emcee.moves.DESnookerMove)


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"n_walkers": 7}, ValueError, "n_walkers"),
        ({"n_walkers": 2.0}, TypeError, "n_walkers"),
        ({"moves": "hmc"}, ValueError, "unknown move 'hmc'"),
        ({"moves": [("de", -1.0)]}, ValueError, "weight"),
        ({"moves": 3}, TypeError, "moves"),
        ({"init_scale": 0.0}, ValueError, "init_scale"),
        ({"stage_steps": 0}, ValueError, "stage_steps"),
        ({"schedule_unit": "sweep"}, ValueError, "schedule_unit"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        EnsembleSampler(**kwargs)


def test_too_few_walkers_for_problem():
    with pytest.raises(ValueError, match=r"n_walkers must be >= 2 \* ndim = 8"):
        list(EnsembleSampler(4).states(Quadratic(4), GeometricCooling(1.0, 0.9, 0.1)))
    with pytest.raises(ValueError, match="every"):
        list(EnsembleSampler().states(Quadratic(1), GeometricCooling(1.0, 0.9, 0.1), every=0))


def test_sweeps_is_for_metropolis_only():
    wave = kl.shapes.curve("wave")
    for sampler in ("emcee", EnsembleSampler()):
        with pytest.raises(ValueError, match=r"sweeps=3 applies to sampler='metropolis' only"):
            kl.fair(wave, sampler=sampler, sweeps=3, cooling=0.5, rng=0)
        with pytest.raises(ValueError, match="sweeps=3"):
            kl.fair_states(wave, sampler=sampler, sweeps=3, cooling=0.5, rng=0)
    # the default (1) is fine with emcee, and sweeps still means something for Metropolis
    assert kl.fair(wave, sampler="emcee", cooling=0.5, rng=0, every=5).n_iterations > 0
    one = kl.fair(wave, cooling=0.5, rng=0, sweeps=1)
    three = kl.fair(wave, cooling=0.5, rng=0, sweeps=3)
    assert three.n_evaluations > one.n_evaluations


@pytest.mark.parametrize("name", ["gauss", "wave"])
def test_fair_with_emcee(name):
    shape = kl.shapes.curve(name)
    res = kl.fair(shape, sampler="emcee", cooling=0.99, rng=11, every=5)
    assert isinstance(res, kl.FairingResult)
    assert res.energy < res.initial_energy
    assert res.energy == pytest.approx(kl.energy(res.shape), rel=1e-9)
    tr = res.trace
    n = len(tr["iteration"])
    assert n >= 2 and all(len(v) == n for v in tr.values())
    assert {"autocorr_time", "mean_energy"} <= set(tr)
    assert np.all(np.diff(tr["best_energy"]) <= 0)
    w = EnsembleSampler().walkers_for(res.problem.ndim)
    assert res.n_evaluations == w * (res.n_iterations + 1)
    # the same seed gives the same result through fair(); a sampler object works too
    again = kl.fair(shape, sampler=EnsembleSampler(), cooling=0.99, rng=11, every=5)
    assert np.array_equal(again.free_knots, res.free_knots) and again.energy == res.energy


@pytest.fixture(scope="module")
def titanium_fit():
    from knotlab.data import titanium
    from knotlab.fitting.curve import fit

    x, y = titanium()
    return x, y, fit(x, y, n_knots=4, rational=False, rng=0)


def test_knot_posterior(titanium_fit):
    from knotlab.fitting.posterior import sample_knot_posterior

    x, y, res = titanium_fit
    post = sample_knot_posterior(res, x, y, n_steps=250, burn=100, rng=3)
    n = res.free_knots.size
    w = EnsembleSampler().walkers_for(n)
    assert post.samples.shape == (w * 150, n) and post.rss.shape == (w * 150,)
    assert post.n_evaluations == w * 251
    # the prior: strictly increasing knots inside the data's domain
    assert np.all(np.diff(post.samples, axis=1) > 0)
    assert np.array_equal(post.free_knots, res.free_knots)  # the start: the fit's free knots
    assert post.samples.min() > x.min() and post.samples.max() < x.max()
    # the default noise level is the fit's: sigma^2 = rss / (N - p), p = 8 + 4 parameters
    assert post.sigma == pytest.approx(np.sqrt(res.rss / (len(x) - 12)), rel=1e-12)
    # rss of the samples really is the fixed-knot rss; the fit is (near) the posterior mode
    from knotlab.fitting.curve import fixed_knot_fit

    c = fixed_knot_fit(x, y, post.samples[-1], rational=False)
    assert post.rss[-1] == pytest.approx(np.sum((c.evaluate(x)[:, 0] - y) ** 2), rel=1e-9)
    assert post.rss.min() >= res.rss * (1 - 1e-6)
    # near the mode, (rss - rss_min) / (2 sigma^2) is about chi2(n) / 2: mean n / 2
    excess = np.mean(post.rss - res.rss) / (2 * post.sigma**2)
    assert 0.3 * n / 2 < excess < 3 * n / 2
    assert np.all(post.std > 0) and np.all(post.interval[0] < post.interval[1])
    assert np.all((post.interval[0] <= post.mean) & (post.mean <= post.interval[1]))
    assert 0 < post.acceptance < 1
    # twice the noise: a wider posterior
    wide = sample_knot_posterior(res, x, y, sigma=2 * post.sigma, n_steps=250, burn=100, rng=3)
    assert np.median(wide.std / post.std) > 1.3


def test_knot_posterior_bad_input(titanium_fit):
    from knotlab.fitting.posterior import sample_knot_posterior

    x, y, res = titanium_fit
    with pytest.raises(ValueError, match="burn"):
        sample_knot_posterior(res, x, y, n_steps=10, burn=10)
    with pytest.raises(ValueError, match="params must have shape"):
        sample_knot_posterior(res, x[:-1], y)
    with pytest.raises(ValueError, match="sigma"):
        sample_knot_posterior(res, x, y, sigma=-1.0)


def test_nan_energy_raises():
    class NanAbove(Quadratic):
        def energy_batch(self, X):
            E = super().energy_batch(X)
            return np.where(np.asarray(X)[:, 0] > 0.5, np.nan, E)

    with pytest.raises(ValueError, match="NaN"):
        list(EnsembleSampler(init_scale=1.0).states(NanAbove(2), GeometricCooling(1.0, 0.9, 0.1)))


def test_initial_ball():
    problem = FairingProblem(_wave(), bound=0.8)
    s = EnsembleSampler(init_scale=0.25)
    X = s.initial_walkers(problem, 40, np.random.default_rng(0))
    x0, lo, hi = problem.x0, problem.lower, problem.upper
    assert X.shape == (40, problem.ndim)
    assert np.all(X >= x0 - 0.25 * (x0 - lo)) and np.all(X <= x0 + 0.25 * (hi - x0))
    assert all(problem.in_bounds(x) for x in X)
    # independent walkers spread in every knot; full-box draws are redrawn until feasible
    assert np.all(X.std(axis=0) > 0.02)
    Y = EnsembleSampler(init_scale=1.0).initial_walkers(problem, 40, np.random.default_rng(0))
    assert all(problem.in_bounds(x) for x in Y)
