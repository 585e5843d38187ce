"""Curvature of curves and patches against closed forms, finite differences and OpenNURBS."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab.geometry import curvature as C
from knotlab.io import rhino as R
from tests._nurbs_cases import random_curve, random_surface, span_midpoints

R2 = np.sqrt(0.5)
UNIT_CIRCLE = ([[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]],
               [1, R2, 1, R2, 1, R2, 1, R2, 1])


def circle(radius=1.0, center=(0.0, 0.0), scale=1.0, shift=0.0, dim=2, rotation=None):
    """The 9-point rational quadratic circle, counter-clockwise, knots ``scale*t + shift``."""
    p, w = UNIT_CIRCLE
    p = np.asarray(p, float) * radius
    if dim == 3:
        p = np.column_stack([p, np.zeros(len(p))]) @ (np.eye(3) if rotation is None
                                                       else rotation).T
    p = p + np.asarray(center, float)
    t = np.array([0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4], float) * scale + shift
    return kl.NurbsCurve(p, w, t, degree=2)


def rotation(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q


def revolve(profile_xz, profile_w, profile_knots, degree):
    """A surface of revolution about z: the circle (u, rational quadratic) times a profile in
    the xz-plane (v); control point (c_i.x * q_j.x, c_i.y * q_j.x, q_j.z), weight v_i w_j."""
    cp, cw = UNIT_CIRCLE
    cp, cw = np.asarray(cp, float), np.asarray(cw, float)
    q = np.asarray(profile_xz, float)
    pts = np.empty((len(cp), len(q), 3))
    pts[..., 0] = cp[:, None, 0] * q[None, :, 0]
    pts[..., 1] = cp[:, None, 1] * q[None, :, 0]
    pts[..., 2] = q[None, :, 1]
    w = cw[:, None] * np.asarray(profile_w, float)[None, :]
    ku = [0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4]
    return kl.NurbsSurface(pts, w, ku, profile_knots, 2, degree)


def sphere(r):
    """Sphere of radius r (the profile: the rational quadratic half circle from -z to +z)."""
    return revolve([[0, -r], [r, -r], [r, 0], [r, r], [0, r]], [1, R2, 1, R2, 1],
                   [0, 0, 0, 1, 1, 2, 2, 2], 2)


def cylinder(r, h):
    return revolve([[r, 0], [r, h]], [1, 1], [0, 0, 1, 1], 1)


def inner_grid(surface, n=9, margin=0.05):
    """The whole u range; v away from the poles of a sphere by ``margin`` of its range."""
    (u0, u1), (v0, v1) = surface.domain
    dv = (v1 - v0) * margin
    return np.linspace(u0, u1, n), np.linspace(v0 + dv, v1 - dv, n)


# --------------------------------------------------------------------------------------------
# curves: closed forms
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("radius", "scale", "shift"), [(1.0, 1.0, 0.0), (3.5, 0.01, 7.0),
                                                       (0.02, 250.0, -3.0)])
def test_circle_curvature_is_one_over_r_whatever_the_knots(radius, scale, shift):
    c = circle(radius, (2.0, -1.0), scale, shift)
    u = np.linspace(*c.domain, 201)
    np.testing.assert_allclose(C.curvature(c, u), 1 / radius, rtol=1e-12)  # CCW: positive
    np.testing.assert_allclose(C.curvature(c, u, signed=False), 1 / radius, rtol=1e-12)
    k = C.curvature_vector(c, u)
    # P + K / |K|^2 is the centre of curvature
    centre = c.evaluate(u) + k / np.sum(k * k, axis=1, keepdims=True)
    np.testing.assert_allclose(centre, np.broadcast_to([2.0, -1.0], centre.shape),
                               atol=1e-12 * max(radius, 1))
    assert C.arc_length(c, [c.domain[1]])[0] == pytest.approx(2 * np.pi * radius, rel=1e-12)
    # reversed orientation: the sign flips
    rev = kl.NurbsCurve(c.control_points[::-1], c.weights[::-1], c.knots, 2)
    np.testing.assert_allclose(C.curvature(rev, u), -1 / radius, rtol=1e-12)


def test_circle_in_a_tilted_plane():
    rng = np.random.default_rng(3)
    c = circle(2.0, (1.0, 2.0, 3.0), dim=3, rotation=rotation(rng))
    u = np.linspace(*c.domain, 101)
    np.testing.assert_allclose(C.curvature(c, u), 0.5, rtol=1e-12)
    with pytest.raises(ValueError, match="signed curvature needs a planar curve"):
        C.curvature(c, u, signed=True)
    cb = C.comb(c)
    # teeth on the convex side: the tips lie at radius r + scale / r from the centre
    np.testing.assert_allclose(np.linalg.norm(cb.tips - [1.0, 2.0, 3.0], axis=1),
                               2.0 + cb.scale / 2.0, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(cb.normals, axis=1), 1.0, rtol=1e-12)


def test_scalar_function_is_taken_as_its_graph():
    f = kl.NurbsCurve([0.0, 0.0, 1.0], knots=[0, 0, 0, 1, 1, 1], degree=2)  # f(t) = t^2
    t = np.linspace(0, 1, 41)
    np.testing.assert_allclose(C.curvature(f, t), 2 / (1 + 4 * t * t) ** 1.5, rtol=1e-12)
    exact = 0.5 * np.sqrt(5) + 0.25 * np.arcsinh(2)  # length of y = x^2 on [0, 1]
    assert C.arc_length(f, [1.0])[0] == pytest.approx(exact, rel=1e-12)
    cb = C.comb(f, per_span=10)
    assert cb.points.shape == (11, 2)
    np.testing.assert_allclose(cb.points, np.column_stack([t[::4], t[::4] ** 2]), atol=1e-15)


def test_arc_length_of_a_straight_line_with_uneven_speed():
    # collinear control points at uneven spacing: the speed varies, the length is exact
    x = np.array([0.0, 0.1, 0.5, 1.7, 2.0, 3.0])
    c = kl.NurbsCurve(np.column_stack([x, 2 * x]), [1, 2, 0.5, 1, 3, 1],
                      [0, 0, 0, 0, 0.2, 1.7, 3, 3, 3, 3])
    u = np.array([3.0, 0.0, 1.1, 0.2])
    s = C.arc_length(c, u)
    np.testing.assert_allclose(s, np.linalg.norm(c.evaluate(u) - c.evaluate([0.0]), axis=1),
                               rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(C.curvature(c, np.linspace(0, 3, 31), signed=False), 0.0,
                               atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_arc_length_against_a_fine_polyline(seed):
    rng = np.random.default_rng(seed)
    c = random_curve(rng, 3, dim=3)
    u = np.linspace(*c.domain, 200_001)
    pts = c.evaluate(u)
    poly = np.concatenate([[0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    sel = np.arange(0, u.size, 20_000)
    np.testing.assert_allclose(C.arc_length(c, u[sel]), poly[sel], rtol=1e-8, atol=1e-12)


def test_profile_and_comb_shapes_and_scale():
    c = kl.shapes.curve("wave")
    u, s, kappa = C.curvature_profile(c, per_span=8)
    n_spans = np.unique(c.knots).size - 1
    assert u.shape == s.shape == kappa.shape == (8 * n_spans + 1,)
    assert np.all(np.diff(s) > 0) and s[0] == 0.0
    assert set(c.knots).issubset(set(u))
    cb = C.comb(c, per_span=8)
    size = np.linalg.norm(np.ptp(c.control_points, axis=0))
    assert np.max(np.linalg.norm(cb.tips - cb.points, axis=1)) == pytest.approx(0.2 * size)
    np.testing.assert_allclose(np.linalg.norm(cb.tips - cb.points, axis=1),
                               cb.scale * np.abs(cb.curvature), rtol=1e-12)
    tangent = c.derivative(cb.u)
    np.testing.assert_allclose(np.sum(tangent * cb.normals, axis=1), 0.0, atol=1e-12)
    fixed = C.comb(c, scale=0.5)
    assert fixed.scale == 0.5
    for bad, exc in (("1", TypeError), (-1.0, ValueError), (0.0, ValueError)):
        with pytest.raises(exc, match="scale"):
            C.comb(c, scale=bad)
    with pytest.raises(ValueError, match="per_span"):
        C.comb(c, per_span=0)
    with pytest.raises(TypeError, match="curve must be a NurbsCurve"):
        C.curvature(kl.shapes.surface("gauss"), [0.0])


def test_curvature_is_invariant_under_knot_rescaling():
    rng = np.random.default_rng(7)
    c = random_curve(rng, 3, dim=2)
    d = c.with_knots(c.knots * 40.0 - 3.0)
    u = span_midpoints(c.knots, c.degree)
    np.testing.assert_allclose(C.curvature(d, u * 40.0 - 3.0), C.curvature(c, u), rtol=1e-10)
    np.testing.assert_allclose(C.arc_length(d, u * 40.0 - 3.0), C.arc_length(c, u),
                               rtol=1e-12)


# --------------------------------------------------------------------------------------------
# curves: OpenNURBS' CurvatureAt
# --------------------------------------------------------------------------------------------
def chord_knots(points, degree):
    """Clamped knots by de Boor's averaging of the chord-length parameters of ``points``."""
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    t = np.concatenate([[0], np.cumsum(d)]) / d.sum()
    n = len(points)
    inner = [t[j:j + degree].mean() for j in range(1, n - degree)]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), degree=st.integers(1, 5), rational=st.booleans(),
       size=st.sampled_from([1e-3, 1.0, 1e3]))
def test_curvature_agrees_with_opennurbs(seed, degree, rational, size):
    rng = np.random.default_rng(seed)
    n = degree + 1 + int(rng.integers(1, 6))
    p = rng.normal(size=(n, 3)) * size + rng.normal(size=3) * size
    w = rng.uniform(0.3, 3.0, n) if rational else None
    c = kl.NurbsCurve(p, w, chord_knots(p, degree) * 7.0 + 2.0, degree)
    geom = R._new_geometry(c, "c")
    u = np.linspace(*c.domain, 23)
    if degree > 1:
        u = span_midpoints(c.knots, degree)
    ours = C.curvature_vector(c, u)
    theirs = np.array([[k.X, k.Y, k.Z] for k in (geom.CurvatureAt(float(t)) for t in u)])
    scale = max(np.max(np.linalg.norm(ours, axis=1)), 1.0 / size)
    np.testing.assert_allclose(theirs, ours, atol=1e-9 * scale, rtol=0)


# --------------------------------------------------------------------------------------------
# surfaces
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("radius", [1.0, 0.3, 40.0])
def test_sphere_mean_and_gaussian_curvature_are_exact(radius):
    s = sphere(radius)
    u, v = inner_grid(s)
    sc = C.surface_curvature(s, u, v)
    np.testing.assert_allclose(np.linalg.norm(sc.points, axis=-1), radius, rtol=1e-13)
    # the normal Su x Sv points out here: H = -1/r
    out = np.sum(sc.normals * sc.points, axis=-1) / radius
    np.testing.assert_allclose(np.abs(out), 1.0, rtol=1e-12)
    np.testing.assert_allclose(sc.mean * np.sign(out), -1 / radius, rtol=1e-10)
    np.testing.assert_allclose(sc.gaussian, 1 / radius**2, rtol=1e-10)
    np.testing.assert_allclose(sc.k1, sc.k2, atol=1e-6 / radius)


@pytest.mark.parametrize(("radius", "height"), [(1.0, 2.0), (5.0, 0.1)])
def test_cylinder_mean_and_gaussian_curvature_are_exact(radius, height):
    s = cylinder(radius, height)
    u, v = inner_grid(s, margin=0.0)
    sc = C.surface_curvature(s, u, v)
    out = np.sign(np.sum(sc.normals[..., :2] * sc.points[..., :2], axis=-1))
    np.testing.assert_allclose(sc.mean * out, -0.5 / radius, rtol=1e-11)
    np.testing.assert_allclose(sc.gaussian, 0.0, atol=1e-12 / radius**2)
    np.testing.assert_allclose(np.maximum(np.abs(sc.k1), np.abs(sc.k2)), 1 / radius,
                               rtol=1e-11)


def test_height_field_curvature_closed_form():
    # z = u^2 + 2 v^2 on [0, 1]^2 as a biquadratic B-spline: c_ij = a_i + 2 a_j, a = (0, 0, 1)
    a = np.array([0.0, 0.0, 1.0])
    z = a[:, None] + 2 * a[None, :]
    s = kl.NurbsSurface(z[..., None], knots_u=[0, 0, 0, 1, 1, 1], knots_v=[0, 0, 0, 1, 1, 1],
                        degree_u=2, degree_v=2)
    u = np.linspace(0, 1, 7)
    v = np.linspace(0, 1, 5)
    sc = C.surface_curvature(s, u, v)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    fx, fy, fxx, fyy = 2 * uu, 4 * vv, 2.0, 4.0
    g = 1 + fx**2 + fy**2
    np.testing.assert_allclose(sc.gaussian, fxx * fyy / g**2, rtol=1e-12)
    np.testing.assert_allclose(sc.mean, ((1 + fy**2) * fxx + (1 + fx**2) * fyy) / (2 * g**1.5),
                               rtol=1e-12)
    np.testing.assert_allclose(sc.points[..., 2], uu**2 + 2 * vv**2, atol=1e-15)


@pytest.mark.parametrize("seed", range(3))
def test_second_derivatives_against_first_derivatives_and_differences(seed):
    rng = np.random.default_rng(seed)
    s = random_surface(rng, 3, 2)
    u = span_midpoints(s.knots_u, s.degree_u)[:6]
    v = span_midpoints(s.knots_v, s.degree_v)[:5]
    d = C.surface_derivatives2(s, u, v)
    p, su, sv = s.derivatives(u, v)
    np.testing.assert_allclose(d["S"], p, atol=1e-12)
    np.testing.assert_allclose(d["Su"], su, atol=1e-11)
    np.testing.assert_allclose(d["Sv"], sv, atol=1e-11)
    h = 1e-6
    for key, (du, dv) in (("Suu", (h, 0)), ("Suv", (0, h)), ("Svv", (0, h))):
        first = "Su" if key in ("Suu", "Suv") else "Sv"
        hi = C.surface_derivatives2(s, u + du, v + dv)[first]
        lo = C.surface_derivatives2(s, u - du, v - dv)[first]
        np.testing.assert_allclose(d[key], (hi - lo) / (2 * h), rtol=1e-5, atol=1e-5)


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rational=st.booleans())
def test_surface_normals_agree_with_opennurbs(seed, rational):
    rng = np.random.default_rng(seed)
    du, dv = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    s = random_surface(rng, du, dv)
    if not rational:
        s = kl.NurbsSurface(s.control_points, None, s.knots_u, s.knots_v, du, dv)
    geom = R._new_geometry(s, "s")
    u = span_midpoints(s.knots_u, du)[:4]
    v = span_midpoints(s.knots_v, dv)[:4]
    sc = C.surface_curvature(s, u, v)
    for i, a in enumerate(u):
        for j, b in enumerate(v):
            n = geom.NormalAt(float(a), float(b))
            np.testing.assert_allclose([n.X, n.Y, n.Z], sc.normals[i, j], atol=1e-9)


def test_zebra_stripes():
    s = sphere(1.0)
    u, v = inner_grid(s, 41)
    sc = C.surface_curvature(s, u, v)
    phase, stripe = C.zebra(sc.normals, stripes=8)
    assert set(np.unique(stripe)) == {0.0, 1.0}
    assert phase.shape == stripe.shape == sc.mean.shape
    # where the normal faces the eye the ray comes straight back: angle 0 around the axis
    view = np.array([1.0, 1.0, 1.0]) / np.sqrt(3)
    ph, st_ = C.zebra(view[None, :])
    assert ph[0] == pytest.approx(0.0, abs=1e-15) and st_[0] == 1.0
    # a plane reflects one ray: one stripe value
    _, flat = C.zebra(np.tile([0.0, 0.0, 1.0], (5, 5, 1)))
    assert np.ptp(flat) == 0
    with pytest.raises(ValueError, match="axis must not be parallel to view"):
        C.zebra(sc.normals, view=(0, 0, 2), axis=(0, 0, 1))
    with pytest.raises(ValueError, match="view must be a non-zero finite 3-vector"):
        C.zebra(sc.normals, view=(0, 0, 0))
    with pytest.raises(TypeError, match="stripes must be an integer"):
        C.zebra(sc.normals, stripes=2.5)


def test_surface_input_checks():
    with pytest.raises(TypeError, match="surface must be a NurbsSurface"):
        C.surface_curvature(kl.shapes.curve("wave"), [0.0], [0.0])
    flat = kl.NurbsSurface(np.zeros((4, 4, 2)) + np.arange(4)[:, None, None])
    with pytest.raises(ValueError, match="dim=2"):
        C.surface_curvature(flat, [0.0], [0.0])
    with pytest.raises(ValueError, match="u must lie in the domain"):
        C.surface_curvature(kl.shapes.surface("gauss"), [-1.0], [0.0])
