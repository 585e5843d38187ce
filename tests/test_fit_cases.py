"""The free-knot benchmark set (bench/fit_cases): data load, and the best-known table holds.

The recorded best-known knots must still give the recorded rss with ``kl.fixed_knot_fit``: a
change of the data, of the fixed-knot solve or of the table shows here, not as a silently
moved target of the free-knot search.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.interpolate import make_lsq_spline

import knotlab as kl
from bench import fit_cases as fc

NAMES = [c.name for c in fc.CASES]


def test_the_set_covers_the_issue():
    # issue 13: >= 8 cases, degrees 1-4, up to 20 knots, repeated abscissae, NURBS cases,
    # and the four cases of its table plus the NURBS titanium case with 5 knots
    assert len(fc.CASES) >= 8
    assert len(set(NAMES)) == len(NAMES)
    assert {c.degree for c in fc.CASES} == {1, 2, 3, 4}
    assert max(c.n_knots for c in fc.CASES) <= 20
    assert sum(c.rational for c in fc.CASES) >= 2
    repeated = [c.name for c in fc.CASES if np.unique(c.load()[0]).size < c.load()[0].size]
    assert "mcycle_d3_k12" in repeated
    for name, d, n, r in [("titanium_d4_k13", 4, 13, False), ("titanium_d4_k11", 4, 11, False),
                          ("mcycle_d3_k12", 3, 12, False), ("humps65_d2_k19", 2, 19, False),
                          ("titanium_nurbs_d3_k5", 3, 5, True)]:
        c = fc.case(name)
        assert (c.degree, c.n_knots, c.rational) == (d, n, r)
    with pytest.raises(KeyError, match="no case 'nope'"):
        fc.case("nope")


@pytest.mark.parametrize("name", NAMES)
def test_case_loads(name):
    c = fc.case(name)
    t, y = c.load()
    assert t.ndim == 1 and y.shape[0] == t.shape[0] and y.ndim in (1, 2)
    assert np.isfinite(t).all() and np.isfinite(y).all()
    assert np.all(np.diff(t) >= 0)
    # enough distinct abscissae for the basis (Schoenberg-Whitney's count)
    assert np.unique(t).size >= c.n_knots + c.degree + 1


def test_real_data_as_published():
    t, y = fc.case("mcycle_d3_k12").load()
    assert t.shape == (133,) and np.unique(t).size == 94
    assert (t[0], y[0], t[-1], y[-1]) == (2.4, 0.0, 57.6, 10.7)
    e, _ = fc.case("ethanol_nurbs_d2_k4").load()
    assert e.shape == (88,) and np.unique(e).size == 83
    t, p = fc.case("wform_nurbs_d3_k4").load()
    assert p.shape == (75, 2)


@pytest.mark.parametrize("csv", sorted(fc.GENERATED))
def test_generated_data_match_their_recipe(csv):
    t, p = kl.data.read_csv(fc.DATA / csv)
    tt, yy = fc.GENERATED[csv]()
    np.testing.assert_allclose(t, tt, rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(p[:, 0], yy, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("name", NAMES)
def test_best_known_reproduces(name):
    c = fc.case(name)
    best = c.best_known()
    assert best is not None, f"no record {c.record_path.name}: run bench/find_best_known.py"
    rec = best.record
    t, y = c.load()
    assert (rec["case"], rec["degree"], rec["n_knots"], rec["rational"], rec["m"]) == (
        c.name, c.degree, c.n_knots, c.rational, t.size)
    kn = best.interior_knots
    assert kn.shape == (c.n_knots,)
    assert np.all(np.diff(kn) > 0) and t.min() < kn[0] and kn[-1] < t.max()
    # within kl.fit's default feasible set: gaps (ends included) >= eps of the domain
    assert fc.feasible(t, kn)
    curve = kl.fixed_knot_fit(t, y, kn, degree=c.degree, rational=c.rational)
    pts = y[:, None] if y.ndim == 1 else y
    rss = float(np.sum((curve.evaluate(t) - pts) ** 2))
    assert rss == pytest.approx(best.rss, rel=1e-9)
    if not c.rational:  # and it is the least-squares rss on these knots (SciPy agrees)
        full = np.r_[[t[0]] * (c.degree + 1), kn, [t[-1]] * (c.degree + 1)]
        spl = make_lsq_spline(t, y, full, c.degree)
        assert float(np.sum((spl(t) - y) ** 2)) == pytest.approx(best.rss, rel=1e-9)
    # the record is consistent: nothing it lists did better than its best
    assert best.rss <= min(r["rss"] for r in rec["top"])
    assert best.command.startswith(".venv/bin/python bench/find_best_known.py")
    d = rec["default"]
    assert len(d["rss"]) == 5 and d["median"] == pytest.approx(np.median(d["rss"]))


#: the default call (rng=0) against the best known, as reached by the search of issue 13
#: (bench/bench_fit.py --cases prints the medians over rng=0..4): at most these, +1 %. The
#: issue's goal is 1.05 for every case; a better search lowers these, a regression fails here.
#: Every fit keeps its knots 1e-3 of the domain apart, as the records do (before issue 13's
#: fix titanium degree 4 with 11 knots reached 1.104 at rng=0 with knots 0.91e-3 apart; the
#: bounds are those of the default budget WORK=4e5, with the seed searched before the
#: equidistant scout: titanium degree 4 with 11 knots 1.3305 -> 1.0457). Doppler's record was
#: lowered to the best of kl.fit(n_starts=300) (the default call had beaten the old one), and
#: titanium degree 4 with 13 knots to the default call's at rng=4 (1.0845 -> 1.0910 at rng=0).
DEFAULT_BOUND = {
    "titanium_d3_k5": 1.0001,
    "titanium_d4_k11": 1.0457,
    "titanium_d4_k13": 1.0910,
    "titanium_nurbs_d3_k5": 1.2020,
    "mcycle_d3_k12": 1.2230,
    "humps65_d2_k19": 1.0022,
    "heavisine128_d1_k10": 1.0414,
    "doppler256_d3_k20": 1.0772,
    "wform_nurbs_d3_k4": 1.0736,
    "ethanol_nurbs_d2_k4": 1.0819,
}


@pytest.mark.parametrize("name", NAMES)
def test_default_call_within_its_bound(name):
    c = fc.case(name)
    t, y = c.load()
    res = kl.fit(t, y, n_knots=c.n_knots, degree=c.degree, rational=c.rational, rng=0)
    assert res.rss <= 1.01 * DEFAULT_BOUND[name] * c.best_known().rss
    assert res.n_knots == c.n_knots
