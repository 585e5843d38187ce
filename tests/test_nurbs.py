"""knotlab.nurbs: agreement with SciPy and geomdl, NURBS invariants, validation, immutability."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.interpolate import BSpline

import knotlab as kl
from knotlab.geometry.nurbs import (
    NurbsCurve,
    NurbsSurface,
    default_knots,
    design_matrix,
    validate_knots,
)

from _nurbs_cases import (  # isort: skip
    DEGREES,
    circle,
    clamped_knots,
    params_with_knots,
    random_curve,
    random_surface,
    span_midpoints,
)

HYP = settings(max_examples=50, deadline=None, suppress_health_check=[HealthCheck.too_slow])


# --------------------------------------------------------------------------------------------
# agreement with scipy.interpolate.BSpline
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("repeat", [False, True], ids=["simple", "repeated"])
@pytest.mark.parametrize("degree", DEGREES)
def test_bspline_matches_scipy(degree, repeat):
    rng = np.random.default_rng(10 * degree + repeat)
    n = 2 * degree + 5
    t = clamped_knots(rng, n, degree, repeat)
    if repeat:
        assert np.max(np.unique(t[degree + 1 : n], return_counts=True)[1]) == degree
    p = rng.normal(size=(n, 3))
    c = NurbsCurve(p, knots=t, degree=degree)
    ref = BSpline(t, p, degree)
    u = params_with_knots(t, degree)
    np.testing.assert_allclose(c.evaluate(u), ref(u), rtol=0, atol=1e-12)
    for order in (1, 2):
        d_ref = ref(u, nu=order)
        scale = max(1.0, np.abs(d_ref).max())
        np.testing.assert_allclose(c.derivative(u, order), d_ref, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(c.derivatives(u, 2)[0], ref(u), rtol=0, atol=1e-12)


@pytest.mark.parametrize("repeat", [False, True], ids=["simple", "repeated"])
@pytest.mark.parametrize("degree", DEGREES)
def test_design_matrix_matches_scipy(degree, repeat):
    rng = np.random.default_rng(100 + 10 * degree + repeat)
    n = 2 * degree + 5
    t = clamped_knots(rng, n, degree, repeat)
    u = params_with_knots(t, degree)
    b = design_matrix(t, degree, u)
    assert isinstance(b, sp.csr_array)
    assert b.shape == (u.size, n)
    ref = BSpline.design_matrix(u, t, degree).toarray()
    np.testing.assert_allclose(b.toarray(), ref, rtol=0, atol=1e-12)
    # derivatives: SciPy's design_matrix has none; the k-th derivative matrix times the identity
    # coefficients is the derivative of each basis function, BSpline(t, I, k)(u, nu=k)
    eye = BSpline(t, np.eye(n), degree)
    for k in (1, 2, degree + 1):
        d = design_matrix(t, degree, u, k).toarray()
        d_ref = eye(u, nu=k)
        np.testing.assert_allclose(d, d_ref, rtol=0, atol=1e-12 * max(1.0, np.abs(d_ref).max()))


def test_scalar_function_curve():
    rng = np.random.default_rng(3)
    y = rng.normal(size=8)
    c = NurbsCurve(y)
    assert c.control_points.shape == (8, 1)
    ref = BSpline(c.knots, y, 3)
    u = np.linspace(*c.domain, 33)
    np.testing.assert_allclose(c.evaluate(u)[:, 0], ref(u), atol=1e-12)


# --------------------------------------------------------------------------------------------
# NURBS invariants
# --------------------------------------------------------------------------------------------
def test_circle_radius_exact():
    c = circle()
    u = np.linspace(*c.domain, 2001)
    pts = c.evaluate(u)
    assert np.abs(np.hypot(pts[:, 0], pts[:, 1]) - 1.0).max() <= 1e-12
    # tangent is perpendicular to the radius, and C'' . C + |C'|^2 = 0 on a circle
    d1 = c.derivative(u, 1)
    d2 = c.derivative(u, 2)
    mids = span_midpoints(c.knots, 2)
    assert np.abs(np.sum(pts * d1, axis=1)).max() <= 1e-12
    m = c.derivatives(mids, 2)
    np.testing.assert_allclose(np.sum(m[0] * m[2], 1) + np.sum(m[1] ** 2, 1), 0, atol=1e-11)
    assert np.isfinite(d2).all()


@pytest.mark.parametrize("degree", DEGREES)
def test_partition_of_unity(degree):
    rng = np.random.default_rng(200 + degree)
    t = clamped_knots(rng, 2 * degree + 4, degree, True)
    u = params_with_knots(t, degree, 57)
    b = design_matrix(t, degree, u)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-14)
    assert (b.toarray() >= -1e-15).all()
    for k in (1, 2):
        d = design_matrix(t, degree, u, k)
        np.testing.assert_allclose(d.sum(axis=1), 0.0, atol=1e-10 * max(1, abs(d).max()))


@pytest.mark.parametrize("rational", [False, True], ids=["bspline", "nurbs"])
@pytest.mark.parametrize("degree", DEGREES)
def test_curve_derivatives_match_finite_differences(degree, rational):
    rng = np.random.default_rng(300 + degree + 10 * rational)
    c = random_curve(rng, degree, rational=rational)
    u = span_midpoints(c.knots, degree)
    h = 1e-6
    fd1 = (c.evaluate(u + h) - c.evaluate(u - h)) / (2 * h)
    d1 = c.derivative(u, 1)
    np.testing.assert_allclose(d1, fd1, rtol=1e-6, atol=1e-6 * max(1, np.abs(d1).max()))
    fd2 = (c.derivative(u + h, 1) - c.derivative(u - h, 1)) / (2 * h)
    d2 = c.derivative(u, 2)
    np.testing.assert_allclose(d2, fd2, rtol=1e-5, atol=1e-5 * max(1, np.abs(d2).max()))
    if degree == 1 and not rational:
        np.testing.assert_array_equal(d2, 0.0)  # piecewise linear


@pytest.mark.parametrize("degree", [(1, 2), (2, 3), (3, 3), (4, 2), (5, 1)])
def test_surface_partials_match_finite_differences(degree):
    rng = np.random.default_rng(400 + sum(degree))
    s = random_surface(rng, *degree)
    u = span_midpoints(s.knots_u, s.degree_u)
    v = span_midpoints(s.knots_v, s.degree_v)
    h = 1e-6
    pt, su, sv = s.derivatives(u, v)
    np.testing.assert_allclose(pt, s.evaluate(u, v), atol=1e-13)
    fdu = (s.evaluate(u + h, v) - s.evaluate(u - h, v)) / (2 * h)
    fdv = (s.evaluate(u, v + h) - s.evaluate(u, v - h)) / (2 * h)
    np.testing.assert_allclose(su, fdu, rtol=1e-6, atol=1e-6 * max(1, np.abs(su).max()))
    np.testing.assert_allclose(sv, fdv, rtol=1e-6, atol=1e-6 * max(1, np.abs(sv).max()))
    n = s.normals(u, v)
    np.testing.assert_allclose(np.linalg.norm(n, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.sum(n * su, -1), 0.0, atol=1e-10 * max(1, np.abs(su).max()))


@pytest.mark.parametrize("rational", [False, True], ids=["bspline", "nurbs"])
@pytest.mark.parametrize("degree", DEGREES)
def test_insert_knot_keeps_curve(degree, rational):
    rng = np.random.default_rng(500 + degree + 10 * rational)
    c = random_curve(rng, degree, rational=rational)
    u = params_with_knots(c.knots, degree, 201)
    lo, hi = c.domain
    new_u = float(rng.uniform(lo, hi))
    for where, times in ((new_u, degree), (float(c.interior_knots[0]), 1)):
        mult = int(np.sum(c.knots == where))
        times = min(times, degree - mult)
        if times < 1:
            continue
        d = c.insert_knot(where, times)
        assert d.n_basis == c.n_basis + times
        assert int(np.sum(d.knots == where)) == mult + times
        assert np.all(np.diff(d.knots) >= 0)
        assert d.domain == c.domain
        np.testing.assert_allclose(d.evaluate(u), c.evaluate(u), rtol=0, atol=1e-12)
        assert np.all(d.weights > 0)
        mids = span_midpoints(c.knots, degree)
        np.testing.assert_allclose(d.derivative(mids), c.derivative(mids), atol=1e-9)
    with pytest.raises(ValueError, match=r"u must lie strictly inside"):
        c.insert_knot(hi)
    with pytest.raises(ValueError, match=r"multiplicity"):
        c.insert_knot(new_u, degree + 1)
    with pytest.raises(ValueError, match=r"times must be >= 1, got 0"):
        c.insert_knot(new_u, 0)


@pytest.mark.parametrize("rational", [False, True], ids=["bspline", "nurbs"])
@pytest.mark.parametrize("degree", DEGREES)
def test_ends_interpolate_end_control_points(degree, rational):
    rng = np.random.default_rng(600 + degree + 10 * rational)
    c = random_curve(rng, degree, rational=rational, repeat=True)
    lo, hi = c.domain
    np.testing.assert_allclose(c.evaluate(hi)[0], c.control_points[-1], atol=1e-14)
    np.testing.assert_allclose(c.evaluate(lo)[0], c.control_points[0], atol=1e-14)
    np.testing.assert_allclose(c(np.array([hi]))[0], c.control_points[-1], atol=1e-14)
    s = random_surface(rng, degree, max(1, 6 - degree))
    (u0, u1), (_, v1) = s.domain
    np.testing.assert_allclose(s.evaluate(u1, v1)[0, 0], s.control_points[-1, -1], atol=1e-14)
    np.testing.assert_allclose(s.evaluate(u0, v1)[0, 0], s.control_points[0, -1], atol=1e-14)


def test_default_knots():
    np.testing.assert_array_equal(default_knots(6, 3), [0, 0, 0, 0, 1, 2, 3, 3, 3, 3])
    np.testing.assert_array_equal(default_knots(2, 1), [0, 0, 1, 1])
    np.testing.assert_array_equal(default_knots(5, 2), [0, 0, 0, 1, 2, 3, 3, 3])
    c = NurbsCurve(np.zeros((6, 2)))
    np.testing.assert_array_equal(c.knots, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3])
    assert c.domain == (0.0, 3.0)
    np.testing.assert_array_equal(c.interior_knots, [1, 2])
    s = NurbsSurface(np.zeros((6, 5, 3)))
    np.testing.assert_array_equal(s.knots_u, [0, 0, 0, 0, 1, 2, 3, 3, 3, 3])
    np.testing.assert_array_equal(s.knots_v, [0, 0, 0, 0, 1, 2, 2, 2, 2])
    assert s.domain == ((0.0, 3.0), (0.0, 2.0))


def test_with_knots():
    rng = np.random.default_rng(7)
    c = random_curve(rng, 3, n_basis=6)
    d = c.with_knots([0, 0, 0, 0, 0.5, 2.5, 3, 3, 3, 3])
    np.testing.assert_array_equal(d.control_points, c.control_points)
    np.testing.assert_array_equal(d.interior_knots, [0.5, 2.5])
    e = c.with_interior_knots([1.25, 1.5])
    np.testing.assert_array_equal(e.knots, [0, 0, 0, 0, 1.25, 1.5, 3, 3, 3, 3])
    with pytest.raises(ValueError, match=r"knots\[4\]=2\.0 > knots\[5\]=1\.0"):
        c.with_interior_knots([2.0, 1.0])
    s = random_surface(rng, 2, 3)
    nu = s.shape[0]
    t = default_knots(nu, 2)
    s2 = s.with_knots(t)
    np.testing.assert_array_equal(s2.knots_u, t)
    np.testing.assert_array_equal(s2.knots_v, s.knots_v)
    with pytest.raises(ValueError, match=r"knots_v must have"):
        s.with_knots(None, [0, 1])


# --------------------------------------------------------------------------------------------
# surfaces against SciPy tensor products
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("degrees", [(1, 1), (2, 3), (3, 3), (5, 2)])
def test_bspline_surface_matches_scipy_tensor_product(degrees):
    du, dv = degrees
    rng = np.random.default_rng(700 + du * 10 + dv)
    nu, nv = du + 4, dv + 3
    tu, tv = clamped_knots(rng, nu, du, True), clamped_knots(rng, nv, dv, True)
    p = rng.normal(size=(nu, nv, 3))
    s = NurbsSurface(p, None, tu, tv, du, dv)
    u, v = params_with_knots(tu, du, 23), params_with_knots(tv, dv, 19)
    bu = BSpline.design_matrix(u, tu, du).toarray()
    bv = BSpline.design_matrix(v, tv, dv).toarray()
    ref = np.einsum("ai,ijc,bj->abc", bu, p, bv)
    np.testing.assert_allclose(s.evaluate(u, v), ref, rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------------
# conversions
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("degree", DEGREES)
def test_geomdl_curve_round_trip(degree):
    rng = np.random.default_rng(800 + degree)
    c = random_curve(rng, degree, dim=3, repeat=True)
    g = c.to_geomdl()
    assert type(g).__module__.startswith("geomdl")
    u = params_with_knots(c.knots, degree, 61)
    np.testing.assert_allclose(np.array(g.evaluate_list(u.tolist())), c.evaluate(u), atol=1e-12)
    back = NurbsCurve.from_geomdl(g)
    assert back.degree == degree
    np.testing.assert_array_equal(back.knots, c.knots)
    np.testing.assert_array_equal(back.weights, c.weights)
    # geomdl stores weighted points and divides back: equal up to rounding
    np.testing.assert_allclose(back.control_points, c.control_points, rtol=1e-15, atol=1e-15)


def test_geomdl_bspline_curve_import():
    from geomdl import BSpline as GB

    g = GB.Curve(normalize_kv=False)
    g.degree = 2
    g.ctrlpts = [[0, 0], [1, 2], [3, 1], [4, 0]]
    g.knotvector = [0, 0, 0, 1, 2, 2, 2]
    c = NurbsCurve.from_geomdl(g)
    np.testing.assert_array_equal(c.weights, 1.0)
    u = np.linspace(0, 2, 17)
    np.testing.assert_allclose(c.evaluate(u), np.array(g.evaluate_list(u.tolist())), atol=1e-12)


@pytest.mark.parametrize("degrees", [(1, 2), (3, 3), (4, 2)])
def test_geomdl_surface_round_trip(degrees):
    rng = np.random.default_rng(900 + sum(degrees))
    s = random_surface(rng, *degrees)
    g = s.to_geomdl()
    (u0, u1), (v0, v1) = s.domain
    u, v = np.linspace(u0, u1, 9), np.linspace(v0, v1, 7)
    got = np.array(g.evaluate_list([(a, b) for a in u for b in v])).reshape(9, 7, 3)
    np.testing.assert_allclose(got, s.evaluate(u, v), atol=1e-12)
    back = NurbsSurface.from_geomdl(g)
    for name in ("weights", "knots_u", "knots_v"):
        np.testing.assert_array_equal(getattr(back, name), getattr(s, name))
    np.testing.assert_allclose(back.control_points, s.control_points, rtol=1e-15, atol=1e-15)
    assert (back.degree_u, back.degree_v) == degrees


@pytest.mark.parametrize("degree", DEGREES)
def test_scipy_round_trip(degree):
    rng = np.random.default_rng(1000 + degree)
    c = random_curve(rng, degree, rational=False, repeat=True)
    b = c.to_scipy()
    assert isinstance(b, BSpline)
    u = params_with_knots(c.knots, degree)
    np.testing.assert_allclose(b(u), c.evaluate(u), atol=1e-12)
    assert NurbsCurve.from_scipy(b) == c
    with pytest.raises(ValueError, match=r"rational"):
        random_curve(rng, degree, rational=True).to_scipy()


# --------------------------------------------------------------------------------------------
# domain, immutability
# --------------------------------------------------------------------------------------------
def test_evaluation_outside_domain_raises():
    c = NurbsCurve(np.arange(12.0).reshape(6, 2))
    for bad, shown in ((3.5, r"u\[0\]=3\.5"), (-0.25, r"u\[0\]=-0\.25")):
        with pytest.raises(ValueError, match=r"u must lie in the domain \[0\.0, 3\.0\]; " + shown):
            c.evaluate(bad)
    with pytest.raises(ValueError, match=r"u\[2\]=4\.0"):
        c.evaluate([0.0, 1.0, 4.0])
    with pytest.raises(ValueError, match=r"u must be finite; u\[1\]=nan"):
        c.evaluate([0.0, np.nan])
    with pytest.raises(ValueError, match=r"u must be finite; u\[0\]=inf"):
        c.derivative([np.inf])
    with pytest.raises(ValueError, match=r"u must be a scalar or one-dimensional, got shape"):
        c.evaluate(np.zeros((2, 2)))
    with pytest.raises(TypeError, match=r"u must be a number"):
        c.evaluate("a")
    with pytest.raises(ValueError, match=r"domain"):
        design_matrix(c.knots, 3, [3.1])
    s = NurbsSurface(np.zeros((4, 5, 3)))
    with pytest.raises(ValueError, match=r"v must lie in the domain \[0\.0, 2\.0\]; v\[0\]=2\.5"):
        s.evaluate([0.5], [2.5])
    with pytest.raises(ValueError, match=r"u must lie in the domain.*u\[1\]=-1\.0"):
        s.derivatives([0.5, -1.0], [0.5])
    # within 1e-12 * width of an end: taken as that end, not an error
    tiny = 3.0 * 1e-13
    np.testing.assert_array_equal(c.evaluate([3.0 + tiny, -tiny]), c.evaluate([3.0, 0.0]))


def test_pickle_round_trip():
    """Curves and patches travel to process pools and Dask workers unchanged."""
    import pickle

    rng = np.random.default_rng(3)
    c = NurbsCurve(rng.normal(size=(7, 3)), rng.uniform(0.5, 2, 7), degree=3)
    c2 = pickle.loads(pickle.dumps(c))
    assert c2 == c and c2.domain == c.domain
    u = np.linspace(*c.domain, 11)
    np.testing.assert_array_equal(c2.evaluate(u), c.evaluate(u))
    s = NurbsSurface(rng.normal(size=(5, 4, 3)), rng.uniform(0.5, 2, (5, 4)), degree_v=2)
    s2 = pickle.loads(pickle.dumps(s))
    np.testing.assert_array_equal(s2.evaluate([0, 1.5], [0, 2]), s.evaluate([0, 1.5], [0, 2]))
    with pytest.raises(AttributeError, match="immutable"):
        c2.degree = 2


def test_immutable():
    p = np.arange(12.0).reshape(6, 2)
    w = np.ones(6)
    c = NurbsCurve(p, w)
    p[0, 0] = 99.0
    w[0] = 5.0
    assert c.control_points[0, 0] == 0.0 and c.weights[0] == 1.0
    for name in ("control_points", "weights", "knots", "homogeneous"):
        with pytest.raises(ValueError, match="read-only"):
            getattr(c, name)[0] = 1.0
    for name in ("degree", "knots", "weights", "control_points", "new_attribute"):
        with pytest.raises(AttributeError, match="immutable"):
            setattr(c, name, 1)
    u = np.linspace(0, 3, 5)
    u0 = u.copy()
    out = c.evaluate(u)
    out[:] = 0.0  # the result is the caller's to modify; nothing inside changes
    np.testing.assert_array_equal(u, u0)
    assert np.abs(c.evaluate(u)).max() > 0
    s = NurbsSurface(np.zeros((4, 4, 3)))
    with pytest.raises(AttributeError, match="immutable"):
        s.degree_u = 2
    with pytest.raises(ValueError, match="read-only"):
        s.knots_u[0] = 1.0
    with pytest.raises(TypeError):
        hash(c)


def test_parameter_input_forms():
    c = random_curve(np.random.default_rng(11), 3, n_basis=7)
    u = np.linspace(*c.domain, 41)
    ref = c.evaluate(u)
    np.testing.assert_array_equal(c.evaluate(u.tolist()), ref)
    np.testing.assert_array_equal(c.evaluate(np.asfortranarray(u[::-1])[::-1]), ref)
    np.testing.assert_array_equal(c.evaluate(u[::2]), ref[::2])  # strided view
    ro = u.copy()
    ro.setflags(write=False)
    np.testing.assert_array_equal(c.evaluate(ro), ref)
    np.testing.assert_array_equal(c.evaluate(float(u[3])), ref[3:4])
    assert c.evaluate([]).shape == (0, 2)
    np.testing.assert_array_equal(c.evaluate(np.arange(4)), c.evaluate([0.0, 1.0, 2.0, 3.0]))
    with pytest.raises(TypeError, match="u must be real numbers, got complex"):
        c.evaluate(np.array([0.5 + 1j]))


# --------------------------------------------------------------------------------------------
# bad input: ValueError / TypeError naming the argument and showing the value
# --------------------------------------------------------------------------------------------
P6 = np.arange(12.0).reshape(6, 2)
BAD_CURVES = [
    # (kwargs, exception, message regex)
    ({"knots": [0, 0, 0, 0, 2.5, 2.0, 3, 3, 3, 3]}, ValueError,
     r"knots must be non-decreasing; knots\[4\]=2\.5 > knots\[5\]=2\.0"),
    ({"knots": [0, 0, 0, 0, 1, 2, 3, 3, 3]}, ValueError,
     r"knots must have n_basis \+ degree \+ 1 = 6 \+ 3 \+ 1 = 10 values, got 9"),
    ({"knots": [0, 0, 0, 0, 1, np.nan, 3, 3, 3, 3]}, ValueError,
     r"knots must be finite; knots\[5\]=nan"),
    ({"knots": [0, 0, 0, 0, 1, np.inf, 3, 3, 3, 3]}, ValueError, r"knots\[5\]=inf"),
    ({"knots": [[0, 0, 0, 0, 1], [2, 3, 3, 3, 3]]}, ValueError, r"knots must be one-dimensional"),
    ({"knots": [0, 0, 0, 0, 0, 1, 3, 3, 3, 3]}, ValueError,
     r"knots: an end knot repeats 5 times \(at most 4 for degree 3\); knots\[0:5\]=0\.0"),
    ({"knots": np.zeros(10)}, ValueError, r"knots give an empty domain"),
    ({"weights": [1, 1, 0, 1, 1, 1]}, ValueError,
     r"weights must be finite and > 0; weights\[2\]=0\.0"),
    ({"weights": [1, 1, 1, 1, 1, -2]}, ValueError, r"weights\[5\]=-2\.0"),
    ({"weights": [1, 1, 1, np.nan, 1, 1]}, ValueError, r"weights\[3\]=nan"),
    ({"weights": [1, 1, 1]}, ValueError, r"weights must have shape \(6,\).*got \(3,\)"),
    ({"weights": np.ones(6) + 0.5j}, TypeError, r"weights must be real numbers, got complex"),
    ({"knots": np.array([0, 0, 0, 0, 1, 2, 3, 3, 3, 3]) + 0j}, TypeError,
     r"knots must be real numbers, got complex"),
    ({"degree": 0}, ValueError, r"degree must be >= 1, got 0"),
    ({"degree": -2}, ValueError, r"degree must be >= 1, got -2"),
    ({"degree": 2.5}, TypeError, r"degree must be an integer, got 2\.5"),
    ({"degree": 2.7}, TypeError, r"degree must be an integer, got 2\.7"),  # never becomes 2
    ({"degree": 3.0}, TypeError, r"degree must be an integer, got 3\.0"),
    ({"degree": True}, TypeError, r"degree must be an integer, got True"),
    ({"degree": "3"}, TypeError, r"degree must be an integer, got '3'"),
    ({"degree": 6}, ValueError, r"control_points: need at least degree\+1=7 points .* got 6"),
]


@pytest.mark.parametrize(("kwargs", "exc", "match"), BAD_CURVES)
def test_bad_curve_input(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        NurbsCurve(P6, **kwargs)


@pytest.mark.parametrize(
    ("points", "exc", "match"),
    [
        ([[0, 0], [1, np.nan], [2, 0], [3, 1]], ValueError,
         r"control_points must be finite; control_points\[1, 1\]=nan"),
        ([[0, 0], [1, 1], [2, 0], [3, np.inf]], ValueError, r"control_points\[3, 1\]=inf"),
        (np.zeros((4, 2, 2)), ValueError,
         r"control_points must have shape \(n, dim\) or \(n,\), got \(4, 2, 2\)"),
        (np.zeros((4, 0)), ValueError, r"control_points must have at least one coordinate"),
        (3.0, ValueError, r"control_points must have at least one coordinate, got shape \(\)"),
        ([[0, 0], [1, 1], [2, 2]], ValueError,
         r"control_points: need at least degree\+1=4 points for degree 3, got 3"),
        ([[0, 0], [1]], TypeError, r"control_points must be an array of numbers"),
        ([["a", "b"]] * 4, TypeError, r"control_points must be an array of numbers"),
        # complex values are refused, never silently cut to their real part
        (np.ones((4, 2)) * (1 + 2j), TypeError, r"control_points must be real numbers, got"),
        ([[0, 0], [1, 1j], [2, 0], [3, 1]], TypeError, r"control_points must be real numbers"),
    ],
)
def test_bad_control_points(points, exc, match):
    with pytest.raises(exc, match=match):
        NurbsCurve(points)


@pytest.mark.parametrize(
    ("args", "kwargs", "exc", "match"),
    [
        ((np.zeros((4, 4)),), {}, ValueError,
         r"control_points must have 3 dimensions \(\(nu, nv, dim\)\), got shape \(4, 4\)"),
        ((np.zeros((4, 4, 2, 1)),), {}, ValueError, r"got shape \(4, 4, 2, 1\)"),
        ((np.zeros((3, 4, 3)),), {}, ValueError,
         r"need at least \(degree_u\+1, degree_v\+1\)=\(4, 4\) points, got \(3, 4\)"),
        ((np.zeros((4, 4, 3)), np.ones((4, 3))), {}, ValueError,
         r"weights must have shape \(4, 4\).*got \(4, 3\)"),
        ((np.zeros((4, 4, 3)), -np.ones((4, 4))), {}, ValueError, r"weights\[0, 0\]=-1\.0"),
        ((np.zeros((4, 4, 3)),), {"knots_u": [0, 0, 0, 0, 1, 1, 1]}, ValueError,
         r"knots_u must have .* = 8 values, got 7"),
        ((np.zeros((4, 4, 3)),), {"knots_v": [0, 0, 0, 1, 0.5, 1, 1, 1]}, ValueError,
         r"knots_v must be non-decreasing; knots_v\[3\]=1\.0 > knots_v\[4\]=0\.5"),
        ((np.zeros((4, 4, 3)),), {"degree_v": 0}, ValueError, r"degree_v must be >= 1, got 0"),
        ((np.zeros((4, 4, 3)),), {"degree_u": 1.5}, TypeError, r"degree_u must be an integer"),
        ((np.zeros((4, 4, 3)),), {"degree_v": 2.7}, TypeError, r"degree_v must be an integer"),
        ((np.zeros((4, 4, 3)) + 1j,), {}, TypeError, r"control_points must be real numbers"),
        ((np.zeros((4, 4, 3)), np.ones((4, 4)) * 1j), {}, TypeError, r"weights must be real"),
        ((np.full((4, 4, 3), np.nan),), {}, ValueError, r"control_points\[0, 0, 0\]=nan"),
    ],
)
def test_bad_surface_input(args, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        NurbsSurface(*args, **kwargs)


def test_bad_function_arguments():
    t = default_knots(6, 3)
    with pytest.raises(ValueError, match=r"derivative must be >= 0, got -1"):
        design_matrix(t, 3, [0.5], -1)
    with pytest.raises(TypeError, match=r"derivative must be an integer, got 1\.0"):
        design_matrix(t, 3, [0.5], 1.0)
    with pytest.raises(ValueError, match=r"need at least degree\+1=4 control points, got 3"):
        default_knots(3, 3)
    with pytest.raises(TypeError, match=r"degree must be an integer"):
        default_knots(6, None)
    with pytest.raises(ValueError, match=r"my_knots must be non-decreasing; my_knots\[1\]"):
        validate_knots([0, 2, 1, 3], 2, 1, "my_knots")
    with pytest.raises(ValueError, match=r"an interior knot repeats 4 times .*knots\[4:8\]=1\.0"):
        validate_knots([0, 0, 0, 0, 1, 1, 1, 1, 3, 3, 3, 3], 8, 3)
    c = NurbsCurve(P6)
    with pytest.raises(ValueError, match=r"order must be >= 1, got 0"):
        c.derivative(0.5, 0)
    with pytest.raises(ValueError, match=r"order must be >= 0, got -1"):
        c.derivatives(0.5, -1)
    with pytest.raises(ValueError, match=r"normals need a 3-D surface, this one has dim=2"):
        NurbsSurface(np.zeros((4, 4, 2))).normals([0.5], [0.5])


# --------------------------------------------------------------------------------------------
# Hypothesis: random valid and invalid inputs
# --------------------------------------------------------------------------------------------
@st.composite
def valid_curves(draw):
    degree = draw(st.integers(1, 5))
    n = draw(st.integers(degree + 1, degree + 8))
    dim = draw(st.integers(1, 3))
    coord = st.floats(-100, 100, allow_nan=False, allow_infinity=False)
    pts = np.array(draw(st.lists(st.lists(coord, min_size=dim, max_size=dim),
                                 min_size=n, max_size=n)))
    w = np.array(draw(st.lists(st.floats(1e-3, 1e3), min_size=n, max_size=n)))
    # interior knots: sorted draws from a small grid (repeats happen), multiplicity <= degree
    n_int = n - degree - 1
    grid = draw(st.lists(st.integers(1, 9), min_size=n_int, max_size=n_int))
    inner = np.sort(np.array(grid, float))
    _, counts = np.unique(inner, return_counts=True)
    if counts.size and counts.max() > degree:
        inner = np.linspace(1, 9, n_int)
    a = draw(st.floats(-5, 5))
    scale = draw(st.floats(0.1, 10))
    t = a + scale * np.concatenate([np.zeros(degree + 1), inner, np.full(degree + 1, 10.0)]) / 10
    return NurbsCurve(pts, w, t, degree)


@HYP
@given(valid_curves(), st.lists(st.floats(0, 1), min_size=1, max_size=20))
def test_random_valid_curves_evaluate_inside_convex_hull(c, fractions):
    lo, hi = c.domain
    u = lo + (hi - lo) * np.array(fractions)
    u = np.clip(u, lo, hi)
    pts = c.evaluate(u)
    assert pts.shape == (u.size, c.dim)
    assert np.isfinite(pts).all()
    assert np.isfinite(c.derivatives(u, 2)).all()
    # inside the convex hull: along every direction, no further than the furthest control point
    rng = np.random.default_rng(0)
    dirs = np.vstack([np.eye(c.dim), -np.eye(c.dim), rng.normal(size=(16, c.dim))])
    proj_pts = pts @ dirs.T
    proj_cp = c.control_points @ dirs.T
    tol = 1e-9 * (1 + np.abs(proj_cp).max())
    assert (proj_pts <= proj_cp.max(axis=0) + tol).all()
    assert (proj_pts >= proj_cp.min(axis=0) - tol).all()
    b = c.design_matrix(u)
    np.testing.assert_allclose(b.sum(axis=1), 1.0, atol=1e-12)


@st.composite
def invalid_curve_kwargs(draw):
    """A valid cubic on 7 points with exactly one defect; returns (kwargs, argument name)."""
    n, degree = 7, 3
    pts = np.random.default_rng(draw(st.integers(0, 2**16))).normal(size=(n, 2))
    t = default_knots(n, degree).copy()
    w = np.ones(n)
    kind = draw(st.sampled_from(["decreasing", "knot_nan", "knot_count", "weight_bad",
                                 "weight_count", "point_bad", "too_few", "degree"]))
    bad = draw(st.sampled_from([np.nan, np.inf, -np.inf]))
    if kind == "decreasing":
        i = draw(st.integers(0, len(t) - 2))
        t[i] = t[i + 1] + draw(st.floats(1e-6, 10))
        return {"control_points": pts, "knots": t}, "knots"
    if kind == "knot_nan":
        t[draw(st.integers(0, len(t) - 1))] = bad
        return {"control_points": pts, "knots": t}, "knots"
    if kind == "knot_count":
        m = draw(st.integers(0, 20).filter(lambda k: k != len(t)))
        return {"control_points": pts, "knots": np.arange(m, dtype=float)}, "knots"
    if kind == "weight_bad":
        w[draw(st.integers(0, n - 1))] = draw(st.one_of(st.floats(-1e6, 0), st.just(bad)))
        return {"control_points": pts, "weights": w}, "weights"
    if kind == "weight_count":
        m = draw(st.integers(0, 12).filter(lambda k: k != n))
        return {"control_points": pts, "weights": np.ones(m)}, "weights"
    if kind == "point_bad":
        pts[draw(st.integers(0, n - 1)), draw(st.integers(0, 1))] = bad
        return {"control_points": pts}, "control_points"
    if kind == "too_few":
        k = draw(st.integers(1, degree))
        return {"control_points": pts[:k]}, "control_points"
    return {"control_points": pts, "degree": draw(st.integers(-5, 0))}, "degree"


@HYP
@given(invalid_curve_kwargs())
def test_random_invalid_curves_raise(case):
    kwargs, name = case
    with pytest.raises((ValueError, TypeError), match=name):
        NurbsCurve(**kwargs)


@HYP
@given(st.floats(allow_nan=True, allow_infinity=True).filter(lambda x: not 0 <= x <= 3))
def test_random_out_of_domain_parameters_raise(x):
    c = NurbsCurve(P6)
    if np.isfinite(x) and -3e-12 <= x <= 3 + 3e-12:
        c.evaluate(x)  # within the documented tolerance: taken as the end
        return
    with pytest.raises(ValueError, match=r"u must (be finite|lie in the domain)"):
        c.evaluate([1.0, x])


def test_public_namespace():
    for name in ("NurbsCurve", "NurbsSurface", "default_knots", "design_matrix", "validate_knots"):
        assert hasattr(kl.geometry.nurbs, name)
    assert kl.NurbsCurve is NurbsCurve and kl.NurbsSurface is NurbsSurface


def test_surfaces_compare_by_value():
    from knotlab import shapes

    a, b = shapes.surface("rugby"), shapes.surface("rugby")
    assert a == b and a is not b
    assert a != shapes.surface("rugby", rng=1)
    assert a != shapes.curve("wave") and (a == 3) is False
