"""Issue 11: valid data never raise anything but the documented errors; clear refusals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab.cli import main as cli_main
from knotlab.fitting.curve import ALPHA_MAX, check_settings


def _assert_valid_fit(r, t, p, eps=1e-3):
    """A finite rss that is the curve's residual, strictly increasing knots inside the domain,
    every gap (the domain's ends included) at least ``eps`` of the domain ``[min t, max t]``
    (``eps`` acts on the domain mapped to [0, 1])."""
    pts = np.reshape(p, (len(t), -1))
    assert np.isfinite(r.rss) and r.rss >= 0
    resid = float(np.sum((r.curve.evaluate(t) - pts) ** 2))
    total = float(np.sum((pts - pts.mean(axis=0)) ** 2))
    assert abs(r.rss - resid) <= 1e-9 * resid + 1e-12 * total, (r.rss, resid)
    k = r.free_knots
    lo, hi = float(np.min(t)), float(np.max(t))
    assert np.all(np.diff(k) > 0) and (k.size == 0 or (k[0] > lo and k[-1] < hi))
    gaps = np.diff(np.concatenate([[0.0], (k - lo) / (hi - lo), [1.0]]))
    assert gaps.min() >= eps * (1 - 1e-9), (gaps.min(), eps)
    assert np.all(np.isfinite(r.curve.control_points)) and np.all(r.curve.weights > 0)


# --------------------------------------------------------------------------------------------
# item 2: the crashes found by the red team, each a regression
# --------------------------------------------------------------------------------------------
def _issue_case():
    g = np.random.default_rng(894848762)
    x = np.sort(g.uniform(-5, 5, 10))
    y = np.c_[[np.sin(x * (i + 1)) + g.normal(0, .1, 10) for i in range(2)]].T
    return x, y


def test_issue_11_zero_division_case():
    x, y = _issue_case()  # ZeroDivisionError in the LM kernel on main
    r = kl.fit(x, y, n_knots=5, degree=3, rational=False, rng=894848762)
    _assert_valid_fit(r, x, y)


def test_issue_11_zero_division_case_through_the_cli(tmp_path, capsys):
    x, y = _issue_case()
    f = tmp_path / "d.csv"
    np.savetxt(f, np.column_stack([x, y]), delimiter=",", header="t,a,b", comments="")
    assert cli_main(["fit", str(f), "--knots", "5", "--bspline", "--seed", "894848762"]) == 0
    assert "rss" in capsys.readouterr().out


def _small_bspline_case(seed):
    """Small random B-spline problems (5-30 points) like the red team's fuzz."""
    g = np.random.default_rng(seed)
    m, degree = int(g.integers(5, 31)), int(g.integers(1, 6))
    x = np.sort(g.uniform(-5, 5, m))
    if g.random() < 0.3:
        x = np.round(x)  # repeated abscissae
    top = np.unique(x).size - degree - 1
    if top < 0:
        return None
    n, dim = int(g.integers(0, top + 1)), int(g.integers(1, 3))
    y = np.column_stack([np.sin(x * (i + 1)) + g.normal(0, .1, m) for i in range(dim)])
    return x, y, n, degree


# the seeds of _small_bspline_case that raised LinAlgError on main (1.5 % of 1000)
LINALG_SEEDS = [34, 112, 126, 214, 233, 297, 337, 389, 454, 483, 529, 547, 563, 603, 656]


@pytest.mark.parametrize("seed", LINALG_SEEDS)
def test_small_random_bspline_data_that_raised_linalg_errors(seed):
    x, y, n, degree = _small_bspline_case(seed)
    r = kl.fit(x, y, n_knots=n, degree=degree, rational=False, rng=seed)
    _assert_valid_fit(r, x, y)


@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("n_knots", [2, 3, 4, 5])
@pytest.mark.parametrize("rational", [False, True])
def test_clustered_abscissae(degree, n_knots, rational):
    x = 1 - 2.0 ** -np.arange(1, 30)  # LinAlgError "Matrix is singular" on main
    for seed in range(3):
        y = np.random.default_rng(seed).normal(size=x.size)
        r = kl.fit(x, y, n_knots=n_knots, degree=degree, rational=rational, rng=seed)
        _assert_valid_fit(r, x, y)


# --------------------------------------------------------------------------------------------
# low items: refusals with a clear message
# --------------------------------------------------------------------------------------------
X, Y = kl.data.titanium()


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    ({"n_knots": "auto", "max_knots": 2.5}, TypeError, "max_knots must be an integer, got 2.5"),
    ({"alpha": "1e9"}, TypeError, "alpha must be a number, got '1e9'"),
    ({"rational": "no"}, TypeError, "rational must be True or False, got 'no'"),
    ({"rational": 1}, TypeError, "rational must be True or False, got 1"),
    ({"degree": 2.0}, TypeError, "degree must be an integer, got 2.0"),
    ({"n_starts": 0}, ValueError, "n_starts must be >= 1, got 0"),
    ({"max_evaluations": 1.5}, TypeError, "max_evaluations must be an integer"),
    ({"eps": np.nan}, ValueError, "eps must be a number, got nan"),
    ({"alpha": 1e300}, ValueError, r"alpha must lie in \[0, 1e\+100\], got 1e\+300"),
    ({"alpha": np.inf}, ValueError, "alpha must be finite"),
    ({"n_knots": True}, TypeError, "n_knots must be an integer, got True"),
])
def test_settings_are_refused_not_converted(kwargs, exc, match):
    kw = {"n_knots": 3} | kwargs
    with pytest.raises(exc, match=match):
        kl.fit(X, Y, **kw)
    with pytest.raises(exc, match=match):  # the sweep's check is the very same
        check_settings(**kw)
    with pytest.raises(exc, match=match):
        kl.fit_states(X, Y, **kw)


def test_largest_alpha_still_fits():
    r = kl.fit(X, Y, n_knots=5, alpha=ALPHA_MAX, rational=False, rng=0)
    _assert_valid_fit(r, X, Y)


def test_cli_alpha_1e300_is_one_clear_line(tmp_path, capsys):
    f = tmp_path / "ti.csv"
    np.savetxt(f, np.column_stack([X, Y]), delimiter=",", header="t,y", comments="")
    assert cli_main(["fit", str(f), "--knots", "3", "--alpha", "1e300"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "alpha must lie in [0, 1e+100], got 1e+300" in err


def test_schoenberg_whitney_message_quotes_the_callers_knots():
    with pytest.raises(ValueError, match=r"support \[595, 601\] of basis function 1"):
        kl.fixed_knot_fit(X, Y, [600.0, 601.0, 602.0, 603.0])


@pytest.mark.parametrize("scale", [1e154, 1e200])
def test_huge_values_are_refused_clearly(scale):
    # main returned NaN control points and rss NaN
    with pytest.raises(ValueError, match="points are too large for a least-squares fit"):
        kl.fit(X, Y * scale, n_knots=3, rng=0)
    with pytest.raises(ValueError, match="points are too large"):
        kl.fixed_knot_fit(X, Y * scale, [700.0, 900.0])


@pytest.mark.parametrize("rational", [False, True])
def test_large_values_below_the_limit_fit_finitely(rational):
    big = 2.0**465  # ~1e140, squares near 1e280: no overflow anywhere; a power of two, so
    r = kl.fit(X, Y * big, n_knots=4, rational=rational, rng=0)  # the scaling is exact
    _assert_valid_fit(r, X, Y * big)
    ref = kl.fit(X, Y, n_knots=4, rational=rational, rng=0)
    assert r.rss == ref.rss * big**2
    np.testing.assert_array_equal(r.curve.control_points, ref.curve.control_points * big)


def _step_case():
    # the case a random Hypothesis run found (issue 13): step data, 6 knots; main returned
    # two knots 0.88 eps apart (the knot search's penalty is soft: an end closer than eps was
    # admitted as the fit)
    g = np.random.default_rng(56)
    for m in (20, 30, 40):
        x = np.sort(g.uniform(-1, 1, m))
        u = (x - x.min()) / np.ptp(x)
        y = (u > 0.5).astype(float) + g.normal(0, 0.01, m)
    return x, y


@pytest.mark.parametrize("rational", [False, True])
def test_knots_closer_than_eps_are_never_the_fit(rational):
    x, y = _step_case()
    r = kl.fit(x, y, n_knots=6, degree=3, rational=rational, rng=56)
    _assert_valid_fit(r, x, y)
    # every count of the scan too, and a larger eps is kept as well
    r = kl.fit(x, y, n_knots=6, degree=2, rational=rational, rng=56, eps=0.02)
    _assert_valid_fit(r, x, y, eps=0.02)


def test_start_knots_closer_than_eps_are_refused():
    x, y = _step_case()
    with pytest.raises(ValueError, match=r"knots0 must be at least eps=0\.01 of the domain"):
        kl.fit(x, y, n_knots=2, knots0=[0.0, 0.005], eps=0.01, rng=0)
    with pytest.raises(ValueError, match=r"n_knots=10 knots cannot be eps=0\.1 of the domain"):
        kl.fit(x, y, n_knots=10, eps=0.1, rng=0)


# --------------------------------------------------------------------------------------------
# the fuzz the issue asks for
# --------------------------------------------------------------------------------------------
N_FUZZ = 400


@st.composite
def fit_problems(draw):
    m = draw(st.integers(2, 60))
    seed = draw(st.integers(0, 2**32 - 1))
    g = np.random.default_rng(seed)
    layout = draw(st.sampled_from(["uniform", "clustered", "duplicates"]))
    if layout == "uniform":
        x = np.sort(g.uniform(-1, 1, m))
    elif layout == "clustered":
        x = 1 - 2.0 ** -np.arange(1, m + 1) + g.uniform(0, 1e-3) * np.arange(m) / m ** 2
    else:
        x = np.sort(g.integers(0, max(2, m // 2), m).astype(float))
    if np.ptp(x) == 0:
        x[-1] += 1.0
    x = x * draw(st.sampled_from([1.0, 1e-6, 1e6]))
    degree = draw(st.integers(1, 5))
    rational = draw(st.booleans())
    top = np.unique(x).size - degree - 1
    n_knots = draw(st.integers(0, max(top, 0)))
    dim = draw(st.integers(1, 2))
    shape = draw(st.sampled_from(["smooth", "noise", "step"]))
    u = (x - x.min()) / np.ptp(x)
    cols = []
    for i in range(dim):
        if shape == "smooth":
            cols.append(np.sin((3 + i) * u) + g.normal(0, 0.01, m))
        elif shape == "noise":
            cols.append(g.normal(size=m))
        else:
            cols.append((u > 0.5).astype(float) + g.normal(0, 0.01, m))
    y = np.column_stack(cols) * draw(st.sampled_from([1.0, 1e-6, 1e6]))
    return x, y, n_knots, degree, rational, seed, top


@settings(max_examples=N_FUZZ, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(problem=fit_problems())
def test_random_valid_data_give_a_valid_fit(problem):
    x, y, n_knots, degree, rational, seed, top = problem
    if top < 0:  # too few distinct parameters even for no knots: the documented refusal
        with pytest.raises(ValueError, match="too few distinct parameters"):
            kl.fit(x, y, n_knots=n_knots, degree=degree, rational=rational, rng=seed)
        return
    r = kl.fit(x, y, n_knots=n_knots, degree=degree, rational=rational, rng=seed)
    _assert_valid_fit(r, x, y)
    assert r.n_knots == n_knots and r.curve.degree == degree
