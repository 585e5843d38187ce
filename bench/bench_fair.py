"""Fairing benchmarks: compiled annealing vs a geomdl loop, patch speed, dual_annealing,
subspace annealing. Prints figures; asserts nothing.

    .venv/bin/python bench/bench_fair.py [--quick]

Goals (issue 3): <= 3 us per iteration for a 7-point planar cubic at dt = 0.1 and >= 100x the
same Metropolis loop on geomdl; <= 0.25 s per 1000 iterations on the 7x7 Gauss patch at
tessellation 5.
"""

from __future__ import annotations

import argparse
import math
import os
import time

import numpy as np

import knotlab as kl
from knotlab import shapes
from knotlab.fairing.anneal import GeometricCooling, Metropolis, auto_temperature
from knotlab.fairing.problem import FairingProblem


def seven_point_cubic() -> kl.NurbsCurve:
    return kl.NurbsCurve(np.array([[0, 0], [1, 1.2], [2, -0.9], [3, 1.1], [4, -1.0], [5, 0.8],
                                   [6, 0]], float))


def _best_of(f, repeat: int = 5) -> float:
    return min(f() for _ in range(repeat))


def compiled_per_iteration(problem: FairingProblem, n_iter: int,
                           t0: float) -> tuple[float, float, int]:
    """Wall and CPU seconds per iteration of the compiled loop (chunks of 1000 iterations)."""
    factor = math.exp(math.log(1e-4) / n_iter)
    sch = GeometricCooling(t0, factor)

    def once(clock) -> float:
        start = clock()
        for _ in Metropolis().states(problem, sch, 0, every=1000):
            pass
        return (clock() - start) / sch.n_iterations

    list(Metropolis().states(problem, GeometricCooling(t0, 0.9), 0, every=10))  # warm up
    return (_best_of(lambda: once(time.perf_counter)), _best_of(lambda: once(time.process_time)),
            sch.n_iterations)


def geomdl_per_iteration(curve: kl.NurbsCurve, n_iter: int, t0: float, dt: float = 0.1,
                         clock=time.perf_counter) -> float:
    """The same Metropolis loop (single-knot moves, box, geometric cooling) on geomdl."""
    g = curve.to_geomdl()
    lo, hi = curve.domain
    params = np.linspace(lo, hi, round((hi - lo) / dt) + 1).tolist()
    p = curve.degree
    x = np.array(curve.interior_knots, dtype=float)
    lower, upper = x - 0.5, x + 0.5
    head, tail = [lo] * (p + 1), [hi] * (p + 1)

    def phi(xx: np.ndarray) -> float:
        g.knotvector = head + xx.tolist() + tail
        pts = np.asarray(g.evaluate_list(params))
        d = np.diff(pts, axis=0)
        cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
        dot = np.sum(d[:-1] * d[1:], axis=1)
        return float(np.degrees(np.arctan2(np.abs(cross), dot)).sum())

    rng = np.random.default_rng(0)
    e = phi(x)
    t = t0
    start = clock()
    for _ in range(n_iter):
        j = rng.integers(x.size)
        xn = x.copy()
        xn[j] += 0.25 * (2 * rng.random() - 1)
        if lower[j] <= xn[j] <= upper[j] and np.all(np.diff(xn) > 0):
            en = phi(xn)
            if en <= e or rng.random() < math.exp(-(en - e) / t):
                x, e = xn, en
        t *= 0.999
    return (clock() - start) / n_iter


def mean_sd(a) -> str:
    a = np.asarray(a, float)
    return f"{a.mean():9.2f} +- {a.std(ddof=1):6.2f}"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer seeds")
    args = ap.parse_args()
    seeds = range(3 if args.quick else 8)
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(timings scale with contention)")

    print("== 1. 7-point planar cubic, curvature at dt = 0.1 (41 points), single-knot moves")
    c = seven_point_cubic()
    pr = FairingProblem(c)
    t0 = auto_temperature(pr, 0)
    per_it, cpu_it, n_it = compiled_per_iteration(pr, 20000, t0)
    per_geomdl = geomdl_per_iteration(c, 300, t0)
    cpu_geomdl = geomdl_per_iteration(c, 300, t0, clock=time.process_time)
    print("                       wall time        CPU time of this process")
    print(f"   knotlab (numba) : {per_it * 1e6:8.2f} us/it   {cpu_it * 1e6:8.2f} us/it   "
          f"({n_it} iterations, best of 5)")
    print(f"   geomdl loop     : {per_geomdl * 1e6:8.1f} us/it   {cpu_geomdl * 1e6:8.1f} us/it   "
          "(300 iterations)")
    print(f"   speed-up        : {per_geomdl / per_it:8.0f}x      {cpu_geomdl / cpu_it:8.0f}x      "
          "(goal: <= 3 us, >= 100x)")
    X = pr.x0 + np.random.default_rng(1).uniform(-0.5, 0.5, (20000, pr.ndim))
    pr.energy_batch(X[:2])
    tb = _best_of(lambda: (lambda s: (pr.energy_batch(X), time.perf_counter() - s)[1])(
        time.perf_counter()))
    print(f"   energy_batch    : {tb / len(X) * 1e6:8.2f} us/evaluation (20000 rows)")
    slow = Metropolis(compiled=False)
    sch = GeometricCooling(t0, 0.99)
    s0 = time.perf_counter()
    list(slow.states(pr, sch, 0, every=100))
    per_py = (time.perf_counter() - s0) / sch.n_iterations
    print(f"   Python reference loop (compiled energy): {per_py * 1e6:7.1f} us/iteration "
          f"-> the compiled loop is {per_py / per_it:.0f}x faster")

    print("\n== 2. 7x7 Gauss patch, curvature at tessellation 5 (21 x 21 grid)")
    s = shapes.surface("gauss")
    ps = FairingProblem(s)
    t0s = auto_temperature(ps, 0)
    per_its, cpu_its, n_its = compiled_per_iteration(ps, 3000, t0s)
    print(f"   knotlab (numba) : {per_its * 1000:8.3f} s per 1000 iterations wall, "
          f"{cpu_its * 1000:.3f} s CPU ({n_its} iterations; goal <= 0.25 s; the paper: "
          "about 240 s)")

    print(f"   load average now: {os.getloadavg()[0]:.2f}")

    print("\n== 3. Metropolis annealing vs scipy.optimize.dual_annealing, same evaluations")
    from scipy.optimize import dual_annealing

    for label, shp, cool in (("curve wave", shapes.curve("wave"), 0.999),
                             ("patch gauss", shapes.surface("gauss"), 0.997)):
        prob = FairingProblem(shp)
        ours, theirs, evals = [], [], []
        start = time.perf_counter()
        for seed in seeds:
            r = kl.fair(shp, cooling=cool, rng=seed, every=1000)
            ours.append(r.energy)
            evals.append(r.n_evaluations)
        t_ours = time.perf_counter() - start
        big = 10.0 * prob.energy(prob.x0)  # a finite penalty outside the feasible set

        def f(x, prob=prob, big=big):
            e = prob.energy(x)
            return e if np.isfinite(e) else big

        start = time.perf_counter()
        for seed, n in zip(seeds, evals, strict=True):
            d = dual_annealing(f, list(zip(prob.lower, prob.upper, strict=True)), maxfun=n,
                               seed=seed, x0=np.array(prob.x0))
            theirs.append(d.fun)
        t_theirs = time.perf_counter() - start
        ours_m, theirs_m = np.mean(ours), np.mean(theirs)
        winner = "knotlab" if ours_m < theirs_m else "dual_annealing"
        print(f"   {label:12s} start {prob.energy(prob.x0):8.2f}; {int(np.mean(evals))} "
              f"evaluations, {len(ours)} seeds")
        print(f"      knotlab Metropolis : {mean_sd(ours)}   ({t_ours:6.2f} s)")
        print(f"      dual_annealing     : {mean_sd(theirs)}   ({t_theirs:6.2f} s)")
        print(f"      lower mean energy  : {winner}")

    print("\n== 4. Subspace annealing (blocks of knots in turn), same iterations, mean +- sd")
    cases = [
        ("curve wave", shapes.curve("wave"), 0.999,
         [("all knots", None), ("windows of 2", 2), ("windows of 3", 3)]),
        ("patch gauss", shapes.surface("gauss"), 0.997,
         [("all knots", None), ("u then v", "uv")]),
        ("patch terrain", shapes.surface("terrain"), 0.997,
         [("all knots", None), ("u then v", "uv")]),
    ]
    for label, shp, cool, variants in cases:
        print(f"   {label} (cooling {cool}):")
        for name, blocks in variants:
            for move in ("single", "all"):
                es, ts = [], []
                for seed in seeds:
                    r = kl.fair(shp, cooling=cool, rng=seed, blocks=blocks, move=move,
                                every=500)
                    es.append(r.energy)
                    ts.append(r.seconds)
                print(f"      {name:13s} move={move:6s}: best {mean_sd(es)}   "
                      f"{np.mean(ts):6.2f} s/run")


if __name__ == "__main__":
    main()
