"""knotlab.io against rhino3dm alone, and knotlab against OpenNURBS' evaluators.

Prints: the time to read and write a .3dm of many curves and surfaces (rhino3dm's own parse
timed in the same run as the peer), and the largest disagreement with OpenNURBS' PointAt /
DerivativeAt / CurvatureAt on random rational cubics with chord-length knots, relative to
the shape's size. Min of several repeats.
"""

from __future__ import annotations

import time

import numpy as np
import rhino3dm as rh

import knotlab as kl
from knotlab.geometry import curvature as C


def best(fn, repeat=5):
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return min(out)


def shapes(n_curves=200, n_surfaces=20, seed=0):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n_curves):
        p = np.cumsum(rng.normal(size=(12, 3)), axis=0)
        out.append(kl.NurbsCurve(p, rng.uniform(0.5, 2, 12), chord_knots(p, 3)).with_meta(
            name=f"c{i}", layer="Curves"))
    for i in range(n_surfaces):
        g = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0), indexing="ij"), -1)
        p = np.concatenate([g, rng.normal(size=(10, 10, 1))], -1)
        out.append(kl.NurbsSurface(p, rng.uniform(0.5, 2, (10, 10))).with_meta(
            name=f"s{i}", layer="Skin"))
    return out


def chord_knots(p, degree):
    d = np.linalg.norm(np.diff(p, axis=0), axis=1)
    t = np.concatenate([[0], np.cumsum(d)]) / d.sum()
    inner = [t[j:j + degree].mean() for j in range(1, len(p) - degree)]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])


def main():
    data = kl.io.dumps(shapes(), "3dm")
    items = shapes()
    kl.io.read(data, format="3dm")  # warm up
    t_parse = best(lambda: rh.File3dm.FromByteArray(data))
    t_read = best(lambda: kl.io.read(data, format="3dm"))
    t_write = best(lambda: kl.io.dumps(items, "3dm"))
    t_json_w = best(lambda: kl.io.dumps(items[:200], "json"))
    js = kl.io.dumps(items[:200], "json")
    t_json_r = best(lambda: kl.io.read(js, format="json"))
    print(f"200 rational cubics (12 CVs) + 20 rational 10x10 patches, {len(data) / 1e6:.2f} MB")
    print(f"  rhino3dm parse only       {t_parse * 1e3:8.1f} ms")
    print(f"  kl.io.read (.3dm)         {t_read * 1e3:8.1f} ms  ({t_read / t_parse:.1f}x the "
          "parse)")
    print(f"  kl.io.dumps (.3dm)        {t_write * 1e3:8.1f} ms")
    print(f"  200 curves .json: write {t_json_w * 1e3:.1f} ms, read {t_json_r * 1e3:.1f} ms")

    rng = np.random.default_rng(1)
    worst = {"PointAt": 0.0, "DerivativeAt(1)": 0.0, "DerivativeAt(2)": 0.0, "CurvatureAt": 0.0}
    for _ in range(200):
        n = int(rng.integers(5, 15))
        p = rng.normal(size=(n, 3)) * 10 ** rng.uniform(-3, 4)
        c = kl.NurbsCurve(p, rng.uniform(0.2, 5, n), chord_knots(p, 3) * rng.uniform(0.01, 300))
        (g,) = [o.Geometry for o in rh.File3dm.FromByteArray(kl.io.dumps([c], "3dm")).Objects]
        lo, hi = c.domain
        u = np.sort(rng.uniform(lo, hi, 20))
        size = np.linalg.norm(np.ptp(p, axis=0))
        d = c.derivatives(u, 2)
        k = C.curvature_vector(c, u)
        for i, t in enumerate(u):
            ders = [np.array([v.X, v.Y, v.Z]) for v in g.DerivativeAt(float(t), 2)]
            kk = g.CurvatureAt(float(t))
            for j, key in enumerate(("PointAt", "DerivativeAt(1)", "DerivativeAt(2)")):
                scale = size / (hi - lo) ** j
                worst[key] = max(worst[key], np.abs(ders[j] - d[j, i]).max() / scale)
            worst["CurvatureAt"] = max(worst["CurvatureAt"], np.abs(
                np.array([kk.X, kk.Y, kk.Z]) - k[i]).max() * size)
    print("largest disagreement with OpenNURBS, 200 random rational cubics x 20 parameters "
          "(relative to size / width^order; curvature times size):")
    for key, val in worst.items():
        print(f"  {key:<16} {val:.2e}")


if __name__ == "__main__":
    main()
