"""The fit as a run: ``fit`` is ``fit_states`` exhausted, for every option; bounded chunks."""

from __future__ import annotations

import numpy as np
import pytest

import knotlab as kl
from knotlab.fitting import _core as C
from knotlab.fitting import curve as fc


def _smooth(m, seed=0, dim=1):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 1, m))
    y = np.column_stack([np.sin((8 + 3 * i) * t) * np.exp(-2 * t) + 5 * np.maximum(t - 0.6, 0) ** 2
                         + rng.normal(0, 0.05, m) for i in range(dim)])
    return t, y


def _data(name):
    if name == "titanium":
        return kl.data.titanium()
    if name == "w_form":
        return kl.data.w_form(rng=1)
    return _smooth(12000, dim=1 if name == "large" else 2)  # above the 10 000-point threshold


def assert_same_result(a: kl.FitResult, b: kl.FitResult) -> None:
    """Every field but the wall time, bit for bit."""
    assert (a.rss, a.n_evaluations, a.aic, a.bic, a.n_knots) == \
        (b.rss, b.n_evaluations, b.aic, b.bic, b.n_knots)
    for attr in ("control_points", "weights", "knots"):
        np.testing.assert_array_equal(getattr(a.curve, attr), getattr(b.curve, attr))
    np.testing.assert_array_equal(a.params, b.params)
    assert a.trace.keys() == b.trace.keys()
    for key, value in a.trace.items():
        if key == "free_knots":
            assert len(value) == len(b.trace[key])
            for u, v in zip(value, b.trace[key], strict=True):
                np.testing.assert_array_equal(u, v)
        else:
            np.testing.assert_array_equal(value, b.trace[key])
    assert (a.criterion is None) == (b.criterion is None)
    if a.criterion is not None:
        assert a.criterion.keys() == b.criterion.keys()
        for key, value in a.criterion.items():
            np.testing.assert_array_equal(value, b.criterion[key])


GRID = [
    ("titanium", {"n_knots": 5, "rational": False, "rng": 0}),
    ("titanium", {"n_knots": 5, "rng": 0}),
    ("titanium", {"n_knots": "auto", "rng": 3, "rational": False}),  # issue 10's case
    ("titanium", {"n_knots": "auto", "rng": 3, "max_knots": 6}),
    ("titanium", {"n_knots": "auto", "rng": 1, "rational": False, "criterion": "gcv",
                  "max_knots": 4, "n_starts": 2}),
    ("titanium", {"n_knots": 5, "strategy": "equidistant", "rational": False}),
    ("w_form", {"n_knots": 4, "strategy": "equidistant", "rng": 0}),
    ("w_form", {"n_knots": 3, "rng": 2, "knots0": [0.2, 0.5, 0.7]}),
    ("w_form", {"n_knots": 3, "rng": 2, "rational": False, "knots0": [0.2, 0.5, 0.7],
                "n_starts": 4}),
    ("w_form", {"n_knots": 4, "rng": 5, "max_evaluations": 150}),
    ("w_form", {"n_knots": 0, "rng": 0}),
    ("large", {"n_knots": 4, "rational": False, "rng": 0}),
    ("large2d", {"n_knots": 3, "rng": 0}),
]


@pytest.mark.parametrize(("name", "options"), GRID, ids=[f"{n}-{i}" for i, (n, _) in
                                                       enumerate(GRID)])
def test_fit_is_the_last_result_of_fit_states(name, options):
    t, p = _data(name)
    run = kl.fit_states(t, p, **options)
    assert isinstance(run, fc.FitRun) and iter(run) is run
    states = list(run)
    streamed = run.result()
    direct = kl.fit(t, p, **options)
    assert_same_result(direct, streamed)
    # and the last state is the fit
    last = states[-1]
    assert last.rss == direct.rss and last.n_knots == direct.n_knots
    np.testing.assert_array_equal(last.curve.control_points, direct.curve.control_points)
    np.testing.assert_array_equal(last.free_knots, direct.free_knots)
    assert len(states) == len(direct.trace["rss"])
    # the rss is the curve's, on all the points
    pts = np.reshape(p, (len(t), -1))
    assert direct.rss == pytest.approx(np.sum((direct.curve.evaluate(t) - pts) ** 2), rel=1e-9)


def _separated(state, x, eps=1e-3):
    th = (state.free_knots - x.min()) / np.ptp(x)
    return np.diff(np.concatenate([[0.0], th, [1.0]])).min() >= eps * (1 - 1e-9)


def test_issue_10_auto_titanium_stream_ends_at_the_fit():
    x, y = kl.data.titanium()
    for rational in (False, True):
        run = kl.fit_states(x, y, n_knots="auto", rng=3, rational=rational, max_knots=8)
        states = list(run)
        res = kl.fit(x, y, n_knots="auto", rng=3, rational=rational, max_knots=8)
        # the best state of the count with knots at least eps = 1e-3 of the domain apart
        # (the search's iterates may come closer: the penalty is soft; they are no fit)
        assert states[-1].rss == res.rss == min(
            s.rss for s in states if s.n_knots == res.n_knots and _separated(s, x))
        # every count of the selection scan was streamed, in order, then the fit of the
        # count picked (coarse to fine: the counts up to it, in order)
        counts = [s.n_knots for s in states[:-1]]
        cut = next(i for i in range(1, len(counts)) if counts[i] < counts[i - 1])
        assert counts[:cut] == sorted(counts[:cut]) and counts[cut:] == sorted(counts[cut:])
        assert list(np.unique(counts[:cut])) == list(res.criterion["n_knots"])
        assert list(np.unique(counts[cut:])) == list(range(res.n_knots + 1))


def test_result_of_a_partly_consumed_run_is_its_best_state():
    x, y = kl.data.titanium()
    run = kl.fit_states(x, y, n_knots=5, rational=False, rng=0)
    with pytest.raises(ValueError, match="no state yet"):
        run.result()
    seen = [next(run) for _ in range(40)]
    r = run.result()
    best = min(seen, key=lambda s: s.rss)
    assert r.rss == best.rss and r.n_evaluations == seen[-1].n_evaluations
    assert len(r.trace["rss"]) == 40
    assert r.rss == pytest.approx(np.sum((r.curve.evaluate(x)[:, 0] - y) ** 2), rel=1e-9)
    # consuming the rest gives exactly the fit
    for _ in run:
        pass
    assert_same_result(run.result(), kl.fit(x, y, n_knots=5, rational=False, rng=0))


def test_checks_happen_when_the_run_is_made():
    x, y = kl.data.titanium()
    with pytest.raises(TypeError, match="alpha must be a number"):
        kl.fit_states(x, y, n_knots=3, alpha="1e9")
    with pytest.raises(ValueError, match="too few distinct parameters"):
        kl.fit_states(x, y, n_knots=60)
    with pytest.raises(ValueError, match="knots0 needs an integer n_knots"):
        kl.fit_states(x, y, n_knots="auto", knots0=[700.0])


@pytest.mark.parametrize(("name", "options"), [
    ("w_form", {"n_knots": 3, "rng": 4}),  # NURBS: the polish and the joint refinement too
    ("large", {"n_knots": 3, "rational": False, "rng": 1}),
])
def test_chunks_never_change_the_computation(monkeypatch, name, options):
    t, p = _data(name)
    default = kl.fit(t, p, **options)
    monkeypatch.setattr(C, "CHUNK_WORK", 2000)
    run = kl.fit_states(t, p, **options)
    states = list(run)
    chunked = run.result()
    assert chunked.rss == default.rss and chunked.n_evaluations == default.n_evaluations
    np.testing.assert_array_equal(chunked.curve.control_points, default.curve.control_points)
    np.testing.assert_array_equal(chunked.curve.knots, default.curve.knots)
    # the iterates are the same; the small chunks only add progress states between them
    fresh = np.r_[True, np.diff(chunked.trace["iteration"]) > 0]
    fresh_default = np.r_[True, np.diff(default.trace["iteration"]) > 0]
    np.testing.assert_array_equal(chunked.trace["rss"][fresh], default.trace["rss"][fresh_default])
    assert len(states) > len(default.trace["rss"])


def test_states_come_after_bounded_work_on_large_data():
    # issue 11 item 5: the next state comes after at most CHUNK_WORK work units (about 0.02 s)
    # plus one uninterruptible step (a cost evaluation, one Jacobian column, a joint normal
    # matrix) and a few fixed-knot solves, whatever the data size
    t, p = _smooth(100_000, seed=3)
    n_knots, degree = 10, 3
    for rational in (False, True):
        run = kl.fit_states(t, p, n_knots=n_knots, rational=rational, rng=0, n_starts=1)
        work = [s.work for s in run]
        w = C.weights(degree, 1, n_knots, rational, n_free=n_knots)
        bound = C.CHUNK_WORK + (max(w) + 3 * w.solve) * t.size
        gaps = np.diff(np.r_[0, work])
        assert gaps.max() <= bound, (rational, gaps.max(), bound)
        assert work[-1] > 2 * C.CHUNK_WORK  # the bound is not trivially met
