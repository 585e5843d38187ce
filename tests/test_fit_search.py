"""The global free-knot search (issue 13): more effort is never worse, rss(n + 1) <= rss(n) for
the default call, ``n_knots="auto"`` picks one count whatever the seed, NURBS on the true
residual."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

import knotlab as kl
from bench import fit_cases as fc
from knotlab.fitting import _run as R
from knotlab.fitting import _search as S
from knotlab.fitting import curve as CV

X, Y = kl.data.titanium()


def _true_rss(res, t, y):
    pts = y[:, None] if y.ndim == 1 else y
    return float(np.sum((res.curve.evaluate(t) - pts) ** 2))


def _search_states(res, n_knots):
    """rss of the states of the count ``n_knots``, without the closing copy of the fit."""
    sel = np.flatnonzero(res.trace["n_knots"] == n_knots)
    return res.trace["rss"][sel[:-1]]


# titanium cases where the starts beyond the first ones find a better fit
EFFORT = [(False, 12, 3), (True, 3, 3)]


@pytest.mark.parametrize(("rational", "n_knots", "degree"), EFFORT)
def test_more_starts_never_worse_and_the_smaller_search_is_a_prefix(rational, n_knots, degree):
    kw = dict(n_knots=n_knots, degree=degree, rational=rational, rng=7)
    runs = [kl.fit(X, Y, n_starts=n, **kw) for n in (1, 3, 10, 30)]
    rss = [r.rss for r in runs]
    assert all(b <= a for a, b in itertools.pairwise(rss)), rss
    assert rss[-1] < rss[0]  # the starts do something
    for small, big in itertools.pairwise(runs):
        a, b = _search_states(small, n_knots), _search_states(big, n_knots)
        assert a.size < b.size
        np.testing.assert_array_equal(a, b[: a.size])


@pytest.mark.parametrize(("rational", "n_knots", "degree"), EFFORT)
def test_more_evaluations_never_worse(rational, n_knots, degree):
    kw = dict(n_knots=n_knots, degree=degree, rational=rational, rng=7, n_starts=30)
    runs = [kl.fit(X, Y, max_evaluations=n, **kw) for n in (20, 200, 2000, 20000, 200000)]
    rss = [r.rss for r in runs]
    assert all(b <= a for a, b in itertools.pairwise(rss)), rss
    assert rss[-1] < rss[0]
    for small, big in itertools.pairwise(runs):
        a, b = _search_states(small, n_knots), _search_states(big, n_knots)
        np.testing.assert_array_equal(a, b[: a.size])


@pytest.mark.parametrize("rational", [False, True])
def test_rss_never_increases_with_the_count(rational):
    top = 9 if not rational else 7
    res = [kl.fit(X, Y, n_knots=n, degree=3, rational=rational, rng=1) for n in range(top)]
    rss = [r.rss for r in res]
    assert all(b <= a * (1 + 1e-12) for a, b in itertools.pairwise(rss)), rss
    # the count n fit is the same computation inside the count n + 1 fit
    big = res[-1]
    crit_free = [float(big.trace["best_rss"][big.trace["n_knots"] == n][-1])
                 for n in range(top - 1)]
    np.testing.assert_allclose(crit_free, rss[:-1], rtol=1e-12)


def test_auto_picks_the_same_count_for_every_seed():
    # issue 13: the whole default scan, with each case's degree and kind: titanium NURBS (the
    # default; 3, 3, 4, 3, 4 by seed when the scan searched each count with random starts),
    # cubic and degree 4 B-splines (7, 14, 7, 11, 7 and 7, 7, 7, 14, 7 with a look-ahead of
    # 4 counts), HeaviSine (8 or 10 with a look-ahead of 1), the W-form, mcycle, ethanol,
    # Doppler (14, 14, 14, 11, 11 with random starts): the scan draws nothing at random, so
    # its criterion is the same for every seed, bit for bit
    runs = [(X, Y, 3, True), (X, Y, 3, False), (X, Y, 4, False)]
    for name in ("heavisine128_d1_k10", "wform_nurbs_d3_k4", "mcycle_d3_k12",
                 "ethanol_nurbs_d2_k4", "doppler256_d3_k20"):
        c = fc.case(name)
        runs.append((*c.load(), c.degree, c.rational))
    for t, y, degree, rational in runs:
        res = [kl.fit(t, y, n_knots="auto", degree=degree, rational=rational, rng=s)
               for s in range(5)]
        assert len({r.n_knots for r in res}) == 1, (degree, rational)
        for r in res[1:]:
            for key in ("n_knots", "rss", "bic"):
                assert np.array_equal(r.criterion[key], res[0].criterion[key])
        # the fit is the default fit with that count, or the scan's if that is better
        scan_rss = res[0].criterion["rss"][list(res[0].criterion["n_knots"]).index(
            res[0].n_knots)]
        for s, r in enumerate(res):
            fixed = kl.fit(t, y, n_knots=r.n_knots, degree=degree, rational=rational, rng=s)
            assert r.rss == min(fixed.rss, scan_rss)


def test_auto_is_forward_selection_on_the_criterion():
    res = kl.fit(X, Y, n_knots="auto", rational=False, rng=0)
    crit = res.criterion
    n, bic = list(crit["n_knots"]), crit["bic"]
    assert n == list(range(len(n)))
    chosen = 0  # each count taken over the one before it only if lower by more than 2
    for i in range(1, len(n)):
        if bic[i] < bic[chosen] - R.AUTO_GAIN:
            chosen = i
    assert res.n_knots == n[chosen]
    # the scan stopped after AUTO_PATIENCE (2) counts in a row that were not taken
    assert len(n) - 1 - chosen == CV.AUTO_PATIENCE == 2
    # the fit is the default fit with that count (here better than the scan's own fit)
    fixed = kl.fit(X, Y, n_knots=res.n_knots, rational=False, rng=0)
    assert res.rss == fixed.rss < crit["rss"][chosen] and res.curve == fixed.curve
    # a count lower by less than the gain was not taken: the choice is not the least BIC
    assert R.pick([_C(0.0), _C(-1.5)], "bic").value == 0.0
    assert R.pick([_C(0.0), _C(-2.5), _C(-4.0)], "bic").value == -2.5
    assert R.pick([_C(1.0), _C(0.97), _C(0.96)], "gcv").value == 0.97


class _C:
    def __init__(self, value):
        self.value = value


def test_nurbs_titanium_5_knots_on_the_true_residual():
    # issue 13: the default NURBS fit with 5 knots reaches <= 1.05 x 0.0011036 (median of 5
    # seeds); its rss is the true residual of its curve, and more starts never make it worse
    res = [kl.fit(X, Y, n_knots=5, rng=s) for s in range(5)]
    for r in res:
        assert r.rss == pytest.approx(_true_rss(r, X, Y), rel=1e-9)
    assert np.median([r.rss for r in res]) <= 1.05 * 0.0011036
    more = kl.fit(X, Y, n_knots=5, rng=0, n_starts=40)
    assert more.rss <= res[0].rss


def test_a_start_without_a_step_does_not_end_the_search(monkeypatch):
    # a local run that takes no step (a start whose cost is not finite) used to end the whole
    # search as if the budget were spent; the search goes on with the next start
    local = S._local

    def no_step_at_start_3(s, prob, start, *args, **kw):
        if s.n_knots == 3 and start == 3:
            return None
        return (yield from local(s, prob, start, *args, **kw))

    monkeypatch.setattr(S, "_local", no_step_at_start_3)
    res = kl.fit(X, Y, n_knots=3, degree=3, rational=False, n_starts=8, rng=0)
    starts = set(res.trace["start"][res.trace["n_knots"] == 3].tolist())
    assert 3 not in starts - {0}  # start 3 recorded nothing ...
    # ... and the starts after it ran: 0 the start knots, 1 the seed, then 7 (n_starts - 1)
    assert max(starts) == 8


def test_the_seed_is_searched_before_the_equidistant_scout_and_fitted_whatever_the_budget():
    # the equidistant knots' scout comes after the seed (the fit with a knot fewer, plus one):
    # searched first it had no best cost to compare with and always ran to convergence
    res = kl.fit(X, Y, n_knots=6, degree=3, rational=False, rng=0, n_starts=4)
    starts = res.trace["start"][res.trace["n_knots"] == 6][:-1]
    assert list(starts[:2]) == [0, 1]  # the fixed-knot fits: the equidistant knots, the seed
    blocks = [int(a) for a, _ in itertools.groupby(starts[2:])]
    assert blocks[:3] == [1, 0, 2], blocks  # then LM from the seed, the scout, the next start
    assert len(blocks) == len(set(blocks))  # each start's records in one block
    # both fixed-knot fits come before any LM step: with a budget of one solve the fit is as
    # good as the better of them (the fit with 5 knots, and the equidistant knots)
    cut = kl.fit(X, Y, n_knots=6, degree=3, rational=False, rng=0, max_evaluations=1)
    five = kl.fit(X, Y, n_knots=5, degree=3, rational=False, rng=0)
    equi = kl.fixed_knot_fit(X, Y, np.linspace(X.min(), X.max(), 8)[1:-1], rational=False)
    assert cut.rss <= five.rss * (1 + 1e-12)
    assert cut.rss <= float(np.sum((equi.evaluate(X)[:, 0] - Y) ** 2)) * (1 + 1e-12)
