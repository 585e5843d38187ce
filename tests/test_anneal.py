"""Metropolis annealing: reproducibility, the reference loop, constraints, t0, optimality."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab import shapes
from knotlab.fairing.anneal import GeometricCooling, Metropolis, State, auto_temperature
from knotlab.fairing.fair import fair, fair_states
from knotlab.fairing.problem import FairingProblem


def small_curve() -> kl.NurbsCurve:
    """A 6-point planar cubic: two free knots (the grid-search problem)."""
    p = np.array([[0, 0], [1, 2], [2, -1], [3, 1.5], [4, -2], [5, 0.5]], float)
    return kl.NurbsCurve(p)


def regular(states):
    """The states at every ``every`` iterations and the last (no time-driven progress states)."""
    return [s for s in states if not s.progress]


def _run(problem, sampler, seed, cooling=0.99, every=50):
    t0 = auto_temperature(problem, seed)
    return regular(sampler.states(problem, GeometricCooling(t0, cooling), seed, every=every))


# --------------------------------------------------------------------------------------------
# reproducibility and the reference implementation
# --------------------------------------------------------------------------------------------
def test_same_seed_same_result_bit_for_bit():
    c = shapes.curve("wave")
    a = fair(c, rng=42, cooling=0.995)
    b = fair(c, rng=np.random.default_rng(42), cooling=0.995)
    assert a.energy == b.energy
    assert np.array_equal(a.free_knots, b.free_knots)
    for key in a.trace:
        assert np.array_equal(a.trace[key], b.trace[key], equal_nan=True), key
    other = fair(c, rng=43, cooling=0.995)
    assert not np.array_equal(a.trace["energy"], other.trace["energy"])


@pytest.mark.parametrize("move", ["single", "all"])
@pytest.mark.parametrize("which", ["curve", "surface"])
def test_compiled_loop_equals_python_loop(move, which):
    shp = shapes.curve("helix") if which == "curve" else shapes.surface("cloth")
    pr = FairingProblem(shp, tessellation=3) if which == "surface" else FairingProblem(shp)
    fast = _run(pr, Metropolis(move=move, sweeps=2), 7, cooling=0.97, every=40)
    slow = _run(pr, Metropolis(move=move, sweeps=2, compiled=False), 7, cooling=0.97, every=40)
    assert len(fast) == len(slow) > 2
    for a, b in zip(fast, slow, strict=True):
        assert a.iteration == b.iteration and a.n_evaluations == b.n_evaluations
        # the same decisions; single-knot moves keep a running sum (incremental energies), the
        # reference loop recomputes every energy: they agree to rounding
        tol = 0.0 if move == "all" else 1e-12
        assert a.energy == pytest.approx(b.energy, rel=tol)
        assert a.best_energy == pytest.approx(b.best_energy, rel=tol)
        assert np.array_equal(a.free_knots, b.free_knots)
        assert np.array_equal(a.best_free_knots, b.best_free_knots)
        assert a.acceptance == b.acceptance


def test_a_callable_energy_runs_the_same_algorithm():
    c = small_curve()
    compiled = fair(c, rng=3, cooling=0.98)
    user = fair(c, metric=lambda s: kl.energy(s), rng=3, cooling=0.98)
    assert user.energy == compiled.energy
    assert np.array_equal(user.free_knots, compiled.free_knots)
    assert user.n_evaluations == compiled.n_evaluations


# --------------------------------------------------------------------------------------------
# the state space
# --------------------------------------------------------------------------------------------
@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(bound=st.floats(0.05, 3.0), move=st.sampled_from(["single", "all"]),
       step=st.one_of(st.none(), st.floats(0.01, 2.0)), seed=st.integers(0, 2**32 - 1),
       blocks=st.sampled_from([None, 1, 2]))
def test_knots_stay_ordered_and_in_bounds(bound, move, step, seed, blocks):
    pr = FairingProblem(shapes.curve("wave"), bound=bound)
    lo_dom, hi_dom = pr.shape.domain
    assert np.all(pr.lower >= lo_dom) and np.all(pr.upper <= hi_dom)
    smp = Metropolis(move=move, step=step, blocks=blocks, block_iterations=7)
    for s in smp.states(pr, GeometricCooling(50.0, 0.9), seed, every=10):
        for x in (s.free_knots, s.best_free_knots):
            assert np.all(x >= pr.lower) and np.all(x <= pr.upper)
            assert np.all(np.diff(np.concatenate([[lo_dom], x, [hi_dom]])) > 0)
            assert pr.in_bounds(x)
        assert s.best_energy <= s.energy
        pr.shape_at(s.free_knots)  # a valid knot vector


def test_infeasible_points_and_order_constraint():
    pr = FairingProblem(shapes.curve("gauss"), bound=1.5)
    x = np.array(pr.x0)
    x[0], x[1] = 2.2, 1.8  # both inside their boxes, but out of order
    assert np.all(x >= pr.lower) and np.all(x <= pr.upper)
    assert not pr.in_bounds(x)
    assert pr.energy(x) == math.inf
    assert pr.energy_batch(x[None, :])[0] == math.inf
    assert pr.energy_batch(np.full((1, pr.ndim), np.nan))[0] == math.inf


def test_patch_state_is_u_then_v():
    s = shapes.surface("rugby")  # 7 x 5: 3 u-knots, 1 v-knot
    pr = FairingProblem(s)
    assert pr.ndim == 4 and pr.n_free_u == 3
    assert np.array_equal(pr.x0, [1, 2, 3, 1])
    moved = pr.shape_at([1.2, 2.1, 2.9, 0.7])
    assert np.array_equal(moved.knots_u[4:7], [1.2, 2.1, 2.9])
    assert moved.knots_v[4] == 0.7


def test_subspace_blocks_move_one_block_at_a_time():
    pr = FairingProblem(shapes.surface("gauss"), tessellation=2)
    smp = Metropolis(blocks="uv", block_iterations=30)
    states = regular(smp.states(pr, GeometricCooling(30.0, 0.99), 0, every=30))
    first, second = states[0], states[1]
    assert np.array_equal(first.free_knots[3:], pr.x0[3:])  # only u moved in the first turn
    assert not np.array_equal(first.free_knots[:3], pr.x0[:3])
    assert np.array_equal(second.free_knots[:3], first.free_knots[:3])  # then only v
    assert not np.array_equal(second.free_knots[3:], first.free_knots[3:])
    windows = Metropolis(blocks=[[0], [1, 2]], block_iterations=20)
    s0 = regular(windows.states(FairingProblem(shapes.curve("gauss")), GeometricCooling(5.0), 1,
                                every=20))[0]
    assert np.array_equal(s0.free_knots[1:], [2.0, 3.0])


# --------------------------------------------------------------------------------------------
# schedule, t0, results
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("factor", [0.9, 0.99, 0.999])
def test_geometric_cooling_stops_below_t_min(factor):
    sch = GeometricCooling(3.0, factor, 0.01)
    n = sch.n_iterations
    temps = sch.temperatures(0, n + 10)
    assert temps.shape == (n,)
    assert temps[0] == 3.0 and temps[-1] >= 0.01 > 3.0 * factor**n
    assert np.allclose(np.diff(np.log(temps)), math.log(factor))
    assert GeometricCooling(2.0).t_min == pytest.approx(2e-4)


@pytest.mark.parametrize("move", ["single", "all"])
def test_auto_t0_gives_about_80_percent_acceptance(move):
    pr = FairingProblem(shapes.curve("wave"))
    t0 = auto_temperature(pr, 11, move=move)
    # fresh proposals from an independent stream: the uphill acceptance is near 0.8
    rng = np.random.default_rng(12345)
    n, step = 2000, 0.5 * pr.bound
    X = np.repeat(pr.x0[None, :], n, axis=0)
    if move == "single":
        X[np.arange(n), rng.integers(0, pr.ndim, n)] += step * rng.uniform(-1, 1, n)
    else:
        X += step * rng.uniform(-1, 1, X.shape)
    de = pr.energy_batch(X) - pr.energy(pr.x0)
    up = de[np.isfinite(de) & (de > 0)]
    assert up.size > 300
    assert np.mean(np.exp(-up / t0)) == pytest.approx(0.8, abs=0.05)
    # the run reports the acceptance it reached (of all proposals, infeasible ones included:
    # with move="all" about half of them leave the box); k only rescales T
    res = fair(pr.shape, rng=11, move=move, cooling=0.999, every=100)
    assert (0.7 if move == "single" else 0.3) < res.initial_acceptance <= 1.0
    assert auto_temperature(pr, 11, k=2.0, move=move) == pytest.approx(t0 / 2.0, rel=1e-9)


def test_result_fields_and_best_so_far():
    res = fair(shapes.curve("circle"), rng=5, cooling=0.99, every=25)
    tr = res.trace
    lengths = {len(v) for v in tr.values()}
    assert lengths == {len(tr["iteration"])}
    assert set(tr) == {"iteration", "temperature", "energy", "best_energy", "acceptance",
                       "n_evaluations"}
    assert tr["iteration"][-1] == res.n_iterations and tr["n_evaluations"][-1] == res.n_evaluations
    assert np.all(np.diff(tr["best_energy"]) <= 0)
    assert res.energy == tr["best_energy"][-1] == tr["best_energy"].min()
    assert res.energy <= res.initial_energy
    assert kl.energy(res.shape) == pytest.approx(res.energy, rel=1e-9)  # the running sum
    assert res.initial_energy == kl.energy(shapes.curve("circle"))
    assert np.all(np.diff(tr["temperature"]) < 0)


def test_fair_states_is_a_generator_of_states():
    gen = fair_states(shapes.curve("gauss"), rng=0, cooling=0.95, every=10)
    states = regular(gen)
    assert all(isinstance(s, State) for s in states)
    its = [s.iteration for s in states]
    n = GeometricCooling(1.0, 0.95).n_iterations
    assert its == [*range(10, n, 10), n] or its == list(range(10, n + 1, 10))


def test_a_sampler_object_with_states_is_accepted():
    calls = []

    class Fixed:
        def states(self, problem, schedule, rng, every, k):
            calls.append((schedule.n_iterations, every, k))
            x = np.array(problem.x0)
            e = problem.energy(x)
            yield State(1, schedule.t0, e, e, 0.0, x, x, 1)

    res = fair(shapes.curve("gauss"), sampler=Fixed(), t0=2.0, every=7, k=3.0)
    assert calls == [(GeometricCooling(2.0).n_iterations, 7, 3.0)]
    assert res.energy == res.initial_energy and res.n_iterations == 1


# --------------------------------------------------------------------------------------------
# quality: the optimum of an exhaustive grid search
# --------------------------------------------------------------------------------------------
def test_default_annealing_reaches_the_grid_search_optimum():
    c = small_curve()
    pr = FairingProblem(c)
    g = [np.linspace(lo, hi, 301) for lo, hi in zip(pr.lower, pr.upper, strict=True)]
    X = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, pr.ndim)
    grid_min = float(np.min(pr.energy_batch(X)))
    assert grid_min < 0.97 * pr.energy(pr.x0)  # the problem is not trivial
    hits = [fair(c, rng=seed).energy <= grid_min * 1.005 for seed in range(10)]
    assert sum(hits) >= 9, hits


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"cooling": 1.0}, "cooling must lie in"),
        ({"cooling": 0.0}, "cooling must lie in"),
        ({"cooling": -0.5}, "cooling must lie in"),
        ({"t0": 0.0}, "t0 must be > 0"),
        ({"t0": -1.0}, "t0 must be > 0"),
        ({"t0": "hot"}, "t0 must be 'auto'"),
        ({"t0": 1.0, "t_min": 1.0}, "t_min must satisfy"),
        ({"t0": 1.0, "t_min": 5.0}, "t_min must satisfy"),
        ({"t_min": 1e9}, "must be below t0"),
        ({"bound": 0.0}, "bound must be > 0"),
        ({"bound": -1}, "bound must be > 0"),
        ({"metric": "wobble"}, "valid metrics: curvature, distance"),
        ({"sampler": "gibbs"}, "valid samplers: metropolis, emcee"),
        ({"move": "some"}, "unknown move 'some'; valid: single, all"),
        ({"sweeps": 0}, "sweeps must be"),
        ({"every": 0}, "every must be"),
        ({"k": 0.0}, "k must be > 0"),
    ],
)
def test_bad_input(kwargs, match):
    with pytest.raises(ValueError, match=match):
        fair(shapes.curve("gauss"), **kwargs)
    with pytest.raises(ValueError, match=match):
        fair_states(shapes.curve("gauss"), **kwargs)  # checked at the call, not at next()


def test_nan_energy_is_an_error_not_an_accepted_move():
    def sometimes_nan(s):
        return float("nan") if s.knots[4] > 1.2 else kl.energy(s)

    with pytest.raises(ValueError, match="NaN"):
        fair(shapes.curve("gauss"), metric=sometimes_nan, t0=10.0, rng=0)
    with pytest.raises(ValueError, match="NaN"):
        fair(shapes.curve("gauss"), metric=lambda s: float("nan"), t0=1.0)


def test_default_annealing_reaches_the_grid_search_optimum_on_a_patch():
    g0 = np.random.default_rng(1)
    x = np.linspace(0, 4, 5)
    X, Y = np.meshgrid(x, x, indexing="ij")
    Z = 1.5 * np.sin(1.3 * X) * np.cos(Y) + g0.normal(0, 0.2, X.shape)
    s = kl.NurbsSurface(np.stack([X, Y, Z], -1))  # 5 x 5: one u-knot, one v-knot
    pr = FairingProblem(s, tessellation=4)
    g = [np.linspace(lo, hi, 101) for lo, hi in zip(pr.lower, pr.upper, strict=True)]
    grid_min = float(np.min(pr.energy_batch(
        np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 2))))
    hits = [fair(s, rng=seed, tessellation=4).energy <= grid_min * 1.005 for seed in range(10)]
    assert sum(hits) >= 9, hits


def test_sweeps_are_metropolis_steps_per_temperature():
    pr = FairingProblem(shapes.curve("gauss"))
    sch = GeometricCooling(5.0, 0.9)
    one = regular(Metropolis(sweeps=1).states(pr, sch, 0, every=1000))[-1]
    many = regular(Metropolis(sweeps=15).states(pr, sch, 0, every=1000))[-1]
    assert one.iteration == many.iteration == sch.n_iterations
    assert many.n_evaluations > 10 * one.n_evaluations
    assert many.n_evaluations <= 15 * sch.n_iterations + 1


def test_problem_input_checks():
    pr = FairingProblem(shapes.surface("rugby"))
    with pytest.raises(ValueError, match=r"x must have shape \(4,\)"):
        pr.energy([1.0, 2.0])
    with pytest.raises(ValueError, match=r"X must have shape \(m, 4\)"):
        pr.energy_batch(np.zeros(4))
    with pytest.raises(TypeError, match="bound must be a number"):
        FairingProblem(shapes.curve("wave"), bound="wide")
    with pytest.raises(ValueError, match="no interior knots"):
        FairingProblem(kl.NurbsCurve(np.eye(4)[:, :2]))
    with pytest.raises(TypeError, match="callable metric takes no options"):
        FairingProblem(shapes.curve("wave"), metric=lambda s: 1.0, dt=0.2)
    with pytest.raises(ValueError, match="blocks"):
        list(Metropolis(blocks=[[0], [9]]).states(FairingProblem(shapes.curve("wave")),
                                                  GeometricCooling(1.0), 0))
