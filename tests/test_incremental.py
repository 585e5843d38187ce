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
from numba import njit

import knotlab as kl
from knotlab import shapes
from knotlab.fairing._kernels import full_energy
from knotlab.fairing._metric import delta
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


@njit
def _delta(M, j, v):
    return delta(M, j, v)


def _block(arr, d, lo, hi, drop_last):
    """Lines ``lo..hi`` of ``arr`` along direction ``d`` (without the unused last line across)."""
    blk = arr[lo:hi + 1] if d == 0 else arr[:, lo:hi + 1]
    if drop_last:
        blk = blk[:, :-1] if d == 0 else blk[:-1]
    return blk


@pytest.mark.parametrize("degrees", [(3, 3), (2, 3), (3, 1)])
def test_a_patch_move_recomputes_exactly_the_strip_of_its_spans(degrees):
    """Moving t_K changes the spans K - p .. K + p - 1: the move recomputes the grid lines
    strictly inside (t_{K-p}, t_{K+p}) (each of which changes, and no other line does but the
    two at the ends, by rounding), the facets and angles beside them, and gives the very numbers
    of a full evaluation, along u and along v (a v-move's strip is a block of columns)."""
    du, dv = degrees
    s = random_patch(7, du, dv, du + 6, dv + 5)
    pr = FairingProblem(s, tessellation=4)
    nfu = s.interior_knots[0].shape[0]
    rng = np.random.default_rng(0)
    for j in range(pr.x0.shape[0]):
        d, p = (0, du) if j < nfu else (1, dv)
        M = pr.record(pr.x0)
        e0 = full_energy(M)
        knots = (M.knots_u if d == 0 else M.knots_v).copy()
        grid = M.grid_u if d == 0 else M.grid_v
        v = pr.x0[j] + 0.3 * (rng.random() - 0.5) * pr.spans[j]
        x1 = pr.x0.copy()
        x1[j] = v
        M1 = pr.record(x1)
        e1 = full_energy(M1)
        k = p + 1 + (j if d == 0 else j - nfu)
        inside = np.flatnonzero((grid > knots[k - p]) & (grid < knots[k + p]))
        de = _delta(M, j, v)
        p0, p1 = M.pending[1], M.pending[2]
        assert M.pending[0] == d
        assert (p0, p1) == (inside[0], inside[-1]), j  # the lines recomputed: exactly these
        moved = np.abs(M1.points - M.points).max(axis=(1, 2) if d == 0 else (0, 2)) > 0.0
        ends = np.flatnonzero((grid == knots[k - p]) | (grid == knots[k + p]))
        assert moved[p0:p1 + 1].all(), j  # each recomputed line changes ...
        moved[p0:p1 + 1] = False
        moved[ends] = False
        assert not moved.any(), j  # ... and no other one
        sl = (slice(p0, p1 + 1), slice(None)) if d == 0 else (slice(None), slice(p0, p1 + 1))
        assert np.array_equal(M.new_points[sl], M1.points[sl])
        f0, f1, t0, t1 = M.pending[3:7]
        fa = M.normals.shape[d]
        assert (f0, f1) == (max(p0 - 1, 0), min(p1, fa - 1))
        assert (t0, t1) == (max(p0 - 2, 0), min(p1, fa - 2))
        # bit for bit where every point read is recomputed (the lines at the ends moved by
        # rounding are kept as they were): facets p0..p1 - 1, angles between those
        for new, ref, lo, hi, drop in (
                (M.new_normals, M1.normals, p0, p1 - 1, False),
                (M.new_turn_u if d == 0 else M.new_turn_v, M1.turn_u if d == 0 else M1.turn_v,
                 p0, p1 - 2, False),
                (M.new_turn_v if d == 0 else M.new_turn_u, M1.turn_v if d == 0 else M1.turn_u,
                 p0, p1 - 1, True)):
            assert np.array_equal(_block(new, d, lo, hi, drop), _block(ref, d, lo, hi, drop)), j
        for new, ref, lo, hi, drop in (
                (M.new_normals, M1.normals, f0, f1, False),
                (M.new_turn_u if d == 0 else M.new_turn_v, M1.turn_u if d == 0 else M1.turn_v,
                 t0, t1, False),
                (M.new_turn_v if d == 0 else M.new_turn_u, M1.turn_v if d == 0 else M1.turn_u,
                 f0, f1, True)):
            np.testing.assert_allclose(_block(new, d, lo, hi, drop),
                                       _block(ref, d, lo, hi, drop),
                                       rtol=1e-12, atol=1e-12)
        assert de == pytest.approx(e1 - e0, rel=1e-9, abs=1e-9)
