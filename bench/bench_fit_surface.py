"""Free-knot surface benchmarks: exactness, knot recovery, FITPACK as a peer in the same run,
cost against the number of points, the cold start.

Run: ``.venv/bin/python bench/bench_fit_surface.py`` (``--quick``: one repeat, no cold start;
``--auto``: the ``n_knots="auto"`` table only).
Prints README-ready Markdown; asserts nothing. Times are the minimum of repeats (wall clock);
the load average is printed with them.

Peer: FITPACK's least-squares bicubic on equidistant interior knots, the same counts
(``scipy.interpolate.LSQBivariateSpline`` through
:func:`knotlab.fitting.fitpack.fitpack_lsq_surface`; for a grid on its flattened points, the
same solution as a gridded least-squares fit).

Data (fixed seeds): Franke's function on [0, 1]^2 plus Gaussian noise sigma = 0.01
(:func:`knotlab.data.franke`), on a 33 x 33 grid and on 1000 uniformly scattered points; 4 x 4
interior knots.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

import numpy as np

import knotlab as kl
from knotlab.fitting.fitpack import fitpack_lsq_surface

SIGMA = 0.01
N_KNOTS = 4


def franke_grid(n, seed=0):
    return kl.data.franke(n, noise=SIGMA, rng=seed)


def franke_scattered(m, seed=0):
    return kl.data.franke(m, grid=False, noise=SIGMA, rng=seed)


def timed(fn, repeat):
    """(result, min seconds) of ``repeat`` calls."""
    out, best = None, np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return out, best


def load() -> str:
    return "load average " + ", ".join(f"{x:.1f}" for x in os.getloadavg())


def exactness() -> None:
    rng = np.random.default_rng(7)
    ku, kv = [0.3, 0.62], [0.45]
    net = rng.normal(size=(6, 5, 3))
    w = rng.uniform(0.5, 2.0, (6, 5))
    s = kl.NurbsSurface(net, w, np.r_[[0] * 4, ku, [1] * 4], np.r_[[0] * 4, kv, [1] * 4])
    u, v = np.linspace(0, 1, 30), np.linspace(0, 1, 26)
    z = s.evaluate(u, v)
    res = kl.fit_surface(u, v, z, n_knots=(2, 1), knots0=(ku, kv), rng=0)
    print(f"* A rational bicubic 6 x 5 patch in 3-D sampled on a 30 x 26 grid, fitted from its "
          f"knots: rss **{res.rss:.1e}** (target <= 1e-16).")
    rng = np.random.default_rng(3)
    ku, kv = [0.3, 0.55], [0.4]
    s = kl.NurbsSurface(rng.normal(size=(6, 5, 1)), None, np.r_[[0] * 4, ku, [1] * 4],
                        np.r_[[0] * 4, kv, [1] * 4])
    u, v = np.linspace(0, 1, 40), np.linspace(0, 1, 35)
    z = s.evaluate(u, v)[..., 0] + rng.normal(0, 1e-3, (40, 35))
    res = kl.fit_surface(u, v, z, n_knots=(2, 1), rational=False, rng=0)
    err = np.max(np.abs(res.free_knots - np.r_[ku, kv]))
    print(f"* A bicubic B-spline with interior knots u (0.3, 0.55), v (0.4), 40 x 35 samples, "
          f"noise 1e-3: knots found {np.round(res.free_knots, 4)}, largest error "
          f"**{err:.4f}** (target <= 0.02).")


def franke_table(repeat: int) -> None:
    print(f"\nFranke's function + noise sigma {SIGMA}, {N_KNOTS} x {N_KNOTS} interior knots "
          f"(bicubic); {load()}:\n")
    print("| data | method | rss | vs FITPACK | seconds |")
    print("|---|---|---:|---:|---:|")
    for name, data, grid in (("33 x 33 grid", franke_grid(33), True),
                             ("1000 scattered", franke_scattered(1000), False)):
        u, v, z = data
        ref, t_ref = timed(lambda u=u, v=v, z=z, g=grid: fitpack_lsq_surface(
            u, v, z, N_KNOTS, grid=g)["rss"], repeat)
        print(f"| {name} | FITPACK LSQ, equidistant knots | {ref:.4f} | 1 | {t_ref:.4f} |")
        for label, rational in (("B-spline", False), ("NURBS", True)):
            res, sec = timed(lambda u=u, v=v, z=z, r=rational: kl.fit_surface(
                u, v, z, n_knots=N_KNOTS, rational=r, rng=0), repeat)
            call = "`kl.fit_surface(u, v, z, n_knots=4" + (", rational=False" if not rational
                                                           else "") + ")`"
            print(f"| {name} | knotlab {label} free knots {call} | {res.rss:.4f} | "
                  f"**{res.rss / ref:.3f}** | {sec:.3f} |")
        noise = z.size * SIGMA**2
        print(f"| {name} | (noise: m sigma^2) | {noise:.4f} | {noise / ref:.3f} | |")
    print(f"\nTargets: <= 0.7x FITPACK's rss on the grid, <= 0.8x scattered, each in <= 3 s "
          f"({load()}).")


def scaling(repeat: int) -> None:
    print(f"\nCost against the number of points (Franke grid, {N_KNOTS} x {N_KNOTS} knots; "
          f"{load()}):\n")
    print("| call | 33 x 33 s | solves | 100 x 100 s | solves | time ratio | per solve |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    small, big = franke_grid(33), franke_grid(100)
    ratio_points = big[2].size / small[2].size
    for label, options in (("NURBS, default", {}), ("NURBS, n_starts=1", {"n_starts": 1}),
                           ("B-spline, default", {"rational": False})):
        out = []
        for data in (small, big):
            res, sec = timed(lambda d=data, o=options: kl.fit_surface(
                *d, n_knots=N_KNOTS, rng=0, **o), repeat)
            out.append((sec, res.n_evaluations))
        (s1, e1), (s2, e2) = out
        print(f"| {label} | {s1:.3f} | {e1} | {s2:.3f} | {e2} | {s2 / s1:.1f}x | "
              f"{(s2 / e2) / (s1 / e1):.1f}x |")
    print(f"\n{ratio_points:.2f}x the points; near-linear means a time ratio of about "
          f"{ratio_points:.1f}x or less (the default makes fewer starts on more points).")


COLD = """
import time
t0 = time.perf_counter()
import numpy as np
import knotlab as kl
t1 = time.perf_counter()
u = v = np.linspace(0, 1, 20)
z = np.sin(3 * u)[:, None] * np.cos(2 * v)[None, :]
rng = np.random.default_rng(0)
x, y = rng.uniform(0, 1, 300), rng.uniform(0, 1, 300)
kl.fit_surface(u, v, z, n_knots=2, rational=False, rng=0, n_starts=1)
t2 = time.perf_counter()
kl.fit_surface(u, v, z, n_knots=2, rng=0, n_starts=1)
kl.fit_surface(x, y, np.sin(3 * x) * y, n_knots=2, rng=0, n_starts=1)
t3 = time.perf_counter()
print(f"{t1 - t0:.1f} {t2 - t1:.1f} {t3 - t2:.1f}")
"""


def auto_table(seeds: int = 3) -> None:
    """``n_knots="auto"`` over ``rng=0..seeds-1`` on the 33 x 33 Franke grid: the pair picked,
    rss and CPU seconds (median) per call, B-spline and NURBS."""
    u, v, z = franke_grid(33)
    print(f"\n`n_knots='auto'`, Franke 33 x 33 grid, max_knots=6, rng=0..{seeds - 1} "
          f"({load()}):\n")
    print("| kind | pairs | rss (median) | CPU s per call (median) |")
    print("|---|---|---:|---:|")
    for rational in (False, True):
        pairs, rss, cpu = [], [], []
        for s in range(seeds):
            c0 = time.process_time()
            r = kl.fit_surface(u, v, z, n_knots="auto", rational=rational, rng=s, max_knots=6)
            cpu.append(time.process_time() - c0)
            pairs.append(r.n_knots)
            rss.append(r.rss)
        print(f"| {'NURBS' if rational else 'B-spline'} | {', '.join(map(str, pairs))} | "
              f"{np.median(rss):.6g} | {np.median(cpu):.2f} |", flush=True)


def cold_start() -> None:
    print(f"\nCold start (a fresh NUMBA_CACHE_DIR, {load()}):\n")
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):  # the first compiles into the empty cache, the second loads it
            out = subprocess.run([sys.executable, "-c", COLD], env=env, check=True,
                                 capture_output=True, text=True).stdout.split()
            runs.append([float(x) for x in out])
    (i1, b1, n1), (i2, b2, n2) = runs
    print(f"* empty cache: import {i1:.1f} s, first B-spline fit {b1:.1f} s, then the NURBS "
          f"kernels {n1:.1f} s (grid and scattered)")
    print(f"* cache filled: import {i2:.1f} s, first fit {b2:.1f} s, NURBS {n2:.1f} s")


def main(quick: bool = False) -> None:
    repeat = 1 if quick else 3
    # warm up the compiled kernels (numba cache) once
    kl.fit_surface(*franke_grid(12), n_knots=1, rng=0, n_starts=1)
    kl.fit_surface(*franke_grid(12), n_knots=1, rational=False, rng=0, n_starts=1)
    kl.fit_surface(*franke_scattered(200), n_knots=1, rng=0, n_starts=1)
    print("## Free-knot surfaces\n")
    exactness()
    franke_table(repeat)
    scaling(repeat)
    auto_table(1 if quick else 3)
    if not quick:
        cold_start()


if __name__ == "__main__":
    if "--auto" in sys.argv:
        auto_table()
    else:
        main(quick="--quick" in sys.argv)
