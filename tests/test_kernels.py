"""knotlab._kernels: the compiled kernels agree with the sparse design-matrix path."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from knotlab.geometry import _kernels as K
from knotlab.geometry.nurbs import NurbsCurve, NurbsSurface, design_matrix

from _nurbs_cases import (  # isort: skip
    DEGREES,
    clamped_knots,
    params_with_knots,
    random_curve,
    random_surface,
    rational_sparse,
)


def reference_span(t: np.ndarray, degree: int, u: float) -> int:
    """Largest ``i`` in ``[degree, n_basis)`` with ``t[i] <= u < t[i+1]`` (right end: last
    non-empty span)."""
    n_basis = len(t) - degree - 1
    nonempty = [i for i in range(degree, n_basis) if t[i] < t[i + 1]]
    for i in nonempty:
        if t[i] <= u < t[i + 1]:
            return i
    return nonempty[-1]


@pytest.mark.parametrize("degree", DEGREES)
def test_find_span(degree):
    rng = np.random.default_rng(degree)
    for repeat in (False, True):
        t = clamped_knots(rng, 2 * degree + 5, degree, repeat)
        for x in params_with_knots(t, degree, 37):
            assert K.find_span(t, degree, x) == reference_span(t, degree, x)
    # unclamped knots with a repeated knot at the right end of the domain
    t = np.array([0, 1, 2, 3, 4, 5, 5, 6, 7, 8.0])
    for x in (3.0, 3.5, 4.0, 4.999, 5.0):
        assert K.find_span(t, 3, x) == reference_span(t, 3, x) == (3 if x < 4 else 4)


@pytest.mark.parametrize("degree", DEGREES)
def test_basis_funs_equals_basis_ders(degree):
    rng = np.random.default_rng(20 + degree)
    t = clamped_knots(rng, degree + 6, degree, True)
    out = np.empty(degree + 1)
    work = np.empty((2, degree + 1))
    ders = np.empty((3, degree + 1))
    for x in params_with_knots(t, degree, 29):
        s = K.find_span(t, degree, x)
        K.basis_funs(t, degree, s, x, out, work)
        K.basis_ders(t, degree, s, x, 2, ders)
        np.testing.assert_allclose(out, ders[0], rtol=0, atol=1e-15)
    spans, vals = K.basis_ders_batch(t, degree, params_with_knots(t, degree, 29), 2)
    assert vals.shape == (3, spans.size, degree + 1)


@pytest.mark.parametrize("repeat", [False, True], ids=["simple", "repeated"])
@pytest.mark.parametrize("degree", DEGREES)
def test_curve_points_matches_design_matrix(degree, repeat):
    rng = np.random.default_rng(40 + degree + 10 * repeat)
    c = random_curve(rng, degree, dim=3, repeat=repeat)
    u = params_with_knots(c.knots, degree, 73)
    out = np.empty((u.size, 3))
    K.curve_points(c.knots, degree, c.homogeneous, u, out)
    hom = design_matrix(c.knots, degree, u) @ c.homogeneous
    np.testing.assert_allclose(out, hom[:, :3] / hom[:, 3:], rtol=0, atol=1e-12)


@pytest.mark.parametrize("nder", [0, 1, 2, 3])
@pytest.mark.parametrize("degree", DEGREES)
def test_curve_ders_matches_design_matrix(degree, nder):
    rng = np.random.default_rng(60 + degree + 10 * nder)
    c = random_curve(rng, degree, repeat=True)
    u = params_with_knots(c.knots, degree, 41)
    out = np.empty((nder + 1, u.size, 2))
    K.curve_ders(c.knots, degree, c.homogeneous, u, nder, out)
    ref = rational_sparse(c.knots, degree, c.homogeneous, u, min(nder, 2))
    for k in range(min(nder, 2) + 1):
        scale = max(1.0, np.abs(ref[k]).max())
        np.testing.assert_allclose(out[k], ref[k], rtol=0, atol=1e-12 * scale)
    if nder == 3 and degree >= 3:
        # third derivative against a central difference of the second
        mids = np.linspace(*c.domain, 7)[1:-1] + 1e-3
        mids = mids[np.abs(mids[:, None] - c.knots[None, :]).min(axis=1) > 1e-2]
        h = 1e-5
        d = c.derivatives(mids, 3)
        fd = (c.derivative(mids + h, 2) - c.derivative(mids - h, 2)) / (2 * h)
        np.testing.assert_allclose(d[3], fd, rtol=1e-4, atol=1e-4 * max(1, np.abs(d[3]).max()))


def surface_sparse(s: NurbsSurface, u, v, du=0, dv=0):
    """Homogeneous ``Bu @ Pw @ Bv^T`` per coordinate: ``(len(u), len(v), dim + 1)``."""
    bu = design_matrix(s.knots_u, s.degree_u, u, du).toarray()
    bv = design_matrix(s.knots_v, s.degree_v, v, dv).toarray()
    pw = s.homogeneous
    return np.stack([bu @ pw[:, :, c] @ bv.T for c in range(pw.shape[2])], axis=-1)


@pytest.mark.parametrize("degrees", [(1, 1), (1, 3), (2, 2), (3, 3), (4, 2), (5, 5)])
def test_surface_kernels_match_design_matrices(degrees):
    rng = np.random.default_rng(80 + 10 * degrees[0] + degrees[1])
    s = random_surface(rng, *degrees)
    (u0, u1), (v0, v1) = s.domain
    u = np.unique(np.r_[np.linspace(u0, u1, 13), s.knots_u[s.degree_u : -s.degree_u]])
    v = np.unique(np.r_[np.linspace(v0, v1, 11), s.knots_v[s.degree_v : -s.degree_v]])
    out = np.empty((u.size, v.size, 3))
    K.surface_points(s.knots_u, s.degree_u, s.knots_v, s.degree_v, s.homogeneous, u, v, out)
    h = surface_sparse(s, u, v)
    pt = h[..., :3] / h[..., 3:]
    np.testing.assert_allclose(out, pt, rtol=0, atol=1e-12)
    ders = np.empty((3, u.size, v.size, 3))
    K.surface_ders1(s.knots_u, s.degree_u, s.knots_v, s.degree_v, s.homogeneous, u, v, ders)
    np.testing.assert_allclose(ders[0], pt, rtol=0, atol=1e-12)
    for q, (a, b) in ((1, (1, 0)), (2, (0, 1))):
        hd = surface_sparse(s, u, v, a, b)
        ref = (hd[..., :3] - hd[..., 3:] * pt) / h[..., 3:]
        np.testing.assert_allclose(ders[q], ref, rtol=0, atol=1e-12 * max(1, np.abs(ref).max()))


@settings(max_examples=50, deadline=None)
@given(
    st.integers(1, 5),
    st.integers(0, 2**32 - 1),
    st.lists(st.floats(0, 1), min_size=1, max_size=30),
)
def test_random_curves_compiled_equals_sparse(degree, seed, fractions):
    rng = np.random.default_rng(seed)
    c = random_curve(rng, degree, repeat=bool(seed % 2))
    lo, hi = c.domain
    u = np.clip(lo + (hi - lo) * np.array(fractions), lo, hi)
    hom = design_matrix(c.knots, degree, u) @ c.homogeneous
    np.testing.assert_allclose(c.evaluate(u), hom[:, :-1] / hom[:, -1:], rtol=0, atol=1e-12)


def test_cubic_fast_path_equals_generic_basis():
    """curve_points has an unrolled degree-3 path; it must equal the generic basis loop."""
    rng = np.random.default_rng(5)
    c = random_curve(rng, 3, n_basis=12, dim=2, repeat=True)
    u = np.sort(rng.uniform(*c.domain, 500))
    out = np.empty((u.size, 2))
    K.curve_points(c.knots, 3, c.homogeneous, u, out)
    nb = np.empty(4)
    work = np.empty((2, 4))
    ref = np.empty_like(out)
    for i, x in enumerate(u):
        s = K.find_span(c.knots, 3, x)
        K.basis_funs(c.knots, 3, s, x, nb, work)
        acc = nb @ c.homogeneous[s - 3 : s + 1]
        ref[i] = acc[:2] / acc[2]
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-14)


def test_check_params():
    u = np.array([0.0, 1.0, 3.0])
    assert K.check_params(u, 0.0, 3.0, 1e-12) == -1
    assert K.check_params(np.array([0.0, 3.0 + 1e-13]), 0.0, 3.0, 1e-12) == -2
    assert K.check_params(np.array([0.0, 1.0, 3.1]), 0.0, 3.0, 1e-12) == 2
    assert K.check_params(np.array([np.nan, 1.0]), 0.0, 3.0, 1e-12) == 0
    assert K.check_params(np.array([1.0, -np.inf]), 0.0, 3.0, 1e-12) == 1
    assert K.check_params(np.empty(0), 0.0, 3.0, 1e-12) == -1


def test_trusted_path_equals_checked():
    rng = np.random.default_rng(9)
    c = random_curve(rng, 3)
    d = NurbsCurve._trusted(c.control_points, c.weights, c.knots, 3)
    u = np.linspace(*c.domain, 17)
    np.testing.assert_array_equal(d.evaluate(u), c.evaluate(u))
    assert d.domain == c.domain and d == c


@pytest.mark.parametrize("degree", [2, 3])
def test_curve_points_checked(degree):
    rng = np.random.default_rng(12 + degree)
    c = random_curve(rng, degree)
    lo, hi = c.domain
    u = np.linspace(lo, hi, 9)
    ref = np.empty((9, 2))
    K.curve_points(c.knots, degree, c.homogeneous, u, ref)
    out = np.empty((9, 2))
    assert K.curve_points_checked(c.knots, degree, c.homogeneous, u, lo, hi, 1e-12, out) == -1
    np.testing.assert_array_equal(out, ref)
    # within tol: evaluated at the end itself
    v = u.copy()
    v[0], v[-1] = lo - 1e-13, hi + 1e-13
    assert K.curve_points_checked(c.knots, degree, c.homogeneous, v, lo, hi, 1e-12, out) == -1
    np.testing.assert_array_equal(out, ref)
    np.testing.assert_array_equal(v[1:-1], u[1:-1])  # the input is not modified
    for i, bad in ((4, np.nan), (8, hi + 1e-6), (0, -np.inf)):
        w = u.copy()
        w[i] = bad
        assert K.curve_points_checked(c.knots, degree, c.homogeneous, w, lo, hi, 1e-12, out) == i


def test_surface_subgrids_and_empty():
    """The v-contraction covers only the rows the u parameters touch: sub-grids must agree."""
    rng = np.random.default_rng(31)
    s = random_surface(rng, 3, 2, nu=9, nv=6)
    (u0, u1), (v0, v1) = s.domain
    u, v = np.linspace(u0, u1, 15), np.linspace(v0, v1, 8)
    full = s.evaluate(u, v)
    _, fu, fv = s.derivatives(u, v)
    for idx in ([0], [14], [3, 4], [7, 1, 12]):
        np.testing.assert_allclose(s.evaluate(u[idx], v), full[idx], rtol=0, atol=1e-14)
        _, su, sv = s.derivatives(u[idx], v[::-1])
        np.testing.assert_allclose(su, fu[idx][:, ::-1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(sv, fv[idx][:, ::-1], rtol=0, atol=1e-12)
    assert s.evaluate([], v).shape == (0, 8, 3)
    assert s.derivatives(u, [])[1].shape == (15, 0, 3)
