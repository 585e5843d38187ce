"""Fairing benchmarks. Prints figures; asserts nothing.

    .venv/bin/python bench/bench_fair.py [--quick] [--only 1,5,6,7]

1. compiled annealing vs the same loop on geomdl (7-point cubic);  2. the 7x7 Gauss patch;
3. Metropolis vs scipy.optimize.dual_annealing;  4. subspace annealing;
5. scaling with the shape's size (issue 12): curves of 7, 25, 100 and 400 control points, patches
   of 7x7, 15x15 and 30x30, the incremental single-knot loop against the full-recomputation loop
   timed in the same run (goals: 400 points <= 3x the 7-point curve, 30x30 <= 8x the 7x7 patch);
6. the schedule on 100-point curves: the default call against a 10x longer schedule;
7. cold start: first calls in a fresh NUMBA_CACHE_DIR each, the minimum of ``--repeat`` (3)
   runs, next to the same call with the cache filled (goal: ``knotlab fair --shape wave``
   <= 6 s), and the functions the fair call compiles (numba's compile events).

Times are the minimum of several repeats; CPU time (``time.process_time``) is printed next to
wall time because the machine is shared.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import subprocess
import sys
import tempfile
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


def random_curve(n: int, seed: int = 0) -> kl.NurbsCurve:
    """A random planar cubic with ``n`` control points (unit-spaced default knots)."""
    g = np.random.default_rng(seed)
    return kl.NurbsCurve(np.c_[np.arange(n, dtype=float), g.normal(0.0, 1.0, n)])


def random_patch(n: int, seed: int = 0) -> kl.NurbsSurface:
    """A random bicubic ``n x n`` height field over the unit grid."""
    g = np.random.default_rng(seed)
    X, Y = np.meshgrid(np.arange(n, dtype=float), np.arange(n, dtype=float), indexing="ij")
    return kl.NurbsSurface(np.stack([X, Y, g.normal(0.0, 0.5, X.shape)], -1))


def wave_curve(n: int) -> kl.NurbsCurve:
    """The paper's wave with ``n`` control points (as :func:`knotlab.shapes.curve`)."""
    g = np.random.default_rng(2004)
    y = np.where(np.arange(n) % 2 == 0, -1.0, 1.0)
    y[0] = y[-1] = 0.0
    return kl.NurbsCurve(np.c_[np.arange(n, dtype=float), 0.6 * y] + g.normal(0, 0.06, (n, 2)))


def loop_cost(problem: FairingProblem, sampler: Metropolis, n_iter: int,
              repeat: int = 3) -> tuple[float, float, float]:
    """(wall, CPU) seconds per iteration of ``sampler`` on ``problem``, min of ``repeat``, and
    the energy evaluations per iteration (proposals outside the box are not evaluated)."""
    factor = math.exp(math.log(0.5) / n_iter)
    sch = GeometricCooling(1.0, factor, 0.5)
    list(sampler.states(problem, GeometricCooling(1.0, 0.5, 0.4), 0, every=10))  # warm up
    walls, cpus = [], []
    for _ in range(repeat):
        w, c = time.perf_counter(), time.process_time()
        last = None
        for last in sampler.states(problem, sch, 0, every=10**7):  # noqa: B007
            pass
        walls.append((time.perf_counter() - w) / sch.n_iterations)
        cpus.append((time.process_time() - c) / sch.n_iterations)
    return min(walls), min(cpus), last.n_evaluations / sch.n_iterations


def scaling(quick: bool) -> None:
    print("== 5. Cost per iteration against the size of the shape (curvature, single-knot moves)")
    print("   incremental: the default loop; full: the same knot moves with a full recomputation")
    print("   per proposal (Metropolis(move='all', blocks=1, block_iterations=1): one knot each);")
    print("   evals/it: energy evaluations per iteration of the incremental loop (a proposal")
    print("   outside the box is not evaluated), CPU/eval: its CPU time per evaluation")
    full = Metropolis(move="all", blocks=1, block_iterations=1)
    rep = 2 if quick else 3
    for kind, sizes, make, n_iter in (("curve", (7, 25, 100, 400), random_curve, 20000),
                                      ("patch", (7, 15, 30), random_patch, 1500)):
        print(f"   {kind:5s}  {'size':>7s} {'incremental us/it':>22s} {'full us/it':>22s} "
              f"{'x smallest (CPU)':>17s} {'speed-up':>9s} {'evals/it':>9s} "
              f"{'CPU/eval':>9s} {'x smallest':>11s}")
        first = first_eval = None
        for n in sizes:
            pr = FairingProblem(make(n))
            iw, ic, evals = loop_cost(pr, Metropolis(), n_iter, rep)
            fw, fc, _ = loop_cost(pr, full, max(50, n_iter // (n * n if kind == "patch" else n)),
                                  rep)
            first = ic if first is None else first
            per_eval = ic / evals
            first_eval = per_eval if first_eval is None else first_eval
            size = f"{n}" if kind == "curve" else f"{n}x{n}"
            print(f"          {size:>7s} {iw * 1e6:9.2f} wall {ic * 1e6:7.2f} CPU "
                  f"{fw * 1e6:9.2f} wall {fc * 1e6:7.2f} CPU {ic / first:12.2f}x "
                  f"{fc / ic:8.1f}x {evals:9.3f} {per_eval * 1e6:9.2f} "
                  f"{per_eval / first_eval:10.2f}x")
    print(f"   load average now: {os.getloadavg()[0]:.2f}")


def move_costs(quick: bool) -> None:
    """Per single-knot move of the patch curvature: u- and v-moves, all rejected or all
    accepted, and the grid lines each move recomputes."""
    from numba import njit

    from knotlab.fairing._kernels import full_energy
    from knotlab.fairing._metric import accept, delta, reject

    @njit(cache=True)
    def drive(M, x, js, vs, acc):
        lines = 0
        for i in range(js.shape[0]):
            j = js[i]
            delta(M, j, vs[i])
            lines += M.pending[2] - M.pending[1] + 1
            if acc[i]:
                accept(M)
                x[j] = vs[i]
            else:
                reject(M, j, x[j])
        return lines

    print("   patch curvature per move (min of 5; moves of a random knot by up to +-0.4 of its "
          "spans): CPU us per move (grid lines recomputed per move)")
    for n in (7, 30):
        pr = FairingProblem(random_patch(n))
        nfu = n - 4
        cells = []
        for which in "uv":
            for p_acc in (0.0, 1.0):
                n_moves = (20000 if n == 7 else 2000) // (2 if quick else 1)
                g = np.random.default_rng(1)
                lo, hi = (0, nfu) if which == "u" else (nfu, pr.ndim)
                js = g.integers(lo, hi, n_moves)
                vs = pr.x0[js] + 0.4 * pr.spans[js] * (2.0 * g.random(n_moves) - 1.0)
                acc = g.random(n_moves) < p_acc
                best = math.inf
                for _ in range(5):
                    M, x = pr.record(pr.x0), pr.x0.copy()
                    full_energy(M)
                    t = time.process_time()
                    lines = drive(M, x, js, vs, acc)
                    best = min(best, (time.process_time() - t) / n_moves)
                cells.append(f"{which} {'accepted' if p_acc else 'rejected'} {best * 1e6:6.1f} "
                             f"({lines / n_moves:.1f})")
        print(f"   {n}x{n} (grid {M.points.shape[0]}x{M.points.shape[1]}): " + ", ".join(cells))


def schedule(quick: bool) -> None:
    print("\n== 6. The schedule on 100-point curves: default call vs a 10x longer schedule")
    seeds = range(4 if quick else 8)
    for name, c in (("wave, 100 points", wave_curve(100)), ("random, 100 points",
                                                            random_curve(100))):
        for sweeps in (1, "auto"):
            gaps, t_def, t_long = [], 0.0, 0.0
            for seed in seeds:
                t = time.process_time()
                a = kl.fair(c, rng=seed, sweeps=sweeps).energy
                t_def += time.process_time() - t
                t = time.process_time()
                b = kl.fair(c, rng=seed, sweeps=sweeps, cooling=0.9999).energy
                t_long += time.process_time() - t
                gaps.append(100.0 * (a - b) / b)
            within = sum(g <= 1.0 for g in gaps)
            print(f"   {name:18s} sweeps={sweeps!s:4s}: default {t_def / len(gaps):5.2f} s, 10x "
                  f"{t_long / len(gaps):5.2f} s CPU per run; default above the 10x run by "
                  + " ".join(f"{g:.2f}%" for g in gaps) + f"  ({within}/{len(gaps)} within 1 %)")


def _timed_run(code: list[str], cache: str) -> tuple[float, float]:
    """Wall and CPU (user + system) seconds of a subprocess using the numba cache ``cache``."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    subprocess.run(code, env=env, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _fresh_run(code: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of a subprocess with an empty numba cache."""
    with tempfile.TemporaryDirectory() as cache:
        return _timed_run(code, cache)


def _warm_run(code: list[str]) -> tuple[float, float]:
    """Wall and CPU seconds of a subprocess whose numba cache a first run filled."""
    with tempfile.TemporaryDirectory() as cache:
        _timed_run(code, cache)
        return _timed_run(code, cache)


#: Run in a fresh cache: ``knotlab ARGS`` (``python -c _COMPILES ARGS``; here ``fair --shape
#: wave``, bench_fit.py: ``fit``) with numba's compile events recorded; prints one line per
#: compiled function (CPU seconds of its own compilation, callees
#: excluded; its name).
_COMPILES = """
import contextlib, os, sys, time
from numba.core import event

class Rec(event.Listener):
    def __init__(self):
        self.stack, self.rows = [], []
    def on_start(self, ev):
        self.stack.append([time.process_time(), 0.0])
    def on_end(self, ev):
        start, inner = self.stack.pop()
        took = time.process_time() - start
        if self.stack:
            self.stack[-1][1] += took
        d = ev.data["dispatcher"]
        self.rows.append((took - inner, getattr(d, "py_func", d).__qualname__))

rec = Rec()
event.register("numba:compile", rec)
from knotlab.cli import main
with contextlib.redirect_stdout(open(os.devnull, "w")):
    main(sys.argv[1:])
for took, name in sorted(rec.rows, reverse=True):
    print(f"{took:.3f} {name}")
"""


def cold_start(repeat: int) -> None:
    print(f"\n== 7. Cold start: each command in a fresh NUMBA_CACHE_DIR, min of {repeat} runs "
          "(wall / CPU seconds); warm: the same command with the cache filled")
    knotlab = [sys.executable, "-m", "knotlab"]
    cases = [
        ("python -c 'import knotlab'", [sys.executable, "-c", "import knotlab"]),
        ("kl.energy(wave)", [sys.executable, "-c", "import knotlab as kl; "
                                                   "kl.energy(kl.shapes.curve('wave'))"]),
        ("knotlab fair --shape wave", [*knotlab, "fair", "--shape", "wave"]),
        ("knotlab fair --shape gauss --kind surface",
         [*knotlab, "fair", "--shape", "gauss", "--kind", "surface"]),
        ("knotlab fair --shape wave --sampler emcee",
         [*knotlab, "fair", "--shape", "wave", "--sampler", "emcee", "--cooling", "0.99"]),
    ]
    for label, code in cases:
        runs = [_fresh_run(code) for _ in range(repeat)]
        warm_wall, warm_cpu = _warm_run(code)
        wall, cpu = min(w for w, _ in runs), min(c for _, c in runs)
        print(f"   {label:44s} {wall:6.2f} s wall {cpu:6.2f} s CPU; warm {warm_wall:5.2f} / "
              f"{warm_cpu:5.2f} s   "
              f"(load {os.getloadavg()[0]:.1f})")
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", _COMPILES, "fair", "--shape", "wave"],
                             check=True, text=True,
                             capture_output=True,
                             env=dict(os.environ, NUMBA_CACHE_DIR=cache)).stdout.split("\n")
    rows = [line.split(" ", 1) for line in out if line]
    print(f"   knotlab fair --shape wave compiles {len(rows)} functions, "
          f"{sum(float(t) for t, _ in rows):.2f} s CPU in all; the largest (own seconds): "
          + ", ".join(f"{name} {float(t):.2f}" for t, name in rows[:6]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer seeds")
    ap.add_argument("--only", default="1,2,3,4,5,6,7", help="sections to run, e.g. 5,7")
    ap.add_argument("--repeat", type=int, default=3, help="fresh-cache runs per cold start")
    args = ap.parse_args()
    only = {int(x) for x in args.only.split(",")}
    seeds = range(3 if args.quick else 8)
    print(f"load average at start: {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores "
          "(timings scale with contention)")
    if only & {1, 2}:
        papers_shapes()
    if 3 in only:
        versus_dual_annealing(seeds)
    if 4 in only:
        subspaces(seeds)
    if 5 in only:
        scaling(args.quick)
        move_costs(args.quick)
    if 6 in only:
        schedule(args.quick)
    if 7 in only:
        cold_start(args.repeat)


def papers_shapes() -> None:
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


def versus_dual_annealing(seeds) -> None:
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


def subspaces(seeds) -> None:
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
