"""Benchmark knotlab's NURBS evaluation against geomdl and scipy.interpolate in the same run.

Run: ``.venv/bin/python bench/bench_nurbs.py [--quick]``. Prints tables; never asserts a time.

Cases (the issue's goals in brackets):

* a 7-point planar cubic curve at 41 parameters [compiled path <= 5 us; >= 100x geomdl],
* the same curve at 1e6 random parameters [at least as fast as SciPy's ``BSpline.__call__``],
* a 7x7 bicubic patch on a 21x21 grid.

Each figure is the minimum over ``repeat`` timeit runs of the per-call time. geomdl is far too
slow for 1e6 points; it is timed on 1e4 of them and scaled linearly (marked "scaled").
"""

from __future__ import annotations

import argparse
import platform
import subprocess
import sys
import timeit
from collections.abc import Callable

import numpy as np
import scipy
from scipy.interpolate import BSpline

import knotlab as kl
from knotlab.geometry import _kernels as K

FIRST_CALL = r"""
import time
t0 = time.perf_counter()
import numpy as np
import knotlab as kl
t1 = time.perf_counter()
c = kl.NurbsCurve(np.arange(14.0).reshape(7, 2))
u = np.linspace(*c.domain, 41)
c.evaluate(u)
t2 = time.perf_counter()
c.derivatives(u, 2)
t3 = time.perf_counter()
s = kl.NurbsSurface(np.zeros((7, 7, 3)))
g = np.linspace(0, 4, 21)
s.evaluate(g, g)
s.derivatives(g, g)
t4 = time.perf_counter()
print(t1 - t0, t2 - t1, t3 - t2, t4 - t3)
"""


def best(f: Callable[[], object], repeat: int, min_time: float = 0.2) -> float:
    """Minimum per-call seconds of ``f`` over ``repeat`` runs of ``number`` calls."""
    f()  # warm up (compile / cache load)
    timer = timeit.Timer(f)
    number, _ = timer.autorange()
    number = max(1, int(number * min_time / 0.2))
    return min(timer.repeat(repeat=repeat, number=number)) / number


def fmt(seconds: float) -> str:
    for unit, scale in (("s", 1.0), ("ms", 1e-3), ("us", 1e-6), ("ns", 1e-9)):
        if seconds >= scale:
            return f"{seconds / scale:8.2f} {unit}"
    return f"{seconds / 1e-9:8.2f} ns"


def table(title: str, rows: list[tuple[str, float]], ref: str) -> None:
    t_ref = dict(rows)[ref]
    print(f"\n{title}")
    print(f"  {'method':<48} {'time/call':>12} {'vs ' + ref.split(' ')[0]:>14}")
    for name, t in rows:
        ratio = t / t_ref
        print(f"  {name:<48} {fmt(t):>12} {ratio:>10.2f}x")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats, 1e5 batch points")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else 7
    n_batch = 10**5 if args.quick else 10**6

    import geomdl
    from geomdl import BSpline as GBSpline

    print(f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__},"
          f" geomdl {geomdl.__version__}, {platform.machine()}")

    # ---- fresh-process first call (numba cache load, or compile when the cache is cold)
    out = subprocess.run([sys.executable, "-c", FIRST_CALL], capture_output=True, text=True,
                         check=True)
    t_imp, t_eval, t_ders, t_surf = map(float, out.stdout.split())
    print("\nfirst call in a fresh process (numba cache=True: cache load, compile if cold)")
    print(f"  import knotlab {fmt(t_imp)}, first curve evaluate {fmt(t_eval)}, first "
          f"derivatives {fmt(t_ders)}, first surface evaluate+derivatives {fmt(t_surf)}")

    rng = np.random.default_rng(0)

    # ---- 7-point planar cubic at 41 parameters
    p = rng.normal(size=(7, 2))
    c = kl.NurbsCurve(p)  # default knots [0,0,0,0,1,2,3,4,4,4,4]
    u = np.linspace(*c.domain, 41)
    out41 = np.empty((41, 2))
    knots, cpw = c.knots, c.homogeneous
    sp_curve = BSpline(np.array(c.knots), p, 3)
    g = GBSpline.Curve(normalize_kv=False)
    g.degree = 3
    g.ctrlpts = p.tolist()
    g.knotvector = c.knots.tolist()
    ul = u.tolist()
    np.testing.assert_allclose(np.array(g.evaluate_list(ul)), c.evaluate(u), atol=1e-12)
    np.testing.assert_allclose(sp_curve(u), c.evaluate(u), atol=1e-12)

    def geomdl_sample():
        g.sample_size = 41
        g.evaluate()
        return g.evalpts

    rows = [
        ("knotlab compiled kernel (_kernels.curve_points)",
         best(lambda: K.curve_points(knots, 3, cpw, u, out41), repeat)),
        ("knotlab NurbsCurve.evaluate (checked)", best(lambda: c.evaluate(u), repeat)),
        ("knotlab NurbsCurve.derivatives(u, 2)", best(lambda: c.derivatives(u, 2), repeat)),
        ("scipy BSpline.__call__", best(lambda: sp_curve(u), repeat)),
        ("geomdl evaluate_list(41 params)", best(lambda: g.evaluate_list(ul), repeat)),
        ("geomdl evaluate() sample_size=41", best(geomdl_sample, repeat)),
    ]
    table("7-point cubic planar curve, 41 parameters", rows, "knotlab compiled kernel "
          "(_kernels.curve_points)")
    d = dict(rows)
    print(f"  goals: compiled <= 5 us: {fmt(d[rows[0][0]]).strip()}; geomdl evaluate_list / "
          f"knotlab public = {d[rows[4][0]] / d[rows[1][0]]:.0f}x (goal >= 100x)")

    # ---- batch of random parameters
    ub = rng.uniform(*c.domain, n_batch)
    ub_sorted = np.sort(ub)
    outb = np.empty((n_batch, 2))
    n_geo = min(10**4, n_batch)
    ug = ub[:n_geo].tolist()
    rep_b = max(3, repeat // 2)
    t_geo = best(lambda: g.evaluate_list(ug), 3, min_time=0.05) * (n_batch / n_geo)
    rows = [
        ("knotlab NurbsCurve.evaluate", best(lambda: c.evaluate(ub), rep_b)),
        ("knotlab compiled kernel, preallocated out",
         best(lambda: K.curve_points(knots, 3, cpw, ub, outb), rep_b)),
        ("knotlab NurbsCurve.evaluate, sorted u", best(lambda: c.evaluate(ub_sorted), rep_b)),
        ("scipy BSpline.__call__", best(lambda: sp_curve(ub), rep_b)),
        ("scipy BSpline.__call__, sorted u", best(lambda: sp_curve(ub_sorted), rep_b)),
        (f"geomdl evaluate_list (scaled from {n_geo:.0e})", t_geo),
    ]
    table(f"same curve, {n_batch:.0e} random parameters", rows, "knotlab NurbsCurve.evaluate")
    d = dict(rows)
    print(f"  per point: knotlab {d[rows[0][0]] / n_batch * 1e9:.1f} ns, scipy "
          f"{d[rows[3][0]] / n_batch * 1e9:.1f} ns; scipy / knotlab = "
          f"{d[rows[3][0]] / d[rows[0][0]]:.2f}x (goal >= 1)")

    # ---- 7x7 bicubic patch on a 21x21 grid
    net = rng.normal(size=(7, 7, 3))
    s = kl.NurbsSurface(net)
    (u0, u1), (v0, v1) = s.domain
    gu, gv = np.linspace(u0, u1, 21), np.linspace(v0, v1, 21)
    outs = np.empty((21, 21, 3))
    tu, tv, spw = s.knots_u, s.knots_v, s.homogeneous
    gs = GBSpline.Surface(normalize_kv=False)
    gs.degree_u, gs.degree_v = 3, 3
    gs.ctrlpts_size_u, gs.ctrlpts_size_v = 7, 7
    gs.ctrlpts = net.reshape(49, 3).tolist()
    gs.knotvector_u, gs.knotvector_v = s.knots_u.tolist(), s.knots_v.tolist()
    uv = [(a, b) for a in gu for b in gv]
    ref = s.evaluate(gu, gv)
    np.testing.assert_allclose(np.array(gs.evaluate_list(uv)).reshape(21, 21, 3), ref, atol=1e-12)
    ktu, ktv = np.array(tu), np.array(tv)

    def scipy_two_matrices():
        bu = BSpline.design_matrix(gu, ktu, 3)
        bv = BSpline.design_matrix(gv, ktv, 3).toarray()
        return np.einsum("ai,ijc,bj->abc", bu.toarray(), net, bv, optimize=True)

    np.testing.assert_allclose(scipy_two_matrices(), ref, atol=1e-12)
    rows_s = [
        ("knotlab compiled kernel (_kernels.surface_points)",
         best(lambda: K.surface_points(tu, 3, tv, 3, spw, gu, gv, outs), repeat)),
        ("knotlab NurbsSurface.evaluate (checked)", best(lambda: s.evaluate(gu, gv), repeat)),
        ("knotlab NurbsSurface.derivatives (S, Su, Sv)",
         best(lambda: s.derivatives(gu, gv), repeat)),
        ("scipy 2 BSpline.design_matrix + einsum", best(scipy_two_matrices, repeat)),
    ]
    try:
        from scipy.interpolate import NdBSpline

        nd = NdBSpline((ktu, ktv), net, (3, 3))
        xi = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
        np.testing.assert_allclose(nd(xi).reshape(21, 21, 3), ref, atol=1e-12)
        rows_s.append(("scipy NdBSpline on 441 points", best(lambda: nd(xi), repeat)))
    except ImportError:  # SciPy < 1.12
        pass

    def geomdl_surface_sample():
        gs.sample_size = 21
        gs.evaluate()
        return gs.evalpts

    rows_s += [
        ("geomdl evaluate_list(441 params)", best(lambda: gs.evaluate_list(uv), 3, 0.1)),
        ("geomdl evaluate() sample_size=21", best(geomdl_surface_sample, 3, 0.1)),
    ]
    table("7x7 bicubic patch, 21x21 grid", rows_s, "knotlab compiled kernel "
          "(_kernels.surface_points)")
    d = dict(rows_s)
    print(f"  geomdl evaluate_list / knotlab public = "
          f"{d['geomdl evaluate_list(441 params)'] / d[rows_s[1][0]]:.0f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
