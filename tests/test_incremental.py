"""Incremental energies (issue 12): every state of a single-knot run equals a full evaluation.

A single-knot move updates only the contributions of the spans (patch strips) the knot
touches; the samplers keep a running sum. Here every metric record runs hot (most moves
accepted) and each state's energy and best energy are compared with a fresh full evaluation of
its knots, on non-uniform knots, all degrees, rational shapes, closed curves and 1-3 dimensions.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab import shapes
from knotlab.fairing.anneal import GeometricCooling, Metropolis
from knotlab.fairing.problem import FairingProblem

CURVE_METRICS = ("curvature", "distance", "length", "approx_length", "approx_curvature",
                 "elastic")
SURFACE_METRICS = ("curvature", "distance", "length", "approx_length", "approx_curvature")


def random_curve(seed: int, degree: int, dim: int, n: int) -> kl.NurbsCurve:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.3, 3.0, n - degree))  # chord-length-like, non-uniform
    knots = np.r_[np.zeros(degree + 1), t[:-1], np.full(degree + 1, t[-1])]
    return kl.NurbsCurve(rng.normal(size=(n, dim)), rng.uniform(0.5, 2.0, n), knots, degree)


def random_patch(seed: int, du: int, dv: int, nu: int, nv: int) -> kl.NurbsSurface:
    rng = np.random.default_rng(seed)

    def kv(n, p):
        t = np.cumsum(rng.uniform(0.3, 2.0, n - p))
        return np.r_[np.zeros(p + 1), t[:-1], np.full(p + 1, t[-1])]

    X, Y = np.meshgrid(np.arange(nu, dtype=float), np.arange(nv, dtype=float), indexing="ij")
    P = np.stack([X, Y, rng.normal(0, 0.8, X.shape)], -1)
    return kl.NurbsSurface(P, rng.uniform(0.5, 2.0, (nu, nv)), kv(nu, du), kv(nv, dv), du, dv)


def check_states_against_full(problem: FairingProblem, seed: int, iterations: int = 50) -> int:
    """Run hot, compare every state with full evaluations; return how many states moved."""
    t0 = 10.0 * max(1.0, abs(problem.energy(problem.x0)))
    sch = GeometricCooling(t0, 0.995, t0 * 0.5)
    smp = Metropolis(sweeps=3, yield_seconds=0.0)  # every compiled call yields: many states
    moved = 0
    prev = problem.x0
    for s in smp.states(problem, sch, seed, every=25):
        full = problem.energy(s.free_knots)
        assert s.energy == pytest.approx(full, rel=1e-9, abs=1e-12), s.iteration
        best = problem.energy(s.best_free_knots)
        assert s.best_energy == pytest.approx(best, rel=1e-9, abs=1e-12), s.iteration
        moved += not np.array_equal(s.free_knots, prev)
        prev = s.free_knots
        if s.iteration >= iterations:
            break
    return moved


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**31), degree=st.integers(1, 5), dim=st.integers(1, 3),
       metric=st.sampled_from(CURVE_METRICS), closed=st.booleans(), extra=st.integers(1, 12))
def test_curve_running_energy_equals_full_evaluation(seed, degree, dim, metric, closed, extra):
    c = random_curve(seed, degree, dim, degree + 1 + extra)
    opts = {}
    if metric == "curvature":
        opts = {"closed": closed, "dt": 0.07}
    elif metric == "distance":
        opts = {"point": np.random.default_rng(seed).normal(size=dim)}
    check_states_against_full(FairingProblem(c, metric, **opts), seed)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31), degrees=st.sampled_from([(3, 3), (2, 3), (1, 2), (3, 1)]),
       metric=st.sampled_from(SURFACE_METRICS), sizes=st.tuples(st.integers(1, 4),
                                                                st.integers(1, 4)))
def test_patch_running_energy_equals_full_evaluation(seed, degrees, metric, sizes):
    du, dv = degrees
    s = random_patch(seed, du, dv, du + 1 + sizes[0], dv + 1 + sizes[1])
    opts = {}
    if metric in ("curvature", "distance"):
        opts["tessellation"] = 3
    if metric == "distance":
        opts["point"] = np.random.default_rng(seed).normal(size=3) + np.array([2.0, 2.0, 0.0])
    check_states_against_full(FairingProblem(s, metric, **opts), seed)


@pytest.mark.parametrize("name", [*shapes.CURVES])
def test_the_papers_curves_accept_moves_and_stay_exact(name):
    pr = FairingProblem(shapes.curve(name))
    assert check_states_against_full(pr, 3) > 20


@pytest.mark.parametrize("name", ["gauss", "question-mark"])
def test_the_papers_patches_accept_moves_and_stay_exact(name):
    pr = FairingProblem(shapes.surface(name), tessellation=3)
    assert check_states_against_full(pr, 4) > 20


def test_a_long_run_ends_at_the_full_energy():
    # 400 control points, 100 000 proposals: the running sum is resynchronised every 1024
    c = random_curve(0, 3, 2, 400)
    res = kl.fair(c, rng=1, cooling=0.9999, sweeps=1, every=5000)
    assert res.n_evaluations > 50_000
    assert res.energy == pytest.approx(kl.energy(res.shape), rel=1e-9)
    assert res.energy < res.initial_energy
