"""Shared cases for the geometry tests: knot vectors, curves, surfaces, sparse references."""

from __future__ import annotations

import numpy as np

from knotlab.geometry.nurbs import NurbsCurve, NurbsSurface, design_matrix

DEGREES = [1, 2, 3, 4, 5]


# --------------------------------------------------------------------------------------------
def clamped_knots(rng: np.random.Generator, n_basis: int, degree: int, repeat: bool) -> np.ndarray:
    """Clamped knots on [0, 3] with random interior knots; ``repeat`` makes one of multiplicity
    ``degree`` (C^0) and, if room, one of multiplicity 2."""
    n_int = n_basis - degree - 1
    inner = np.sort(rng.uniform(0.2, 2.8, n_int))
    if repeat and n_int >= degree:
        inner[:degree] = inner[0]
        if degree >= 2 and n_int >= degree + 2:
            inner[-2:] = inner[-1]
        inner = np.sort(inner)
    return np.concatenate([np.zeros(degree + 1), inner, np.full(degree + 1, 3.0)])


def params_with_knots(t: np.ndarray, degree: int, m: int = 101) -> np.ndarray:
    lo, hi = t[degree], t[-degree - 1]
    return np.unique(np.concatenate([np.linspace(lo, hi, m), t[degree : len(t) - degree]]))


def span_midpoints(t: np.ndarray, degree: int) -> np.ndarray:
    """Parameters strictly inside non-empty spans (away from derivative jumps)."""
    inner = t[degree : len(t) - degree]
    a, b = inner[:-1], inner[1:]
    keep = b > a
    a, b = a[keep], b[keep]
    return np.concatenate([a + 0.3 * (b - a), a + 0.5 * (b - a), a + 0.8 * (b - a)])


def circle() -> NurbsCurve:
    """The 9-point rational quadratic unit circle."""
    r = np.sqrt(0.5)
    p = [[1, 0], [1, 1], [0, 1], [-1, 1], [-1, 0], [-1, -1], [0, -1], [1, -1], [1, 0]]
    w = [1, r, 1, r, 1, r, 1, r, 1]
    t = [0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 4]
    return NurbsCurve(p, w, t, degree=2)


def random_curve(rng, degree, n_basis=None, dim=2, rational=True, repeat=False) -> NurbsCurve:
    n = n_basis or degree + 4 + int(rng.integers(0, 4))
    p = rng.normal(size=(n, dim))
    w = rng.uniform(0.3, 3.0, n) if rational else None
    return NurbsCurve(p, w, clamped_knots(rng, n, degree, repeat), degree)


def random_surface(rng, du, dv, nu=None, nv=None, dim=3) -> NurbsSurface:
    nu = nu or du + 3
    nv = nv or dv + 2
    return NurbsSurface(
        rng.normal(size=(nu, nv, dim)),
        rng.uniform(0.3, 3.0, (nu, nv)),
        clamped_knots(rng, nu, du, False),
        clamped_knots(rng, nv, dv, False),
        du,
        dv,
    )


def rational_sparse(t, degree, cpw, u, nder):
    """Rational curve derivatives from the sparse design matrices (independent of the kernels'
    quotient-rule code): ``(nder + 1, m, dim)``."""
    hom = [design_matrix(t, degree, u, k) @ cpw for k in range(max(nder, 1) + 1)]
    a = [h[:, :-1] for h in hom]
    w = [h[:, -1:] for h in hom]
    c0 = a[0] / w[0]
    c1 = (a[1] - w[1] * c0) / w[0]
    out = [c0, c1]
    if nder >= 2:
        out.append((a[2] - 2 * w[1] * c1 - w[2] * c0) / w[0])
    return np.array(out[: nder + 1])
