"""A designer's .3dm, written with rhino3dm itself (not knotlab): a planar NURBS curve and a
NURBS surface on non-uniform, chord-length knots, plus a point (an object knotlab does not
read, which a download must keep)."""

from __future__ import annotations

import os
import tempfile

import numpy as np

CURVE_POINTS = np.array([[0.0, 0.0], [1.0, 2.2], [2.1, 2.9], [4.5, 3.1], [5.2, 1.0],
                         [7.9, 0.4], [8.6, 2.6], [11.0, 3.0]])
DEGREE = 3


def chord_knots(points: np.ndarray, degree: int = DEGREE) -> np.ndarray:
    """A clamped textbook knot vector by chord length: the control polygon's normalised
    cumulative chord lengths, averaged over ``degree`` neighbours (de Boor)."""
    steps = np.linalg.norm(np.diff(points, axis=0), axis=1)
    t = np.concatenate([[0.0], np.cumsum(steps)]) / steps.sum()
    n = len(points)
    inner = [t[j:j + degree].mean() for j in range(1, n - degree)]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


def surface_points() -> np.ndarray:
    """A 6 x 5 net over an uneven grid, a bump in z: ``(6, 5, 3)``."""
    x = np.array([0.0, 0.7, 2.5, 3.0, 5.5, 6.0])
    y = np.array([0.0, 1.5, 1.9, 3.8, 4.0])
    xx, yy = np.meshgrid(x, y, indexing="ij")
    zz = np.exp(-((xx - 3.0) ** 2 + (yy - 2.0) ** 2) / 3.0) * 1.5
    return np.stack([xx, yy, zz], axis=-1)


def designer_3dm() -> bytes:
    """The file's bytes: object 0 the curve "rail" (layer Curves), 1 a point, 2 the surface
    "hood" (layer Surfaces)."""
    import rhino3dm as rh

    f = rh.File3dm()
    layers = {}
    for name in ("Curves", "Surfaces"):
        layer = rh.Layer()
        layer.Name = name
        layers[name] = f.Layers.Add(layer)
    n = len(CURVE_POINTS)
    curve = rh.NurbsCurve(3, False, DEGREE + 1, n)
    for i, (x, y) in enumerate(CURVE_POINTS):
        curve.Points[i] = rh.Point4d(x, y, 0.0, 1.0)
    for i, k in enumerate(chord_knots(CURVE_POINTS)[1:-1]):  # OpenNURBS: no end knots
        curve.Knots[i] = float(k)
    pts = surface_points()
    nu, nv, _ = pts.shape
    surf = rh.NurbsSurface.Create(3, False, DEGREE + 1, DEGREE + 1, nu, nv)
    for i in range(nu):
        for j in range(nv):
            surf.Points[i, j] = rh.Point4d(*pts[i, j], 1.0)
    for i, k in enumerate(chord_knots(pts[:, 0, :2])[1:-1]):
        surf.KnotsU[i] = float(k)
    for i, k in enumerate(chord_knots(pts[0, :, :2])[1:-1]):
        surf.KnotsV[i] = float(k)
    assert curve.IsValid and surf.IsValid
    for geom, name, layer in ((curve, "rail", "Curves"), (None, "", "Curves"),
                              (surf, "hood", "Surfaces")):
        attrs = rh.ObjectAttributes()
        attrs.Name = name
        attrs.LayerIndex = layers[layer]
        if geom is None:
            f.Objects.AddPoint(rh.Point3d(1.0, 1.0, 1.0), attrs)
        elif isinstance(geom, rh.NurbsCurve):
            f.Objects.AddCurve(geom, attrs)
        else:
            f.Objects.AddSurface(geom, attrs)
    fd, path = tempfile.mkstemp(suffix=".3dm")
    os.close(fd)
    try:
        assert f.Write(path, 7)
        with open(path, "rb") as fh:
            return fh.read()
    finally:
        os.unlink(path)


def read_back(data: bytes) -> list:
    """The objects of a downloaded .3dm, read with rhino3dm: ``(name, geometry)`` each."""
    import rhino3dm as rh

    f = rh.File3dm.FromByteArray(data)
    assert f is not None, "the download is not a .3dm file"
    return [(str(o.Attributes.Name or ""), o.Geometry) for o in f.Objects]
