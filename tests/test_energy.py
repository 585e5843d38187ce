"""Fairness metrics: known geometry, agreement with a plain NumPy reference, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab import shapes
from knotlab.fairing.energy import METRICS, energy
from knotlab.fairing.problem import FairingProblem

SURFACE_METRICS = ("curvature", "distance", "length", "approx_length", "approx_curvature")


# --------------------------------------------------------------------------------------------
# the NumPy reference (NurbsCurve.evaluate / NurbsSurface.evaluate and design matrices)
# --------------------------------------------------------------------------------------------
def _pad3(p: np.ndarray) -> np.ndarray:
    out = np.zeros((*p.shape[:-1], 3))
    out[..., : p.shape[-1]] = p
    return out


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1),
                                 np.sum(a * b, axis=-1)))


def ref_curve_curvature(c: kl.NurbsCurve, dt: float = 0.1, closed: bool = False) -> float:
    lo, hi = c.domain
    m = max(1, math.ceil((hi - lo) / dt - 1e-9))
    pts = _pad3(c.evaluate(np.linspace(lo, hi, m + 1)))
    d = np.diff(pts, axis=0)
    d = d[np.sum(d * d, axis=1) != 0]
    total = _angles(d[:-1], d[1:]).sum()
    if closed:
        total += _angles(d[-1], d[0])
    return float(total)


def ref_surface_grid(s: kl.NurbsSurface, tess: int = 5):
    (u0, u1), (v0, v1) = s.domain
    nsu = len(np.unique(s.knots_u)) - 1
    nsv = len(np.unique(s.knots_v)) - 1
    ug = np.linspace(u0, u1, tess * nsu + 1)
    vg = np.linspace(v0, v1, tess * nsv + 1)
    return ug, vg, _pad3(s.evaluate(ug, vg))


def ref_surface_curvature(s: kl.NurbsSurface, tess: int = 5) -> float:
    _, _, g = ref_surface_grid(s, tess)
    n = np.cross(g[1:, 1:] - g[:-1, :-1], g[:-1, 1:] - g[1:, :-1])
    return float(0.5 * (_angles(n[:-1], n[1:]).sum() + _angles(n[:, :-1], n[:, 1:]).sum()))


def _gauss_nodes(knots: np.ndarray, degree: int, n_gauss: int = 8):
    gx, gw = np.polynomial.legendre.leggauss(n_gauss)
    brk = np.unique(knots[degree: len(knots) - degree])
    a, b = brk[:-1], brk[1:]
    u = (0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * gx).ravel()
    w = (0.5 * (b - a)[:, None] * gw).ravel()
    return u, w


def ref_curve_integral(c: kl.NurbsCurve, metric: str) -> float:
    u, w = _gauss_nodes(c.knots, c.degree)
    d = c.derivatives(u, 2)
    c1, c2 = _pad3(d[1]), _pad3(d[2])
    s1 = np.sum(c1 * c1, axis=1)
    f = {
        "length": np.sqrt(s1),
        "approx_length": s1,
        "approx_curvature": np.sum(c2 * c2, axis=1),
        "elastic": np.sum(np.cross(c1, c2) ** 2, axis=1) / s1**2.5,
    }[metric]
    return float(np.sum(w * f))


def ref_surface_integral(s: kl.NurbsSurface, metric: str) -> float:
    u, wu = _gauss_nodes(s.knots_u, s.degree_u)
    v, wv = _gauss_nodes(s.knots_v, s.degree_v)
    Bu = [kl.design_matrix(s.knots_u, s.degree_u, u, k).toarray() for k in range(3)]
    Bv = [kl.design_matrix(s.knots_v, s.degree_v, v, k).toarray() for k in range(3)]
    H = s.homogeneous
    A = {(i, j): np.einsum("ai,ijc,bj->abc", Bu[i], H, Bv[j])
         for i, j in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))}
    w = {key: val[..., -1:] for key, val in A.items()}
    P = {key: val[..., :-1] for key, val in A.items()}
    S = P[0, 0] / w[0, 0]
    Su = (P[1, 0] - w[1, 0] * S) / w[0, 0]
    Sv = (P[0, 1] - w[0, 1] * S) / w[0, 0]
    if metric == "length":
        f = np.linalg.norm(np.cross(_pad3(Su), _pad3(Sv)), axis=-1)
    elif metric == "approx_length":
        f = np.sum(Su**2 + Sv**2, axis=-1)
    else:
        Suu = (P[2, 0] - 2 * w[1, 0] * Su - w[2, 0] * S) / w[0, 0]
        Svv = (P[0, 2] - 2 * w[0, 1] * Sv - w[0, 2] * S) / w[0, 0]
        Suv = (P[1, 1] - w[1, 0] * Sv - w[0, 1] * Su - w[1, 1] * S) / w[0, 0]
        f = np.sum(Suu**2 + 2 * Suv**2 + Svv**2, axis=-1)
    return float(np.einsum("a,b,ab->", wu, wv, f))


def ref_distance(shape, point) -> float:
    """Dense tessellation and a bounded 1-D/2-D local minimisation (SciPy)."""
    from scipy.optimize import minimize, minimize_scalar

    p = np.asarray(point, float)
    if isinstance(shape, kl.NurbsCurve):
        lo, hi = shape.domain
        u = np.linspace(lo, hi, 2001)
        i = int(np.argmin(np.linalg.norm(shape.evaluate(u) - p, axis=1)))
        a, b = u[max(i - 1, 0)], u[min(i + 1, len(u) - 1)]
        r = minimize_scalar(lambda t: np.linalg.norm(shape.evaluate(t)[0] - p),
                            bounds=(a, b), method="bounded", options={"xatol": 1e-12})
        return float(r.fun)
    (u0, u1), (v0, v1) = shape.domain
    ug, vg = np.linspace(u0, u1, 201), np.linspace(v0, v1, 201)
    d = np.linalg.norm(shape.evaluate(ug, vg) - p, axis=-1)
    i, j = np.unravel_index(int(np.argmin(d)), d.shape)
    r = minimize(lambda x: np.linalg.norm(shape.evaluate([x[0]], [x[1]])[0, 0] - p),
                 [ug[i], vg[j]], method="Nelder-Mead",
                 bounds=[(u0, u1), (v0, v1)], options={"xatol": 1e-12, "fatol": 1e-15})
    return float(r.fun)


def _moved(shape, seed: int):
    """The shape with its interior knots moved at random inside the +-0.45 box."""
    pr = FairingProblem(shape)
    x = pr.x0 + np.random.default_rng(seed).uniform(-0.45, 0.45, pr.ndim)
    return pr.shape_at(x)


# --------------------------------------------------------------------------------------------
# known geometry
# --------------------------------------------------------------------------------------------
S2 = math.sqrt(0.5)


def half_circle(r: float = 1.0) -> kl.NurbsCurve:
    p = r * np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0]], float)
    return kl.NurbsCurve(p, [1, S2, 1, S2, 1], [0, 0, 0, 1, 1, 2, 2, 2], degree=2)


def full_circle(r: float = 1.0) -> kl.NurbsCurve:
    p = r * np.array([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1],
                      [1, 0]], float)
    w = [1, S2, 1, S2, 1, S2, 1, S2, 1]
    return kl.NurbsCurve(p, w, [0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], degree=2)


def _end_loss(c: kl.NurbsCurve, dt: float) -> float:
    """Half the central angles of the first and last chords (the polyline's end loss)."""
    lo, hi = c.domain
    m = math.ceil((hi - lo) / dt - 1e-9)
    p = c.evaluate(np.linspace(lo, hi, m + 1))
    ang = lambda a, b: math.degrees(math.acos(np.clip(a @ b / (np.linalg.norm(a) *  # noqa: E731
                                                               np.linalg.norm(b)), -1, 1)))
    return 0.5 * (ang(p[0], p[1]) + ang(p[-2], p[-1]))


@pytest.mark.parametrize("dim", [1, 2, 3])
@pytest.mark.parametrize("degree", [1, 2, 3, 5])
def test_straight_line_has_zero_curvature(dim, degree):
    rng = np.random.default_rng(degree)
    t = np.sort(rng.uniform(0, 5, degree + 4))
    direction = np.arange(1.0, dim + 1.0)
    c = kl.NurbsCurve(t[:, None] * direction, weights=rng.uniform(0.5, 2, t.size),
                      degree=degree)
    assert energy(c) == pytest.approx(0.0, abs=1e-9)


@pytest.mark.parametrize("dt", [0.1, 0.05, 0.3])
def test_half_circle_is_180_less_the_end_loss(dt):
    c = half_circle(2.0)
    assert energy(c, dt=dt) == pytest.approx(180.0 - _end_loss(c, dt), abs=1e-9)
    assert 180.0 - _end_loss(c, dt) < 180.0


def test_full_circle_is_360():
    c = full_circle(1.5)
    assert energy(c, closed=True) == pytest.approx(360.0, abs=1e-9)
    assert energy(c) == pytest.approx(360.0 - _end_loss(c, 0.1), abs=1e-9)


def test_a_segments_length_is_exact():
    x = np.array([0.0, 0.3, 1.5, 2.0, 3.7, 4.0])
    c = kl.NurbsCurve(np.column_stack([x, 2 * x, -x]))
    exact = 4.0 * math.sqrt(6.0)
    assert energy(c, "length") == pytest.approx(exact, rel=1e-13)
    moved = c.with_interior_knots([0.8, 1.7])
    assert energy(moved, "length") == pytest.approx(exact, rel=1e-13)


def test_circle_length_and_elastic_energy():
    r = 1.7
    c = half_circle(r)
    assert energy(c, "length") == pytest.approx(math.pi * r, rel=1e-7)
    assert energy(c, "elastic") == pytest.approx(math.pi / r, rel=1e-7)


def test_distance_to_a_point_on_the_curve_is_zero():
    c = shapes.curve("wave")
    p = c.evaluate(2.345)[0]
    assert energy(c, "distance", point=p) == pytest.approx(0.0, abs=1e-9)
    assert energy(c, "distance", point=np.add(p, [0.0, 10.0])) > 9.0


def test_zero_length_chords_give_no_nan():
    # a constant first span: the first chords have zero length
    p = np.array([[0, 0], [0, 0], [0, 0], [0, 0], [1, 0], [2, 1], [3, 0]], float)
    c = kl.NurbsCurve(p)
    e = energy(c)
    assert np.isfinite(e)
    assert e == pytest.approx(ref_curve_curvature(c), abs=1e-9)
    # a fully degenerate curve and patch
    assert energy(kl.NurbsCurve(np.ones((5, 3)))) == 0.0
    assert energy(kl.NurbsSurface(np.ones((4, 4, 3)))) == 0.0
    for m in ("length", "approx_length", "approx_curvature", "elastic"):
        assert np.isfinite(energy(c, m))


def test_flat_patch_and_question_mark():
    x = np.linspace(0, 3, 5)
    X, Y = np.meshgrid(x, x, indexing="ij")
    flat = kl.NurbsSurface(np.stack([X, Y, 0 * X], -1))
    assert energy(flat) == pytest.approx(0.0, abs=1e-9)
    q = shapes.surface("question-mark")
    assert energy(q) > 100.0  # the profile bends (along u) ...
    # ... while every v-isoline is straight: only the u direction contributes
    _, _, g = ref_surface_grid(q)
    n = np.cross(g[1:, 1:] - g[:-1, :-1], g[:-1, 1:] - g[1:, :-1])
    assert _angles(n[:, :-1], n[:, 1:]).max() < 1e-6


# --------------------------------------------------------------------------------------------
# compiled == NumPy reference (1e-9)
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", shapes.CURVES)
@pytest.mark.parametrize("metric", ["curvature", "length", "approx_length", "approx_curvature",
                                    "elastic"])
def test_curve_metrics_match_numpy(name, metric):
    for seed in (0, 1):
        c = _moved(shapes.curve(name), seed)
        ref = (ref_curve_curvature(c) if metric == "curvature"
               else ref_curve_integral(c, metric))
        assert energy(c, metric) == pytest.approx(ref, rel=1e-9, abs=1e-9)


def test_curve_metrics_match_numpy_rational_3d_and_options():
    rng = np.random.default_rng(5)
    c = kl.NurbsCurve(rng.normal(size=(8, 3)), weights=rng.uniform(0.5, 2, 8), degree=4)
    assert energy(c, dt=0.07) == pytest.approx(ref_curve_curvature(c, 0.07), rel=1e-9)
    assert energy(c, closed=True) == pytest.approx(ref_curve_curvature(c, closed=True),
                                                   rel=1e-9)
    for m in ("length", "approx_length", "approx_curvature", "elastic"):
        assert energy(c, m) == pytest.approx(ref_curve_integral(c, m), rel=1e-9)


@pytest.mark.parametrize("name", shapes.SURFACES)
def test_surface_metrics_match_numpy(name):
    s = _moved(shapes.surface(name), 3)
    assert energy(s) == pytest.approx(ref_surface_curvature(s), rel=1e-9)
    assert energy(s, tessellation=3) == pytest.approx(ref_surface_curvature(s, 3), rel=1e-9)
    for m in ("length", "approx_length", "approx_curvature"):
        assert energy(s, m) == pytest.approx(ref_surface_integral(s, m), rel=1e-9)


def test_rational_surface_metrics_match_numpy():
    rng = np.random.default_rng(7)
    s = kl.NurbsSurface(rng.normal(size=(6, 5, 3)), rng.uniform(0.5, 2.0, (6, 5)),
                        degree_u=3, degree_v=2)
    assert energy(s) == pytest.approx(ref_surface_curvature(s), rel=1e-9)
    for m in ("length", "approx_length", "approx_curvature"):
        assert energy(s, m) == pytest.approx(ref_surface_integral(s, m), rel=1e-9)


@pytest.mark.parametrize("which", ["curve", "surface"])
def test_distance_matches_a_dense_reference(which):
    shp = _moved(shapes.curve("helix") if which == "curve" else shapes.surface("terrain"), 2)
    for point in ([0.3, -0.2, 1.0], [2.0, 2.5, 3.0]):
        assert energy(shp, "distance", point=point) == pytest.approx(
            ref_distance(shp, point), abs=1e-9)


def test_problem_energy_batch_matches_energy():
    pr = FairingProblem(shapes.surface("gauss"))
    X = pr.x0 + np.random.default_rng(0).uniform(-0.5, 0.5, (6, pr.ndim))
    X[0, 0] = 99.0  # out of the box
    got = pr.energy_batch(X)
    assert got[0] == np.inf and not pr.in_bounds(X[0])
    for row, e in zip(X[1:], got[1:], strict=True):
        assert e == energy(pr.shape_at(row))
        assert e == pr.energy(row)


def test_callable_metric():
    c = shapes.curve("gauss")
    assert energy(c, lambda s: float(s.knots.sum())) == float(c.knots.sum())
    with pytest.raises(ValueError, match="NaN"):
        energy(c, lambda s: float("nan"))
    assert energy(c, lambda s: math.inf) == math.inf  # inf rejects the knots
    assert energy(c, lambda s: np.float64(2.5)) == 2.5


@pytest.mark.parametrize("bad", ["x", "3", True, np.bool_(False), None, [1.0], 1 + 2j],
                         ids=repr)
def test_callable_metric_must_return_a_real_number(bad):
    with pytest.raises(TypeError, match="the value of the metric callable must be a number"):
        energy(shapes.curve("gauss"), lambda s: bad)


def test_callable_metric_minus_inf_is_refused():
    with pytest.raises(ValueError, match=r"returned -inf .*finite number \(or \+inf to reject"):
        energy(shapes.curve("gauss"), lambda s: -math.inf)
    with pytest.raises(ValueError, match="-inf"):
        kl.fair(shapes.curve("gauss"), metric=lambda s: -math.inf, t0=1.0, cooling=0.5)


def test_tessellation_size_limit_is_a_value_error():
    from knotlab.fairing.energy import MAX_POINTS

    with pytest.raises(ValueError, match=rf"dt=1e-09 gives .* at most MAX_POINTS={MAX_POINTS}"):
        energy(shapes.curve("wave"), dt=1e-9)
    with pytest.raises(ValueError, match=rf"tessellation=100000 .* MAX_POINTS={MAX_POINTS}"):
        energy(shapes.surface("gauss"), tessellation=100000)
    with pytest.raises(TypeError, match="tessellation must be an integer"):
        energy(shapes.surface("gauss"), tessellation=1e5)
    with pytest.raises(ValueError, match="n_gauss must lie in"):
        energy(shapes.curve("wave"), "length", n_gauss=10**5)
    assert np.isfinite(energy(shapes.curve("wave"), dt=1e-3))


# --------------------------------------------------------------------------------------------
# bad input
# --------------------------------------------------------------------------------------------
def test_bad_input():
    c = shapes.curve("wave")
    s = shapes.surface("gauss")
    with pytest.raises(ValueError, match="valid metrics: " + ", ".join(METRICS)):
        energy(c, "wiggle")
    with pytest.raises(ValueError, match="curves only"):
        energy(s, "elastic")
    with pytest.raises(TypeError, match="unknown option 'tessellation'"):
        energy(c, tessellation=3)
    with pytest.raises(TypeError, match="unknown option 'dt'"):
        energy(s, dt=0.1)
    with pytest.raises(ValueError, match="needs point"):
        energy(c, "distance")
    with pytest.raises(ValueError, match="point must be 2"):
        energy(c, "distance", point=[1, 2, 3])
    with pytest.raises(ValueError, match="dt must be > 0"):
        energy(c, dt=0.0)
    with pytest.raises(ValueError, match="tessellation"):
        energy(s, tessellation=-1)
    with pytest.raises(TypeError, match="NurbsCurve or NurbsSurface"):
        energy(np.zeros((4, 2)))
    with pytest.raises(ValueError, match="dim=4"):
        energy(kl.NurbsCurve(np.zeros((4, 4))))
    for surface_metric in SURFACE_METRICS:
        kw = {"point": [0, 0, 0]} if surface_metric == "distance" else {}
        assert np.isfinite(energy(s, surface_metric, **kw))


# --------------------------------------------------------------------------------------------
# invariance under t -> a t + b (issue 12): every metric, curves and patches, non-uniform knots
# --------------------------------------------------------------------------------------------
def _remap_curve(c: kl.NurbsCurve, a: float, b: float) -> kl.NurbsCurve:
    return c.with_knots(a * np.asarray(c.knots) + b)


def _remap_surface(s: kl.NurbsSurface, a: float, b: float, c: float, d: float) -> kl.NurbsSurface:
    return s.with_knots(a * np.asarray(s.knots_u) + b, c * np.asarray(s.knots_v) + d)


SCALES = st.floats(-2.0, 2.0).map(lambda e: 10.0**e)  # a in [0.01, 100], log-uniform
SHIFTS = st.floats(-100.0, 100.0)


def _random_curve(seed: int, degree: int, dim: int) -> kl.NurbsCurve:
    rng = np.random.default_rng(seed)
    n = degree + 2 + int(rng.integers(1, 6))
    t = np.cumsum(rng.uniform(0.2, 3.0, n - degree))  # chord-length-like spans
    knots = np.r_[np.zeros(degree + 1), t[:-1], np.full(degree + 1, t[-1])]
    return kl.NurbsCurve(rng.normal(size=(n, dim)), rng.uniform(0.5, 2.0, n), knots, degree)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), degree=st.integers(1, 5), dim=st.integers(1, 3),
       metric=st.sampled_from(METRICS), closed=st.booleans(), a=SCALES, b=SHIFTS)
def test_curve_energies_are_invariant_under_affine_knot_maps(seed, degree, dim, metric, closed,
                                                             a, b):
    c = _random_curve(seed, degree, dim)
    opts = {}
    if metric == "curvature":
        opts["closed"] = closed
    if metric == "distance":
        opts["point"] = np.random.default_rng(seed + 1).normal(size=dim)
    e = energy(c, metric, **opts)
    e2 = energy(_remap_curve(c, a, b), metric, **opts)
    assert e2 == pytest.approx(e, rel=1e-9, abs=1e-12)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**31), degrees=st.sampled_from([(3, 3), (2, 3), (1, 2)]),
       metric=st.sampled_from(SURFACE_METRICS), a=SCALES, b=SHIFTS, c=SCALES, d=SHIFTS)
def test_surface_energies_are_invariant_under_affine_knot_maps(seed, degrees, metric, a, b, c,
                                                               d):
    rng = np.random.default_rng(seed)
    du, dv = degrees
    nu, nv = du + 1 + int(rng.integers(1, 4)), dv + 1 + int(rng.integers(1, 4))

    def kv(n, p):
        t = np.cumsum(rng.uniform(0.3, 2.0, n - p))
        return np.r_[np.zeros(p + 1), t[:-1], np.full(p + 1, t[-1])]

    X, Y = np.meshgrid(np.arange(nu, dtype=float), np.arange(nv, dtype=float), indexing="ij")
    P = np.stack([X, Y, rng.normal(0, 0.7, X.shape)], -1)
    s = kl.NurbsSurface(P, rng.uniform(0.5, 2.0, (nu, nv)), kv(nu, du), kv(nv, dv), du, dv)
    centre = np.array([nu / 2, nv / 2, 0.0])
    opts = {"point": rng.normal(size=3) + centre} if metric == "distance" else {}
    opts.update({"tessellation": 3} if metric in ("curvature", "distance") else {})
    e = energy(s, metric, **opts)
    e2 = energy(_remap_surface(s, a, b, c, d), metric, **opts)
    assert e2 == pytest.approx(e, rel=1e-9, abs=1e-12)


def test_the_issues_remapped_wave():
    # issue 12's table: on main x0.01 gave 0.0, x100 412.02, /6 271.43, x2.5+7 408.26
    wave = shapes.curve("wave")
    e = energy(wave)
    assert e == pytest.approx(400.5763778715848, rel=1e-12)  # the unit-knot value is kept
    for a, b in ((0.01, 0.0), (100.0, 0.0), (1 / 6, 0.0), (2.5, 7.0)):
        assert energy(_remap_curve(wave, a, b)) == pytest.approx(e, rel=1e-9)


def test_normalised_integrals_keep_their_unit_knot_values():
    # on unit-spaced knots h = 1: the normalised integrals are the plain ones
    c = shapes.curve("wave")
    assert energy(c, "approx_length") == pytest.approx(ref_curve_integral(c, "approx_length"),
                                                       rel=1e-12)
    assert energy(c, "approx_curvature") == pytest.approx(
        ref_curve_integral(c, "approx_curvature"), rel=1e-12)
    # and scale as h, h**3 in the raw parameter
    g = _remap_curve(c, 3.0, 1.0)
    assert ref_curve_integral(g, "approx_length") * 3.0 == pytest.approx(
        energy(g, "approx_length"), rel=1e-12)
    assert ref_curve_integral(g, "approx_curvature") * 27.0 == pytest.approx(
        energy(g, "approx_curvature"), rel=1e-12)
