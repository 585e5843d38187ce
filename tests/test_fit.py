"""Free-knot NURBS/B-spline approximation: fixed-knot solves, the knot search, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import generate_knots, make_lsq_spline

import knotlab as kl
from knotlab.fitting import _core as C
from knotlab.fitting import _kernels as FK
from knotlab.fitting import _lm as L
from knotlab.fitting.params import parametrize

FAST = settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _nurbs(rng, interior, dim=2, degree=3):
    kn = np.r_[[0.0] * (degree + 1), interior, [1.0] * (degree + 1)]
    n = kn.size - degree - 1
    return kl.NurbsCurve(rng.normal(size=(n, dim)), rng.uniform(0.5, 2.0, n), kn, degree)


# --------------------------------------------------------------------------------------------
# fixed knots
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("degree", [1, 2, 3, 4])
def test_fixed_bspline_matches_scipy_lsq(degree):
    rng = np.random.default_rng(degree)
    t = np.sort(rng.uniform(0, 10, 120))
    y = np.column_stack([np.sin(t), np.cos(0.5 * t)]) + rng.normal(0, 0.05, (120, 2))
    interior = np.array([1.5, 3.0, 4.2, 6.0, 8.1])
    c = kl.fixed_knot_fit(t, y, interior, degree=degree, rational=False)
    kn = np.r_[[t[0]] * (degree + 1), interior, [t[-1]] * (degree + 1)]
    ref = make_lsq_spline(t, y, kn, degree)
    np.testing.assert_allclose(c.control_points, ref.c, atol=1e-10)
    np.testing.assert_array_equal(c.weights, 1.0)
    np.testing.assert_allclose(c.knots, kn, atol=1e-12)


def test_fixed_full_knot_vector_accepted():
    rng = np.random.default_rng(1)
    t = np.linspace(0.1, 0.9, 60)
    y = np.sin(6 * t) + rng.normal(0, 0.01, 60)
    kn = [0, 0, 0, 0, 0.3, 0.6, 1, 1, 1, 1]
    c = kl.fixed_knot_fit(t, y, kn, rational=False)
    ref = make_lsq_spline(t, y, kn, 3)
    np.testing.assert_allclose(c.control_points[:, 0], ref.c, atol=1e-10)


@pytest.mark.parametrize("dim", [1, 2, 3])
def test_fixed_nurbs_reproduces_nurbs_data(dim):
    rng = np.random.default_rng(10 + dim)
    c = _nurbs(rng, [0.15, 0.4, 0.55, 0.8], dim=dim)
    t = np.linspace(0, 1, 150)
    pts = c.evaluate(t)
    f = kl.fixed_knot_fit(t, pts, c.knots)
    np.testing.assert_allclose(f.evaluate(t), pts, atol=1e-12)
    np.testing.assert_allclose(f.weights / f.weights[0], c.weights / c.weights[0], rtol=1e-10)
    assert np.all(f.weights > 0)


def test_fixed_nurbs_keeps_the_better_of_both_polishes():
    """On titanium's best 3-knot knots Elsässer's solution is the better start, but its polish
    ends in a local minimum of the weights (rss 0.028); the B-spline fit's polish reaches
    0.0012. The fixed-knot fit polishes both and keeps the better."""
    t, y = kl.data.titanium()
    knots = [865.7, 895.8, 923.9]
    rss = {r: float(np.sum((kl.fixed_knot_fit(t, y, knots, rational=r).evaluate(t).ravel()
                            - y) ** 2)) for r in (True, False)}
    assert rss[True] < 0.0013 < 0.02 < rss[False]


@FAST
@given(seed=st.integers(0, 10**6), n_int=st.integers(1, 6))
def test_nurbs_never_worse_than_bspline_on_same_knots(seed, n_int):
    rng = np.random.default_rng(seed)
    m = 40 + 10 * n_int
    t = np.sort(rng.uniform(0, 1, m))
    pts = np.column_stack([np.cos(3 * t), np.sin(5 * t) * t]) + rng.normal(0, 0.05, (m, 2))
    interior = np.sort(rng.uniform(0.1, 0.9, n_int))
    interior = np.maximum.accumulate(interior + np.arange(n_int) * 1e-3)
    cb = kl.fixed_knot_fit(t, pts, interior, rational=False)
    cn = kl.fixed_knot_fit(t, pts, interior, rational=True)
    rb = np.sum((cb.evaluate(t) - pts) ** 2)
    rn = np.sum((cn.evaluate(t) - pts) ** 2)
    assert rn <= rb * (1 + 1e-12)
    assert np.all(cn.weights > 0)


def test_elsasser_weights_positive_and_lambda_raised():
    # data far from the origin make Elsässer's solve need a larger lambda; weights stay > 0
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 80)
    pts = np.column_stack([t, np.abs(np.sin(9 * t))]) + rng.normal(0, 0.2, (80, 2))
    d = C.Data(*C.check_data(t, pts))
    kn = d.full_knots(np.linspace(0, 1, 12)[1:-1], 3)
    y, _, _, _ = C.solve_fixed(d, kn, 3, True, lam0=1e-12)
    w = y.reshape(-1, 3)[:, -1]
    assert np.all(w > C.WTOL * w.max())


# --------------------------------------------------------------------------------------------
# the knot search
# --------------------------------------------------------------------------------------------
def test_titanium_default_call():
    x, y = kl.data.titanium()
    r = kl.fit(x, y, n_knots=5, rational=False, rng=0)
    assert r.rss <= 0.00773
    np.testing.assert_allclose(r.free_knots, [835.5, 876.5, 898.2, 916.3, 974.0], atol=0.3)
    # the fit is the least-squares spline on its knots (variable projection is exact)
    ref = make_lsq_spline(x, y, r.curve.knots, 3)
    assert np.sum((ref(x) - y) ** 2) == pytest.approx(r.rss, rel=1e-9)


def test_titanium_default_rng_none_reaches_the_figure():
    x, y = kl.data.titanium()
    assert kl.fit(x, y, n_knots=5, rational=False).rss <= 0.00773


def test_titanium_equidistant_is_the_paper_method_and_worse():
    x, y = kl.data.titanium()
    r = kl.fit(x, y, n_knots=5, rational=False, strategy="equidistant")
    equi = kl.fixed_knot_fit(x, y, np.linspace(595, 1075, 7)[1:-1], rational=False)
    assert np.sum((equi.evaluate(x)[:, 0] - y) ** 2) == pytest.approx(1.526, abs=5e-4)
    assert 0.00773 < r.rss < 1.526
    assert r.trace["start"].max() == 0


def _fitpack_knots(x, y, n_knots):
    for t in generate_knots(x, y, k=3, s=1e-12 * np.sum(y**2)):
        if len(t) - 8 == n_knots:
            return t[4:-4]
    raise AssertionError(f"FITPACK gave no knot vector with {n_knots} interior knots")


def _rss(curve, t, p):
    return float(np.sum((curve.evaluate(t) - np.reshape(p, (len(t), -1))) ** 2))


@pytest.mark.parametrize("rational", [True, False])
@pytest.mark.parametrize("case", ["titanium", "w_form"])
def test_free_knots_never_worse_than_fixed_knots_on_the_start(case, rational):
    if case == "titanium":
        t, p = kl.data.titanium()
        k0 = _fitpack_knots(t, p, 5)  # 835 .. 955: 0.00121 as a fixed-knot NURBS
    else:
        t, p = kl.data.w_form(rng=1)
        k0 = np.quantile(t, [0.15, 0.35, 0.6, 0.85])
    n = k0.size
    equi = np.linspace(t.min(), t.max(), n + 2)[1:-1]
    for knots0, start in ((k0, k0), (None, equi)):
        r = kl.fit(t, p, n_knots=n, rational=rational, rng=0, knots0=knots0)
        ref = _rss(kl.fixed_knot_fit(t, p, start, rational=rational), t, p)
        assert r.rss <= ref * (1 + 1e-12), (knots0 is None, r.rss, ref)
        assert r.rss == pytest.approx(_rss(r.curve, t, p), rel=1e-9)
    if rational and case == "titanium":
        assert r.rss < 0.0018  # the default call (equidistant start, 8 starts)
        states = list(kl.fit_states(t, p, n_knots=n, rng=0, knots0=k0))
        assert states[-1].rss == pytest.approx(
            kl.fit(t, p, n_knots=n, rng=0, knots0=k0).rss, rel=1e-12)


@pytest.mark.parametrize("rational", [False, True])
def test_n_knots_auto_rss_non_increasing_in_the_count(rational):
    x, y = kl.data.titanium()
    r = kl.fit(x, y, n_knots="auto", rational=rational, rng=0, n_starts=2, max_knots=6)
    rss = r.criterion["rss"]
    assert list(r.criterion["n_knots"]) == list(range(len(rss))) and len(rss) >= 5
    assert np.all(rss[1:] <= rss[:-1] * (1 + 1e-12)), rss
    assert r.rss == pytest.approx(_rss(r.curve, x, y), rel=1e-9)


def test_recovers_known_knots_from_noisy_bspline_data():
    rng = np.random.default_rng(5)
    true = np.array([0.2, 0.45, 0.7])
    c = kl.NurbsCurve([0.0, 1.5, -1.0, 2.0, 0.5, -0.5, 1.0], knots=np.r_[[0] * 4, true, [1] * 4])
    t = np.sort(rng.uniform(0, 1, 400))
    y = c.evaluate(t)[:, 0] + rng.normal(0, 0.003, t.size)
    r = kl.fit(t, y, n_knots=3, rational=False, rng=1)
    np.testing.assert_allclose(r.free_knots, true, atol=0.01)
    at_true = kl.fixed_knot_fit(t, y, true, rational=False)
    assert r.rss <= np.sum((at_true.evaluate(t)[:, 0] - y) ** 2)


def test_free_knot_nurbs_reproduces_nurbs_data():
    rng = np.random.default_rng(3)
    c = _nurbs(rng, [0.15, 0.4, 0.55, 0.8])
    t = np.linspace(0, 1, 150)
    pts = c.evaluate(t)
    r = kl.fit(t, pts, n_knots=4, rng=0)
    assert r.rss < 1e-24
    np.testing.assert_allclose(r.free_knots, c.interior_knots, atol=1e-9)
    np.testing.assert_allclose(r.curve.evaluate(t), pts, atol=1e-11)


def test_same_seed_same_result_bit_for_bit():
    t, p = kl.data.w_form(rng=2)
    a = kl.fit(t, p, n_knots=3, rng=7)
    b = kl.fit(t, p, n_knots=3, rng=7)
    np.testing.assert_array_equal(a.curve.control_points, b.curve.control_points)
    np.testing.assert_array_equal(a.curve.knots, b.curve.knots)
    assert a.rss == b.rss and a.n_evaluations == b.n_evaluations


def test_result_trace_and_information_criteria():
    t, p = kl.data.w_form(rng=4)
    r = kl.fit(t, p, n_knots=3, rng=0)
    tr = r.trace
    lengths = {len(tr[k]) for k in ("iteration", "rss", "n_evaluations", "start", "best_rss",
                                    "n_knots", "n_points", "free_knots")}
    assert len(lengths) == 1 and lengths.pop() > 3
    assert np.all(np.diff(tr["n_evaluations"]) >= 0) and tr["n_evaluations"][-1] == \
        r.n_evaluations
    # the counts 0 .. 3 in turn (coarse to fine), the best so far falling within each
    assert list(np.unique(tr["n_knots"])) == [0, 1, 2, 3]
    assert np.all(np.diff(tr["n_knots"]) >= 0)
    for n in range(4):
        assert np.all(np.diff(tr["best_rss"][tr["n_knots"] == n]) <= 0)
    assert r.rss == pytest.approx(np.sum((r.curve.evaluate(t) - p) ** 2), rel=1e-12)
    n_obs, n_basis = t.size * 2, 3 + 4
    k = n_basis * 2 + n_basis - 1 + 3
    assert r.bic == pytest.approx(n_obs * np.log(r.rss / n_obs) + k * np.log(n_obs))
    assert r.aic == pytest.approx(n_obs * np.log(r.rss / n_obs) + 2 * k)
    assert r.n_knots == 3 and r.free_knots.shape == (3,)


def test_fit_states_stream_the_search():
    x, y = kl.data.titanium()
    states = list(kl.fit_states(x, y, n_knots=5, rational=False, rng=0, n_starts=3))
    r = kl.fit(x, y, n_knots=5, rational=False, rng=0, n_starts=3)
    assert len(states) == len(r.trace["rss"])
    # one state per iterate; the last repeats the best one, which is the fit
    assert [s.iteration for s in states[:-1]] == list(range(len(states) - 1))
    assert states[-1].iteration == states[-2].iteration
    np.testing.assert_array_equal([s.rss for s in states], r.trace["rss"])
    s = states[-1]
    assert isinstance(s, kl.FitState) and isinstance(s.curve, kl.NurbsCurve)
    assert s.rss == pytest.approx(np.sum((s.curve.evaluate(x)[:, 0] - y) ** 2), rel=1e-9)
    np.testing.assert_allclose(s.free_knots, s.curve.interior_knots)
    assert s.rss == min(st_.rss for st_ in states) == r.rss
    np.testing.assert_array_equal(s.curve.control_points, r.curve.control_points)
    assert s.n_evaluations == r.n_evaluations == states[-2].n_evaluations


def test_nurbs_free_knots_beat_bspline_free_knots_on_w_form():
    t, p = kl.data.w_form(rng=1)
    rn = kl.fit(t, p, n_knots=4, rng=0)
    rb = kl.fit(t, p, n_knots=4, rational=False, rng=0)
    assert rn.rss < rb.rss
    assert np.all(rn.curve.weights > 0)


def test_n_knots_auto_picks_the_true_count_by_bic():
    rng = np.random.default_rng(5)
    c = kl.NurbsCurve(rng.normal(size=7), knots=np.r_[[0] * 4, [0.2, 0.45, 0.7], [1] * 4])
    t = np.sort(rng.uniform(0, 1, 300))
    y = c.evaluate(t)[:, 0] + rng.normal(0, 0.01, 300)
    r = kl.fit(t, y, n_knots="auto", rational=False, rng=0, max_knots=6)
    crit = r.criterion
    assert r.n_knots == 3 and crit["name"] == "bic"
    assert len(crit["n_knots"]) == len(crit["bic"]) == len(crit["rss"])
    assert crit["n_knots"][np.argmin(crit["bic"])] == 3
    g = kl.fit(t, y, n_knots="auto", rational=False, rng=0, max_knots=5, criterion="gcv")
    assert g.n_knots >= 3 and "gcv" in g.criterion


@pytest.mark.parametrize("method", ["uniform", "chord", "centripetal"])
def test_point_cloud_params(method):
    rng = np.random.default_rng(0)
    ang = np.sort(rng.uniform(0, 1.5 * np.pi, 90))
    pts = np.column_stack([np.cos(ang), np.sin(ang)])
    u = parametrize(pts, method)
    assert u[0] == 0 and u[-1] == 1 and np.all(np.diff(u) >= 0)
    if method == "chord":
        d = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        np.testing.assert_allclose(np.diff(u), d / d.sum())
    r = kl.fit(method, pts, n_knots=2, rng=0, n_starts=2)
    np.testing.assert_array_equal(r.params, u)
    if method == "chord":  # ~ arc length on an arc: close to a rational parametrisation
        assert r.rss < 1e-4
    assert np.isfinite(r.rss) and np.all(r.curve.weights > 0)


# --------------------------------------------------------------------------------------------
# the penalty and the Jacobian
# --------------------------------------------------------------------------------------------
@FAST
@given(raw=st.lists(st.floats(-0.2, 1.2), min_size=1, max_size=8),
       eps=st.floats(0.0, 0.05))
def test_tail_is_zero_iff_ordered_and_eps_apart(raw, eps):
    x = np.array(raw)
    grad = np.empty(x.size)
    tl = L.tail(x, eps, grad)
    gaps = np.diff(np.r_[0.0, x, 1.0]) - eps
    expect = np.sum(np.maximum(-gaps, 0) ** 3)
    assert tl == pytest.approx(expect, rel=1e-12, abs=1e-300)
    if np.all(gaps >= 0):
        assert tl == 0
    if gaps.min() < -1e-6:
        assert tl > 0
    h = 1e-6
    for j in range(x.size):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        fd = (L.tail(xp, eps, np.empty(x.size)) - L.tail(xm, eps, np.empty(x.size))) / (2 * h)
        assert grad[j] == pytest.approx(fd, rel=1e-4, abs=1e-9)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10**6), n_knots=st.integers(2, 6),
       strategy=st.sampled_from(["equidistant", "multistart"]))
def test_penalty_keeps_knots_ordered_and_eps_apart(seed, n_knots, strategy):
    rng = np.random.default_rng(seed)
    t = np.sort(rng.uniform(0, 1, 60))
    y = np.where(t < rng.uniform(0.3, 0.7), 0.0, 1.0) + rng.normal(0, 0.05, 60)  # a step
    eps = 0.03
    r = kl.fit(t, y, n_knots=n_knots, rational=False, eps=eps, rng=seed, strategy=strategy,
               n_starts=3)
    lo, hi = t.min(), t.max()
    gaps = np.diff(np.r_[lo, r.free_knots, hi]) / (hi - lo)
    assert np.all(gaps > 0)
    assert gaps.min() >= 0.9 * eps
    for k in r.trace["free_knots"]:
        assert np.all(np.diff(np.r_[lo, k, hi]) > 0)


@pytest.mark.parametrize("rational", [False, True])
def test_knot_jacobian_matches_central_differences(rational):
    t, p = kl.data.w_form(rng=3)
    d = C.Data(*C.check_data(t, p))
    theta = np.array([0.2, 0.45, 0.5, 0.8])
    prob = C.KnotProblem(d, 4, 3, rational, 0.0, 0.0, mode="raw")
    kn = d.full_knots(theta, 3)
    m, q = d.m, 2 + rational
    spans, vals = np.empty(m, dtype=np.int64), np.empty((m, 4))
    coef, res = np.empty(8 * q), np.empty((m, 2))
    sc = FK.solve_scratch(8, 3, 2, rational)
    jc = FK.jacobian_scratch(4, 3, 2, rational)

    def resid(th):
        r = np.empty((m, 2))
        FK.solve_knots(d.full_knots(th, 3), 3, d.u, d.y, prob.z, prob.lam0, 0.0, spans, vals,
                       coef, r, sc)
        return r.ravel()

    jac = np.empty((m * 2, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-6
        jac[:, j] = (resid(theta + e) - resid(theta - e)) / 2e-6
    lam = FK.solve_knots(kn, 3, d.u, d.y, prob.z, prob.lam0, 0.0, spans, vals, coef, res, sc)
    assert FK.knot_jacobian(kn, 3, d.u, d.y, prob.z, lam, 1e-7, spans, vals, coef, res, sc, jc,
                            1, 1, 10**9)[0]
    jtj, jtr, colsum = jc.jtj, jc.jtr, jc.colsum
    np.testing.assert_allclose(jtj, jac.T @ jac, rtol=2e-4, atol=1e-6 * np.abs(jtj).max())
    np.testing.assert_allclose(jtr, jac.T @ res.ravel(), rtol=2e-3,
                               atol=1e-5 * np.abs(jac.T @ res.ravel()).max() + 1e-10)
    np.testing.assert_allclose(colsum, jac.sum(axis=0), rtol=2e-3,
                               atol=1e-5 * np.abs(jac).sum(axis=0).max())


def test_jupp_transform_roundtrip_and_jacobian():
    theta = np.array([0.1, 0.3, 0.35, 0.9])
    z = C.knots_to_jupp(theta)
    np.testing.assert_allclose(C.jupp_to_knots(z), theta, atol=1e-15)
    out, gaps = np.empty(4), np.empty(5)
    L.jupp_to_knots(z, out, gaps)
    np.testing.assert_allclose(out, theta, atol=1e-15)
    jac, tv = np.empty((4, 4)), np.empty(4)
    tgrad = np.array([1.0, -2.0, 0.5, 3.0])
    L.jupp_chain(gaps, tgrad, jac, tv)
    np.testing.assert_allclose(tv, jac.T @ tgrad, atol=1e-15)
    fd = np.empty((4, 4))
    for j in range(4):
        e = np.zeros(4)
        e[j] = 1e-6
        fd[:, j] = (C.jupp_to_knots(z + e) - C.jupp_to_knots(z - e)) / 2e-6
    np.testing.assert_allclose(jac, fd, atol=1e-9)


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
T = np.linspace(0, 1, 30)
Y = np.sin(4 * T)


@pytest.mark.parametrize(
    ("params", "points", "kwargs", "exc", "match"),
    [
        (np.r_[T[:-1], np.nan], Y, {}, ValueError, r"params must be finite; params\[29\]=nan"),
        (T, np.r_[Y[:-1], np.inf], {}, ValueError, r"points must be finite; points\[29, 0\]"),
        (T[:-1], Y, {}, ValueError, "same length, got 29 and 30"),
        (np.full(30, 0.5), Y, {}, ValueError, "params are all equal"),
        (T, Y, {"n_knots": -1}, ValueError, "n_knots must be >= 0, got -1"),
        (T, Y, {"n_knots": 2.5}, TypeError, "n_knots must be an integer"),
        (T, Y, {"n_knots": "many"}, ValueError, "n_knots must be an integer >= 0 or 'auto'"),
        (T, Y, {"n_knots": 27}, ValueError, "too few distinct parameters: 30 < n_basis"),
        (T, Y, {"strategy": "annealing"}, ValueError, "unknown strategy 'annealing'"),
        (T, Y, {"eps": 0.7}, ValueError, r"eps must lie in \[0, 0.5\), got 0.7"),
        (T, Y, {"alpha": -1.0}, ValueError, r"alpha must lie in \[0, 1e\+100\], got -1.0"),
        (T, Y, {"degree": 0}, ValueError, "degree must be >= 1"),
        (T, Y, {"criterion": "aicc"}, ValueError, "unknown criterion 'aicc'"),
        (T, Y, {"knots0": [0.5]}, ValueError, "knots0 must have n_knots=3 values"),
        ("arc", np.c_[T, Y], {}, ValueError, "params must be an array or one of"),
        (T, [["a"]] * 30, {}, TypeError, "points must be an array of numbers"),
    ],
)
def test_fit_bad_input(params, points, kwargs, exc, match):
    kw = {"n_knots": 3, "rational": False} | kwargs
    with pytest.raises(exc, match=match):
        kl.fit(params, points, **kw)


def test_fixed_knot_fit_bad_knots():
    with pytest.raises(ValueError, match="Schoenberg-Whitney"):
        kl.fixed_knot_fit(T, Y, [0.01, 0.011, 0.012, 0.013])
    with pytest.raises(ValueError, match=r"strictly inside \(0.0, 1.0\); knots\[1\]=1.5"):
        kl.fixed_knot_fit(T, Y, [0.5, 1.5])
    with pytest.raises(ValueError, match="non-decreasing"):
        kl.fixed_knot_fit(T, Y, [0.6, 0.4])
    with pytest.raises(ValueError, match="must contain every parameter"):
        kl.fixed_knot_fit(T, Y, [0.2, 0.2, 0.2, 0.2, 0.5, 1, 1, 1, 1])
    with pytest.raises(ValueError, match=r"knots must be finite; knots\[0\]=nan"):
        kl.fixed_knot_fit(T, Y, [np.nan])
    with pytest.raises(ValueError, match="params='chord': all 30 points coincide"):
        kl.fit("chord", np.ones((30, 2)), n_knots=1)


def test_large_data_coarse_to_fine_reaches_the_least_squares_knots():
    rng = np.random.default_rng(8)
    true = np.array([0.25, 0.5, 0.6, 0.8])
    c = kl.NurbsCurve([0.0, 1.0, -1.0, 2.0, 0.0, 1.5, -0.5, 0.5],
                      knots=np.r_[[0] * 4, true, [1] * 4])
    t = np.sort(rng.uniform(0, 1, 30000))
    y = c.evaluate(t)[:, 0] + rng.normal(0, 0.01, t.size)
    r = kl.fit(t, y, n_knots=4, rational=False, rng=0)
    at_true = kl.fixed_knot_fit(t, y, true, rational=False)
    assert r.rss <= np.sum((at_true.evaluate(t)[:, 0] - y) ** 2)
    np.testing.assert_allclose(r.free_knots, true, atol=2e-3)
    assert r.params.shape == (30000,)


@pytest.mark.parametrize("rational", [False, True])
def test_zero_interior_knots_is_a_single_bezier_segment(rational):
    t, p = kl.data.w_form(rng=0)
    r = kl.fit(t, p, n_knots=0, rational=rational)
    assert r.n_knots == 0 and r.curve.n_basis == 4
    ref = kl.fixed_knot_fit(t, p, [], rational=rational)
    assert r.rss == pytest.approx(np.sum((ref.evaluate(t) - p) ** 2), rel=1e-9)


def test_fit_states_auto_and_knots0():
    rng = np.random.default_rng(2)
    t = np.sort(rng.uniform(0, 1, 120))
    y = np.abs(t - 0.4) + rng.normal(0, 0.002, 120)
    run = kl.fit_states(t, y, n_knots="auto", rational=False, rng=0, max_knots=3, n_starts=1)
    states = list(run)
    res = run.result()
    # the whole selection scan is streamed, every count in turn, then the fit of the count
    # picked (coarse to fine: its counts in turn), then that fit again
    counts = [s.n_knots for s in states[:-1]]
    cut = next(i for i in range(1, len(counts)) if counts[i] < counts[i - 1])
    scan, fit = counts[:cut], counts[cut:]
    assert scan == sorted(scan) and set(scan) == {0, 1, 2, 3}
    assert fit == sorted(fit) and set(fit) == set(range(res.n_knots + 1))
    assert all(s.free_knots.shape == (s.n_knots,) for s in states)
    assert list(res.criterion["n_knots"]) == [0, 1, 2, 3]
    assert states[-1].n_knots == res.n_knots and states[-1].rss == res.rss
    s0 = next(kl.fit_states(t, y, n_knots=2, rational=False, knots0=[0.3, 0.6],
                            strategy="equidistant"))
    np.testing.assert_allclose(s0.free_knots, [0.3, 0.6], atol=1e-12)
    with pytest.raises(AttributeError):
        s0.rss = 0.0  # frozen


def test_fixed_knot_bspline_matches_scipy_on_badly_conditioned_knots():
    # mcycle (133 points, 94 distinct abscissae): knot vectors whose Gram matrix has a
    # condition number of 1e14-1e16. A ridge or the normal equations bias the fit (knotlab gave
    # 61047.05 where SciPy's QR gives 60972.08); the Givens QR solve must agree with SciPy's
    # make_lsq_spline to rounding error, on well-posed and badly conditioned knots alike.
    from bench import fit_cases as fc

    t, y = fc.case("mcycle_d3_k12").load()
    bad = [[4.18635937, 15.68125962, 18.91026763, 27.09228634, 34.01040786, 37.33164908,
            42.24605577, 44.58194842, 45.36571686, 54.41352354, 55.3900042, 55.78818739],
           [3.92707243, 9.68118997, 23.91692766, 28.14394054, 31.08035418, 31.24035633,
            38.59013869, 47.51279183, 51.75203592, 54.81191593, 55.27683344, 56.85836295],
           [12.49155057, 22.74296987, 30.28864206, 34.79644318, 38.25499668, 48.4726285,
            50.02762802, 50.44297757, 51.51095188, 54.6897629, 54.69863125, 55.18753238]]
    rng = np.random.default_rng(3)
    knots = [np.array(k) for k in bad] + [np.sort(rng.uniform(3, 57, 12)) for _ in range(40)]
    checked = 0
    for kn in knots:
        full = np.r_[[t[0]] * 4, kn, [t[-1]] * 4]
        try:
            spl = make_lsq_spline(t, y, full, 3)
        except (ValueError, np.linalg.LinAlgError):  # Schoenberg-Whitney fails: not compared
            continue
        ref = float(np.sum((spl(t) - y) ** 2))
        curve = kl.fixed_knot_fit(t, y, kn, degree=3, rational=False)
        rss = float(np.sum((curve.evaluate(t)[:, 0] - y) ** 2))
        assert rss == pytest.approx(ref, rel=1e-10), kn
        checked += 1
    assert checked >= 20
