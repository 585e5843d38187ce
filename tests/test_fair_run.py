"""fair_states' run object, bounded runs and traces, prompt states on large shapes, and the
fairing's input checks (issues 10, 11 and 12)."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

import knotlab as kl
from knotlab import shapes
from knotlab.fairing.anneal import MAX_ITERATIONS, GeometricCooling, Metropolis
from knotlab.fairing.ensemble import EnsembleSampler
from knotlab.fairing.fair import TRACE_LENGTH, FairingRun, check_settings, fair, fair_states
from knotlab.fairing.problem import FairingProblem


def _same_result(a, b):
    assert a.energy == b.energy and a.initial_energy == b.initial_energy
    assert np.array_equal(a.free_knots, b.free_knots)
    assert a.n_iterations == b.n_iterations and a.n_evaluations == b.n_evaluations
    assert a.t0 == b.t0 and a.initial_acceptance == b.initial_acceptance
    assert set(a.trace) == set(b.trace)
    for key in a.trace:
        assert np.array_equal(a.trace[key], b.trace[key], equal_nan=True), key


# --------------------------------------------------------------------------------------------
# the run object: fair is the last state of fair_states by construction
# --------------------------------------------------------------------------------------------
def test_fair_is_the_run_exhausted():
    c = shapes.curve("wave")
    res = fair(c, rng=0, cooling=0.99)
    run = fair_states(c, rng=0, cooling=0.99)
    assert isinstance(run, FairingRun) and iter(run) is run
    states = list(run)
    _same_result(res, run.result())
    assert res.n_iterations == states[-1].iteration
    assert res.energy == states[-1].best_energy


def test_the_paper_value_of_the_wave_is_kept():
    # issue 12: on unit-spaced knots nothing changes: kl.fair(wave, rng=0) ends at 391.22
    res = kl.fair(shapes.curve("wave"), rng=0)
    assert round(res.energy, 2) == 391.22
    assert round(res.initial_energy, 2) == 400.58
    assert res.n_iterations == 9206


@pytest.mark.parametrize("sampler", ["metropolis", "emcee"])
def test_result_is_valid_after_any_number_of_states(sampler):
    c = shapes.curve("gauss")
    run = fair_states(c, rng=2, cooling=0.95, every=5, sampler=sampler)
    with pytest.raises(ValueError, match="no state yet"):
        run.result()
    seen = []
    for s in run:
        seen.append(s)
        r = run.result()
        assert r.n_iterations == s.iteration and r.energy == s.best_energy
        assert np.array_equal(r.free_knots, s.best_free_knots)
        assert r.trace["iteration"][-1] == s.iteration
        assert kl.energy(r.shape) == pytest.approx(r.energy, rel=1e-9)
        if len(seen) == 3:
            break
    run.close()
    assert run.result().n_iterations == seen[-1].iteration  # still valid after the stop


def test_inputs_are_checked_when_fair_states_is_called():
    with pytest.raises(ValueError, match="blocks"):
        fair_states(shapes.curve("wave"), blocks=[[0], [99]])
    with pytest.raises(TypeError, match="sweeps must be an integer"):
        fair_states(shapes.curve("wave"), sweeps="x")


def test_results_do_not_depend_on_how_the_run_is_cut():
    # issue 11: states every 0.2 s whatever the size, results bit for bit whatever the timing.
    # yield_seconds=0 yields (and cuts the compiled work) after every single iteration
    c = shapes.curve("helix")
    for move in ("single", "all"):
        a = fair(c, rng=4, cooling=0.99, move=move)
        run = fair_states(c, rng=4, cooling=0.99, move=move,
                          sampler=Metropolis(move=move, yield_seconds=0.0))
        states = list(run)
        assert len(states) > 400  # one state per iteration
        assert sum(not s.progress for s in states) == len(a.trace["iteration"])
        _same_result(a, run.result())


# --------------------------------------------------------------------------------------------
# bounded schedules and traces (issue 11 item 3)
# --------------------------------------------------------------------------------------------
def test_endless_schedules_are_refused_with_the_default_in_the_message():
    msg = rf"max_iterations={MAX_ITERATIONS} \(the default is {MAX_ITERATIONS}\)"
    with pytest.raises(ValueError, match=r"8\.[0-9]e\+16 iterations.*" + msg):
        fair(shapes.curve("wave"), cooling=0.9999999999999999)
    with pytest.raises(ValueError, match=msg):
        fair_states(shapes.curve("wave"), cooling=0.9999999999999999, t0=1.0)
    with pytest.raises(ValueError, match="more than max_iterations=1000"):
        check_settings(cooling=0.999, max_iterations=1000)  # as a sweep checks its grid
    with pytest.raises(TypeError, match="max_iterations must be an integer"):
        check_settings(max_iterations=1e6)
    # a longer schedule is fine when asked for
    assert GeometricCooling(1.0, 0.99999, max_iterations=10**6).n_iterations == 921_030


def test_the_trace_is_decimated_to_a_fixed_size():
    res = fair(shapes.curve("gauss"), rng=0, cooling=0.999, every=1)  # 9206 states
    tr = res.trace
    n = len(tr["iteration"])
    assert TRACE_LENGTH // 2 <= n <= TRACE_LENGTH + 1
    assert len({len(v) for v in tr.values()}) == 1
    assert tr["iteration"][-1] == res.n_iterations == 9206
    steps = np.diff(tr["iteration"][:-1])
    assert np.all(steps == steps[0]) and steps[0] in (4, 8)  # every second row dropped, twice
    assert np.all(np.diff(tr["best_energy"]) <= 0)


def test_huge_and_tiny_temperatures_give_a_schedule_not_a_math_error():
    sch = GeometricCooling(1e300, 0.999, 1e-300)
    assert sch.n_iterations == pytest.approx(-600 * math.log(10) / math.log(0.999), rel=1e-5)
    res = fair(shapes.curve("gauss"), t0=1e300, t_min=1e-300, cooling=0.5, rng=0)
    assert np.isfinite(res.energy)
    with pytest.raises(ValueError, match="too small: the default t_min"):
        GeometricCooling(1e-320)


# --------------------------------------------------------------------------------------------
# Stop on a large shape (issue 11 item 5)
# --------------------------------------------------------------------------------------------
def _big_curve(n: int = 20_000) -> kl.NurbsCurve:
    g = np.random.default_rng(0)
    x = np.arange(n, dtype=float)
    return kl.NurbsCurve(np.c_[x, g.normal(0, 1, n)])


def test_a_large_curve_yields_states_long_before_a_trace_point():
    # 20,000 control points, all-knot moves: every iteration is a full evaluation of ~200,000
    # points, so 5000 iterations take minutes; the run still yields within a fraction of a
    # second (a progress state), so a consumer can stop it
    run = fair_states(_big_curve(), move="all", t0=1.0, every=5000, rng=0)
    start = time.perf_counter()
    first = next(run)
    wait = time.perf_counter() - start
    second = next(run)
    run.close()
    print(f"first state after {wait:.2f} s at iteration {first.iteration}")
    assert first.progress and second.progress
    assert 0 < first.iteration < second.iteration < 5000
    res = run.result()
    assert res.n_iterations == second.iteration
    assert res.energy == pytest.approx(kl.energy(res.shape), rel=1e-9)


def test_single_knot_moves_on_a_large_curve_are_cheap():
    # the same curve with the default single-knot moves: incremental energies, a whole
    # trace interval of 100 iterations in one piece
    run = fair_states(_big_curve(), t0=1.0, rng=0)
    s = next(run)
    run.close()
    assert s.iteration == 100 and not s.progress and s.n_evaluations > 50


# --------------------------------------------------------------------------------------------
# reparametrisation (issue 12 item 1)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("a", "b"), [(100.0, 0.0), (0.01, 0.0), (1 / 6, 0.0), (2.5, 7.0)])
def test_fairing_a_remapped_shape_gives_the_unit_knot_result(a, b):
    wave = shapes.curve("wave")
    ref = fair(wave, rng=0, cooling=0.995)
    moved = fair(wave.with_knots(a * wave.knots + b), rng=0, cooling=0.995)
    assert moved.energy == pytest.approx(ref.energy, rel=1e-9)
    assert moved.initial_energy == pytest.approx(ref.initial_energy, rel=1e-9)
    np.testing.assert_allclose(moved.free_knots, a * ref.free_knots + b, rtol=1e-9)
    assert moved.t0 == pytest.approx(ref.t0, rel=1e-8)


def test_fairing_a_remapped_patch_gives_the_unit_knot_result():
    s = shapes.surface("terrain")
    ref = fair(s, rng=1, cooling=0.98, tessellation=3)
    m = s.with_knots(3.0 * s.knots_u - 2.0, 0.25 * s.knots_v + 10.0)
    moved = fair(m, rng=1, cooling=0.98, tessellation=3)
    assert moved.energy == pytest.approx(ref.energy, rel=1e-9)
    nu = ref.problem.n_free_u
    np.testing.assert_allclose(moved.free_knots[:nu], 3.0 * ref.free_knots[:nu] - 2.0, rtol=1e-9)
    np.testing.assert_allclose(moved.free_knots[nu:], 0.25 * ref.free_knots[nu:] + 10.0,
                               rtol=1e-9)


def test_the_bound_is_a_fraction_of_the_neighbouring_spans():
    knots = [0, 0, 0, 0, 0.5, 2.0, 2.2, 6.0, 6, 6, 6]  # chord-length-like
    c = kl.NurbsCurve(np.random.default_rng(0).normal(size=(7, 2)), knots=knots)
    pr = FairingProblem(c, bound=0.5)
    x0 = np.array([0.5, 2.0, 2.2])
    np.testing.assert_allclose(pr.x0, x0)
    np.testing.assert_allclose(pr.lower, x0 - 0.5 * np.diff([0.0, 0.5, 2.0, 2.2]))
    np.testing.assert_allclose(pr.upper, x0 + 0.5 * np.diff([0.5, 2.0, 2.2, 6.0]))
    np.testing.assert_allclose(pr.spans, 0.5 * (np.array([2.0, 2.2, 6.0]) - [0.0, 0.5, 2.0]))
    res = fair(c, rng=0, cooling=0.99)  # knots never reorder
    assert np.all(np.diff(np.r_[0.0, res.free_knots, 6.0]) > 0)
    assert np.all((res.free_knots >= pr.lower) & (res.free_knots <= pr.upper))
    unit = FairingProblem(shapes.curve("wave"), bound=0.5)  # the paper's +-0.5
    np.testing.assert_array_equal(unit.lower, unit.x0 - 0.5)
    np.testing.assert_array_equal(unit.upper, unit.x0 + 0.5)


# --------------------------------------------------------------------------------------------
# messages and argument types (issue 10 and 11, low items)
# --------------------------------------------------------------------------------------------
def test_wrong_types_are_type_errors_everywhere():
    with pytest.raises(TypeError, match="sweeps must be an integer, got 'x'"):
        Metropolis(sweeps="x")
    with pytest.raises(TypeError, match="stage_steps must be an integer, got 'x'"):
        EnsembleSampler(stage_steps="x")
    with pytest.raises(TypeError, match="block_iterations must be an integer"):
        Metropolis(block_iterations=2.0)
    with pytest.raises(TypeError, match="every must be an integer"):
        fair(shapes.curve("gauss"), every=10.0)
    with pytest.raises(TypeError, match="cooling must be a number"):
        fair(shapes.curve("gauss"), cooling="0.9")
    with pytest.raises(TypeError, match="bound must be a number"):
        check_settings(bound="wide")
    with pytest.raises(TypeError, match="t0 must be a number"):
        check_settings(t0=True)
    with pytest.raises(TypeError, match="k must be a number"):
        EnsembleSampler().states(FairingProblem(shapes.curve("gauss")), GeometricCooling(1.0),
                                 0, 10, "1")
    with pytest.raises(TypeError, match="n_walkers must be an integer"):
        EnsembleSampler(n_walkers=8.0)
    with pytest.raises(ValueError, match="init_scale must lie in"):
        EnsembleSampler(init_scale=1.5)


def test_a_metric_that_is_always_inf_gets_a_clear_message():
    with pytest.raises(ValueError, match=r"the energy at the starting knots .* is inf; it must "
                                         r"be finite there"):
        fair(shapes.curve("gauss"), metric=lambda s: math.inf)
    with pytest.raises(ValueError, match="is inf"):
        fair(shapes.curve("gauss"), metric=lambda s: math.inf, t0=1.0)


def test_a_user_metric_may_reject_knots_with_inf():
    def no_first_knot_above_1(s):
        return math.inf if s.knots[4] > 1.0 else kl.energy(s)

    res = fair(shapes.curve("gauss"), metric=no_first_knot_above_1, rng=0, cooling=0.98)
    assert res.free_knots[0] <= 1.0 and np.isfinite(res.energy)


def test_auto_sweeps_grow_with_the_free_knots():
    g = np.random.default_rng(0)
    big = kl.NurbsCurve(np.c_[np.arange(100.0), g.normal(0, 1, 100)])
    assert Metropolis(sweeps="auto").sweeps_for(FairingProblem(big)) == 6  # 96 free knots
    wave = shapes.curve("wave")
    assert Metropolis(sweeps="auto").sweeps_for(FairingProblem(wave)) == 1
    _same_result(fair(wave, rng=0, cooling=0.99, sweeps="auto"), fair(wave, rng=0, cooling=0.99))
    a = fair(big, rng=0, cooling=0.99, sweeps="auto")
    b = fair(big, rng=0, cooling=0.99, sweeps=6)
    _same_result(a, b)
    with pytest.raises(ValueError, match="sweeps must be >= 1"):
        Metropolis(sweeps=0)
    with pytest.raises(TypeError, match="sweeps must be an integer"):
        Metropolis(sweeps="many")
