"""Curvature as designers look at it: combs, curvature against arc length, mean and Gaussian
curvature of patches, reflection lines (zebra stripes).

Vectorised NumPy on the one basis evaluator (:func:`~knotlab.geometry.nurbs.design_matrix`,
:meth:`NurbsCurve.derivatives`). Conventions:

* **Curves.** The curvature vector ``K = (C'' - (C''.T) T) / |C'|^2`` points to the centre of
  curvature; ``|K| = |C' x C''| / |C'|^3``. Planar curves (``dim == 2``) have a signed
  curvature ``(x'y'' - y'x'') / |C'|^3`` (positive where the curve turns left) and the left
  normal; a scalar function (``dim == 1``) is taken as its graph ``(t, f(t))``. Where
  ``C' = 0`` the curvature is NaN.
* **Combs** (porcupine plots) draw one tooth per sample from the curve point to
  ``P - scale * K``: on the convex side, as Rhino's curvature graph, the length proportional
  to the curvature.
* **Surfaces.** The unit normal is ``n = Su x Sv / |Su x Sv|``; with the second fundamental
  form ``L = Suu.n``, ``M = Suv.n``, ``N = Svv.n`` the mean curvature is
  ``H = (E N - 2 F M + G L) / (2 (E G - F^2))`` and the Gaussian ``K = (L N - M^2) /
  (E G - F^2)``. ``H > 0`` where the surface bends towards ``n`` (a sphere whose normal points
  out has ``H = -1/r``, ``K = 1/r^2``). A height field (``dim == 1``) is taken as its graph
  ``(u, v, z)``.
* **Reflection lines** (zebra): a fixed eye direction ``view``, a family of parallel line lights
  at infinity along ``axis``; the ray reflected at each point, ``r = 2 (n.view) n - view``,
  falls on the light stripe given by its angle around ``axis``. Stripes run continuously
  across a curvature-continuous (G2) joint, kink at a G1 joint, jump at a crease.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._checks import positive, positive_integer
from .nurbs import NurbsCurve, NurbsSurface, _params, design_matrix

__all__ = [
    "CurvatureComb",
    "SurfaceCurvature",
    "arc_length",
    "comb",
    "curvature",
    "curvature_profile",
    "curvature_vector",
    "sample_params",
    "surface_curvature",
    "surface_derivatives2",
    "zebra",
]

_GAUSS = np.polynomial.legendre.leggauss(12)


def _check_curve(curve: Any) -> NurbsCurve:
    if not isinstance(curve, NurbsCurve):
        raise TypeError(f"curve must be a NurbsCurve, got {type(curve).__name__}")
    return curve


def _check_surface(surface: Any) -> NurbsSurface:
    if not isinstance(surface, NurbsSurface):
        raise TypeError(f"surface must be a NurbsSurface, got {type(surface).__name__}")
    if surface.dim == 2:
        raise ValueError("surface has dim=2 (a planar map): it has no curvature; surfaces "
                         "need dim=3 (or dim=1, a height field)")
    if surface.dim > 3:
        raise ValueError(f"surface must have dim 1 or 3, got dim={surface.dim}")
    return surface


# --------------------------------------------------------------------------------------------
# curves
# --------------------------------------------------------------------------------------------
def sample_params(knots: np.ndarray, degree: int, per_span: int = 16) -> np.ndarray:
    """Parameters with ``per_span`` equal steps in each non-empty knot span of the domain.

    Returns
    -------
    ndarray, shape (n_spans * per_span + 1,)
        Sorted, the knots of the domain and both ends included.
    """
    per_span = positive_integer("per_span", per_span)
    t = np.asarray(knots, dtype=float)
    lo, hi = t[degree], t[t.shape[0] - degree - 1]
    edges = np.unique(t[(t >= lo) & (t <= hi)])
    frac = np.arange(per_span) / per_span
    inner = (edges[:-1, None] + frac * np.diff(edges)[:, None]).ravel()
    return np.concatenate([inner, edges[-1:]])


def _derivs(curve: NurbsCurve, u: Any) -> np.ndarray:
    """``(C, C', C'')`` at ``u``, shape ``(3, m, d)``; a scalar function as its graph (d=2)."""
    d = curve.derivatives(u, 2)
    if curve.dim != 1:
        return d
    x = _params(u, curve.domain)
    m = x.shape[0]
    t = np.stack([x, np.ones(m), np.zeros(m)])
    return np.concatenate([t[:, :, None], d], axis=2)


def _curvature_parts(d1: np.ndarray, d2: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Curvature vectors ``(m, d)`` and ``|C'|`` ``(m,)`` (NaN vectors where ``C' = 0``)."""
    a = np.einsum("ij,ij->i", d1, d1)
    speed = np.sqrt(a)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (d2 - (np.einsum("ij,ij->i", d1, d2) / a)[:, None] * d1) / a[:, None]
    k[a == 0] = np.nan
    return k, speed


def curvature_vector(curve: NurbsCurve, u: Any) -> np.ndarray:
    """Curvature vectors ``K(u)`` (towards the centre of curvature, ``|K| = 1/radius``).

    Parameters
    ----------
    curve : NurbsCurve
    u : float or array_like, shape (m,)

    Returns
    -------
    ndarray, shape (m, dim)
        ``(m, 2)`` for a scalar function (its graph). NaN where ``C'(u) = 0``.
    """
    d = _derivs(_check_curve(curve), u)
    return _curvature_parts(d[1], d[2])[0]


def curvature(curve: NurbsCurve, u: Any, *, signed: bool | None = None) -> np.ndarray:
    """Curvature ``kappa(u)``.

    Parameters
    ----------
    curve : NurbsCurve
    u : float or array_like, shape (m,)
    signed : bool, optional
        Signed (``(x'y'' - y'x'') / |C'|^3``, positive turning left) or ``|K|``. Default:
        signed for planar curves and scalar functions, unsigned for 3-D curves (where a sign
        needs a chosen normal).

    Returns
    -------
    ndarray, shape (m,)
        NaN where ``C'(u) = 0``.
    """
    d = _derivs(_check_curve(curve), u)
    planar = d.shape[2] == 2
    if signed is None:
        signed = planar
    if signed and not planar:
        raise ValueError(f"signed curvature needs a planar curve (dim 1 or 2), got "
                         f"dim={curve.dim}")
    if signed:
        d1, d2 = d[1], d[2]
        with np.errstate(divide="ignore", invalid="ignore"):
            return ((d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
                    / np.einsum("ij,ij->i", d1, d1) ** 1.5)
    return np.linalg.norm(_curvature_parts(d[1], d[2])[0], axis=1)


def _gauss(c: NurbsCurve, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """12-node Gauss-Legendre integrals of the speed ``|C'|`` over each ``[a_i, b_i]``."""
    nodes, weights = _GAUSS
    mid, half = 0.5 * (a + b), 0.5 * (b - a)
    q = (mid[None, :] + half[None, :] * nodes[:, None]).ravel()
    speed = np.linalg.norm(_derivs(c, q)[1], axis=1).reshape(nodes.shape[0], -1)
    return half * (weights @ speed)


def arc_length(curve: NurbsCurve, u: Any, *, rtol: float = 1e-13) -> np.ndarray:
    """Arc length from the start of the domain to each ``u``.

    Adaptive Gauss-Legendre (12 nodes) between consecutive parameters and knots, where the
    speed is smooth: an interval is halved until its two halves agree with it to ``rtol``
    times the whole length (rational curves with uneven weights have peaked speeds).

    Parameters
    ----------
    curve : NurbsCurve
    u : float or array_like, shape (m,)
        Any order.
    rtol : float, optional
        Relative accuracy, default 1e-13.

    Returns
    -------
    ndarray, shape (m,)
        ``s(u)``; for a scalar function, the length of its graph.
    """
    c = _check_curve(curve)
    rtol = positive("rtol", rtol)
    x = _params(u, c.domain)
    lo, hi = c.domain
    t = c.knots
    breaks = np.unique(np.concatenate([[lo, hi], t[(t > lo) & (t < hi)], x]))
    owner = np.arange(breaks.shape[0] - 1)  # which break interval each piece belongs to
    a, b = breaks[:-1], breaks[1:]
    seg = np.zeros(owner.shape[0])
    whole = _gauss(c, a, b)
    total = whole.sum()
    for _ in range(40):
        mid = 0.5 * (a + b)
        left, right = _gauss(c, a, mid), _gauss(c, mid, b)
        done = np.abs(left + right - whole) <= rtol * total
        np.add.at(seg, owner[done], (left + right)[done])
        todo = ~done
        if not todo.any():
            break
        owner = np.concatenate([owner[todo], owner[todo]])
        a, b = np.concatenate([a[todo], mid[todo]]), np.concatenate([mid[todo], b[todo]])
        whole = np.concatenate([left[todo], right[todo]])
    else:
        np.add.at(seg, owner, whole)  # depth exhausted (a cusp): the best estimate
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    return cum[np.searchsorted(breaks, x)]


def curvature_profile(curve: NurbsCurve, per_span: int = 32,
                      signed: bool | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Curvature against arc length, sampled ``per_span`` times per knot span.

    Returns
    -------
    u, s, kappa : ndarray, shape (m,)
        Parameters (:func:`sample_params`), arc length from the start, curvature
        (:func:`curvature`).
    """
    c = _check_curve(curve)
    u = sample_params(c.knots, c.degree, per_span)
    return u, arc_length(c, u), curvature(c, u, signed=signed)


@dataclass(frozen=True)
class CurvatureComb:
    """A curvature comb (porcupine plot): one tooth per sample.

    Attributes
    ----------
    u : ndarray, shape (m,)
        Parameters.
    points : ndarray, shape (m, d)
        Curve points (``d = 2`` for a scalar function: its graph).
    normals : ndarray, shape (m, d)
        Unit normals: the left normal of a planar curve, the principal normal (towards the
        centre) of a 3-D curve; 0 where a 3-D curve is straight, NaN where ``C' = 0``.
    curvature : ndarray, shape (m,)
        :func:`curvature` (signed for planar curves).
    scale : float
        Tooth length per unit curvature.
    tips : ndarray, shape (m, d)
        ``points - scale * curvature_vector``: the teeth end here (the convex side).
    """

    u: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    curvature: np.ndarray
    scale: float
    tips: np.ndarray


def comb_scale(curve: NurbsCurve, kappa: np.ndarray, fraction: float = 0.2) -> float:
    """A tooth scale so that the longest tooth is ``fraction`` of the curve's size (the
    diagonal of its control points' bounding box)."""
    if curve.dim == 1:  # the graph's bounding box
        lo, hi = curve.domain
        size = float(np.hypot(hi - lo, np.ptp(curve.control_points)))
    else:
        size = float(np.linalg.norm(np.ptp(curve.control_points, axis=0)))
    top = float(np.nanmax(np.abs(kappa))) if np.isfinite(kappa).any() else 0.0
    return fraction * size / top if top > 0 and size > 0 else 0.0


def comb(curve: NurbsCurve, *, per_span: int = 16, scale: float | None = None) -> CurvatureComb:
    """The curvature comb of ``curve``.

    Parameters
    ----------
    curve : NurbsCurve
    per_span : int, optional
        Teeth per knot span (default 16); the knots themselves included.
    scale : float, optional
        Tooth length per unit curvature; default :func:`comb_scale` (longest tooth 20 % of
        the curve's size). Give the same scale to compare two curves (before/after).

    Returns
    -------
    CurvatureComb
    """
    c = _check_curve(curve)
    u = sample_params(c.knots, c.degree, per_span)
    d = _derivs(c, u)
    k, speed = _curvature_parts(d[1], d[2])
    if d.shape[2] == 2:
        normals = np.column_stack([-d[1][:, 1], d[1][:, 0]])
        with np.errstate(divide="ignore", invalid="ignore"):
            normals = normals / speed[:, None]
        kappa = np.einsum("ij,ij->i", k, normals)
    else:
        kappa = np.linalg.norm(k, axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            normals = np.where(kappa[:, None] > 0, k / kappa[:, None], 0.0)
        normals[~np.isfinite(kappa)] = np.nan
    if scale is None:
        scale = comb_scale(c, kappa)
    else:
        scale = positive("scale", scale)
    return CurvatureComb(u=u, points=d[0], normals=normals, curvature=kappa,
                         scale=float(scale), tips=d[0] - scale * k)


# --------------------------------------------------------------------------------------------
# surfaces
# --------------------------------------------------------------------------------------------
def _basis(knots: np.ndarray, degree: int, x: np.ndarray) -> list:
    return [design_matrix(knots, degree, x, k) for k in range(3)]


def surface_derivatives2(surface: NurbsSurface, u: Any, v: Any) -> dict[str, np.ndarray]:
    """The surface and its partial derivatives up to order 2 on the grid ``u x v``.

    Parameters
    ----------
    surface : NurbsSurface
    u : array_like, shape (mu,)
    v : array_like, shape (mv,)

    Returns
    -------
    dict of ndarray, each shape (mu, mv, dim)
        ``"S"``, ``"Su"``, ``"Sv"``, ``"Suu"``, ``"Suv"``, ``"Svv"`` (rational quotient rule on
        the homogeneous net).
    """
    if not isinstance(surface, NurbsSurface):
        raise TypeError(f"surface must be a NurbsSurface, got {type(surface).__name__}")
    (u0, u1), (v0, v1) = surface.domain
    x = _params(u, (u0, u1), "u")
    y = _params(v, (v0, v1), "v")
    bu = _basis(surface.knots_u, surface.degree_u, x)
    bv = _basis(surface.knots_v, surface.degree_v, y)
    pw = surface.homogeneous
    nu, nv, c = pw.shape
    mu, mv = x.shape[0], y.shape[0]
    hom = {}
    for i in range(3):
        rows = (bu[i] @ pw.reshape(nu, nv * c)).reshape(mu, nv, c)
        flat = rows.transpose(1, 0, 2).reshape(nv, mu * c)
        for j in range(3 - i):
            hom[i, j] = (bv[j] @ flat).reshape(mv, mu, c).transpose(1, 0, 2)
    a = {key: h[..., :-1] for key, h in hom.items()}
    w = {key: h[..., -1:] for key, h in hom.items()}
    s = a[0, 0] / w[0, 0]
    su = (a[1, 0] - w[1, 0] * s) / w[0, 0]
    sv = (a[0, 1] - w[0, 1] * s) / w[0, 0]
    suu = (a[2, 0] - 2 * w[1, 0] * su - w[2, 0] * s) / w[0, 0]
    suv = (a[1, 1] - w[1, 0] * sv - w[0, 1] * su - w[1, 1] * s) / w[0, 0]
    svv = (a[0, 2] - 2 * w[0, 1] * sv - w[0, 2] * s) / w[0, 0]
    return {"S": s, "Su": su, "Sv": sv, "Suu": suu, "Suv": suv, "Svv": svv}


def _graph(d: dict[str, np.ndarray], x: np.ndarray, y: np.ndarray) -> dict[str, np.ndarray]:
    """A height field's derivatives as those of its graph ``(u, v, z)``."""
    mu, mv = x.shape[0], y.shape[0]
    zero = np.zeros((mu, mv))
    one = np.ones((mu, mv))
    uu, vv = np.meshgrid(x, y, indexing="ij")
    lead = {"S": (uu, vv), "Su": (one, zero), "Sv": (zero, one), "Suu": (zero, zero),
            "Suv": (zero, zero), "Svv": (zero, zero)}
    return {k: np.concatenate([np.stack(lead[k], axis=-1), d[k]], axis=-1) for k in d}


@dataclass(frozen=True)
class SurfaceCurvature:
    """Curvature of a patch on a parameter grid; every array has shape ``(mu, mv[, 3])``.

    Attributes
    ----------
    u, v : ndarray, shapes (mu,), (mv,)
    points : ndarray, shape (mu, mv, 3)
    normals : ndarray, shape (mu, mv, 3)
        ``Su x Sv / |Su x Sv|``; NaN where it vanishes.
    mean, gaussian : ndarray, shape (mu, mv)
        ``H`` and ``K`` (see the module docstring for the sign of ``H``).
    k1, k2 : ndarray, shape (mu, mv)
        Principal curvatures ``H +- sqrt(H^2 - K)``, ``k1 >= k2``.
    """

    u: np.ndarray
    v: np.ndarray
    points: np.ndarray
    normals: np.ndarray
    mean: np.ndarray
    gaussian: np.ndarray
    k1: np.ndarray
    k2: np.ndarray


def surface_curvature(surface: NurbsSurface, u: Any, v: Any) -> SurfaceCurvature:
    """Normals, mean, Gaussian and principal curvatures on the grid ``u x v``.

    Parameters
    ----------
    surface : NurbsSurface
        ``dim == 3``, or ``dim == 1`` (a height field, taken as its graph ``(u, v, z)``).
    u : array_like, shape (mu,)
    v : array_like, shape (mv,)

    Returns
    -------
    SurfaceCurvature
    """
    s = _check_surface(surface)
    x = _params(u, s.domain[0], "u")
    y = _params(v, s.domain[1], "v")
    d = surface_derivatives2(s, x, y)
    if s.dim == 1:
        d = _graph(d, x, y)
    su, sv = d["Su"], d["Sv"]
    cross = np.cross(su, sv)
    norm = np.linalg.norm(cross, axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = cross / norm
        e, f, g = (np.sum(su * su, -1), np.sum(su * sv, -1), np.sum(sv * sv, -1))
        ll, mm, nn = (np.sum(d["Suu"] * n, -1), np.sum(d["Suv"] * n, -1),
                      np.sum(d["Svv"] * n, -1))
        det = e * g - f * f
        h = (e * nn - 2 * f * mm + g * ll) / (2 * det)
        k = (ll * nn - mm * mm) / det
    root = np.sqrt(np.maximum(h * h - k, 0.0))
    return SurfaceCurvature(u=x, v=y, points=d["S"], normals=n, mean=h, gaussian=k,
                            k1=h + root, k2=h - root)


def _unit(name: str, a: Any) -> np.ndarray:
    x = np.asarray(a, dtype=float)
    if x.shape != (3,) or not np.isfinite(x).all() or not np.linalg.norm(x) > 0:
        raise ValueError(f"{name} must be a non-zero finite 3-vector, got {a!r}")
    return x / np.linalg.norm(x)


def zebra(normals: np.ndarray, *, view: Any = (1.0, 1.0, 1.0), axis: Any = (0.0, 0.0, 1.0),
          stripes: int = 12) -> tuple[np.ndarray, np.ndarray]:
    """Reflection lines (zebra stripes) from unit normals.

    Parameters
    ----------
    normals : ndarray, shape (..., 3)
        Unit normals (:attr:`SurfaceCurvature.normals`).
    view : 3-vector, optional
        Direction from the surface to the eye (default ``(1, 1, 1)``, about Plotly's default
        camera).
    axis : 3-vector, optional
        Direction of the line lights (default z); must not be parallel to ``view``.
    stripes : int, optional
        Black and white stripe pairs per full turn of the reflected ray around ``axis``
        (default 12).

    Returns
    -------
    phase : ndarray, shape (...)
        Angle (radians, ``[-pi, pi]``) of the reflected ray around ``axis``.
    stripe : ndarray, shape (...)
        ``1.0`` on a white stripe, ``0.0`` on a black one (NaN where the normal is NaN).
    """
    e = _unit("view", view)
    a = _unit("axis", axis)
    stripes = positive_integer("stripes", stripes)
    b = e - (e @ a) * a
    if not np.linalg.norm(b) > 1e-9:
        raise ValueError(f"axis must not be parallel to view; got axis={axis!r}, view={view!r}")
    b /= np.linalg.norm(b)
    c = np.cross(a, b)
    n = np.asarray(normals, dtype=float)
    r = 2.0 * (n @ e)[..., None] * n - e
    phase = np.arctan2(r @ c, r @ b)
    stripe = (np.sin(stripes * phase) >= 0).astype(float)
    stripe[~np.isfinite(phase)] = np.nan
    return phase, stripe
