"""Free-knot fit benchmarks: quality and speed against SciPy peers measured in the same run.

Run: ``.venv/bin/python bench/bench_fit.py`` (add ``--quick`` to skip the 1e6-point case,
``--cold`` for the cold-start figures only (``--repeat N`` fresh caches each, default 2),
``--cases`` for the benchmark-set table only (``bench/fit_cases``, issue 13; ``--seeds N``
adds the share of ``rng=0..N-1`` within 5 % of the best known), ``--effort`` for what more
starts buy there, ``--auto`` for the ``n_knots="auto"`` picks per seed only). Prints
README-ready Markdown tables, the scaling figures, the seconds between two states of a large
fit (how soon a Stop takes effect) and the cold-start times of ``knotlab fit`` in fresh,
empty ``NUMBA_CACHE_DIR``s (with what each compiles, and LLVM's share); asserts nothing.

Peers
-----
* The benchmark set (``--cases``): per case the default call's median and spread over
  ``rng=0..4`` against the best known rss, FITPACK at the same count and the SciPy multistart
  peer of ``find_best_known.py`` (``least_squares`` over softmax-gap knots, iterated local
  search) given ``--peer-seconds`` per case, as imported from there.
* SciPy FITPACK knots: ``scipy.interpolate.generate_knots`` (the first knot vector with the
  requested interior count) + ``make_lsq_spline``.
* Gauss-Newton from equidistant knots (the BSFK-style local method): SciPy's
  ``least_squares(method="lm")`` on the interior knots, residuals of ``make_lsq_spline``
  (variable projection), 2-point finite-difference Jacobian.
* knotlab ``strategy="equidistant"``: the paper's method (LM on the knots from equidistant).
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from bench_fair import _COMPILES  # (bench/ is on sys.path when this script runs)
from scipy.interpolate import generate_knots, make_lsq_spline
from scipy.optimize import least_squares

import knotlab as kl


def timed(fn, repeat=5):
    """(result, median seconds) of ``repeat`` calls."""
    out, times = None, []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def clamped(x, interior, k=3):
    return np.r_[[x[0]] * (k + 1), interior, [x[-1]] * (k + 1)]


def rss_lsq(x, y, interior):
    spl = make_lsq_spline(x, y, clamped(x, interior), 3)
    return float(np.sum((spl(x) - y) ** 2))


def scipy_fitpack(x, y, n_knots):
    for t in generate_knots(x, y, s=1e-12 * np.sum(y**2)):
        if len(t) - 8 >= n_knots:
            break
    spl = make_lsq_spline(x, y, t, 3)
    return float(np.sum((spl(x) - y) ** 2)), len(t) - 8


def gauss_newton_equidistant(x, y, n_knots):
    a, b = x[0], x[-1]

    def resid(z):
        inner = np.sort(np.clip(z, a, b))
        try:
            spl = make_lsq_spline(x, y, clamped(x, inner), 3)
        except (np.linalg.LinAlgError, ValueError):
            return np.full(x.size, 1e3)
        return spl(x) - y

    z0 = np.linspace(a, b, n_knots + 2)[1:-1]
    sol = least_squares(resid, z0, method="lm")
    return rss_lsq(x, y, np.sort(np.clip(sol.x, a, b))), sol.nfev


def _sub():
    from knotlab.fitting._search import SUBSAMPLE

    return SUBSAMPLE


def smooth_data(m, rng):
    t = np.sort(rng.uniform(0, 1, m))
    y = (np.sin(12 * t) * np.exp(-2 * t) + 10 * np.maximum(t - 0.6, 0) ** 2
         + rng.normal(0, 0.05, m))
    return t, y


def _child_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _run(args, cache) -> tuple[float, float, str]:
    """(wall seconds, CPU seconds, stdout) of a fresh Python process with its own numba cache."""
    env = dict(os.environ, NUMBA_CACHE_DIR=cache)
    c0, t0 = _child_cpu(), time.perf_counter()
    out = subprocess.run([sys.executable, *args], env=env, capture_output=True, text=True,
                         check=True).stdout
    return time.perf_counter() - t0, _child_cpu() - c0, out


def _instrumented(code, args, tmp):
    """The output lines of ``python -c CODE fit ARGS`` (``knotlab fit ARGS`` with hooks) in a
    fresh, empty numba cache under ``tmp``."""
    out = subprocess.run([sys.executable, "-c", code, "fit", *args], check=True, text=True,
                         capture_output=True,
                         env=dict(os.environ, NUMBA_CACHE_DIR=tempfile.mkdtemp(dir=tmp)))
    return [line for line in out.stdout.splitlines() if line]


def _compiles(label, args, tmp):
    """The functions ``knotlab fit ARGS`` compiles in an empty cache (numba's compile events,
    :data:`bench_fair._COMPILES`): count, CPU seconds, any compiled twice, the largest."""
    rows = [line.split(" ", 1) for line in _instrumented(_COMPILES, args, tmp)]
    names = [name for _, name in rows]
    twice = sorted({name for name in names if names.count(name) > 1})
    print(f"\n{label}: {len(rows)} functions compiled, {sum(float(t) for t, _ in rows):.2f} s "
          f"CPU in all; compiled more than once: {', '.join(twice) or 'none'}; the largest "
          "(own seconds): " + ", ".join(f"{name} {float(t):.2f}" for t, name in rows[:6]))


#: ``python -c _LLVM ARGS`` runs ``knotlab ARGS`` with LLVM's share of the compilation timed
#: (CPU seconds): llvmlite's module and function pass managers, and numba's emission of each
#: library's machine code (``JITCodeLibrary._finalize_specific``); prints ``name seconds count``
_LLVM = """
import contextlib, os, sys, time
import llvmlite.binding.newpassmanagers as npm
from numba.core import codegen
took = {}
def timed(cls, name, key):
    orig = getattr(cls, name)
    def wrapper(*args):
        t = time.process_time()
        try:
            return orig(*args)
        finally:
            s, n = took.get(key, (0.0, 0))
            took[key] = (s + time.process_time() - t, n + 1)
    setattr(cls, name, wrapper)
timed(npm.ModulePassManager, "run", "module-passes")
timed(npm.FunctionPassManager, "run", "function-passes")
timed(codegen.JITCodeLibrary, "_finalize_specific", "emission")
from knotlab.cli import main
with contextlib.redirect_stdout(open(os.devnull, "w")):
    main(sys.argv[1:])
for key, (s, n) in took.items():
    print(key, s, n)
"""


def _llvm_share(label, args, tmp):
    """LLVM's part of ``knotlab fit ARGS``'s compilation in an empty cache (:data:`_LLVM`)."""
    rows = {k: (float(sec), int(n)) for k, sec, n in
            (line.split() for line in _instrumented(_LLVM, args, tmp))}
    print(f"{label}, LLVM (CPU s): " + ", ".join(f"{k} {sec:.2f} in {n} runs"
                                                 for k, (sec, n) in rows.items()))


def cold_start(repeat=2):
    """``knotlab fit titanium.csv --knots 5`` (NURBS, and ``--bspline``) in empty caches: the
    run of least CPU of ``repeat`` (``--repeat N``), each in a fresh cache, then warm; then
    the functions each call compiles."""
    print("\n## Cold start: `knotlab fit titanium.csv --knots 5`, empty NUMBA_CACHE_DIR\n")
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "titanium.csv"
        x, y = kl.data.titanium()
        np.savetxt(csv, np.column_stack([x, y]), delimiter=",", header="t,y", comments="")
        print("| call | cold wall s | cold CPU s | warm wall s | warm CPU s | load |")
        print("|---|---:|---:|---:|---:|---:|")
        calls = (("NURBS (default)", []), ("B-spline `--bspline`", ["--bspline"]))
        for label, extra in calls:
            best = None
            for i in range(repeat):
                cache = tempfile.mkdtemp(dir=tmp, prefix=f"cache{i}")
                args = ["-m", "knotlab", "fit", str(csv), "--knots", "5", *extra]
                cold = _run(args, cache)
                warm = _run(args, cache)
                if best is None or cold[1] < best[0][1]:
                    best = (cold, warm)
            (cw, cc, _), (ww, wc, _) = best
            print(f"| {label} | {cw:.1f} | {cc:.1f} | {ww:.2f} | {wc:.2f} | "
                  f"{os.getloadavg()[0]:.1f} |")
        for label, extra in calls:
            _compiles(label, [str(csv), "--knots", "5", *extra], tmp)
            _llvm_share(label, [str(csv), "--knots", "5", *extra], tmp)
        code = "\n".join([
            "import time", "t = time.perf_counter()", "import knotlab as kl",
            "x, y = kl.data.titanium()", "print('import', time.perf_counter() - t)",
            "for r in (False, True):",
            "    kl.fit(x, y, n_knots=5, rational=r, rng=0)",
            "    print(r, time.perf_counter() - t)"])
        cache = tempfile.mkdtemp(dir=tmp, prefix="first")
        _run(["-c", code], cache)  # fill the cache
        _, _, out = _run(["-c", code], cache)
        stamps = dict(line.split() for line in out.splitlines())
        t_imp, t_b, t_n = (float(stamps[k]) for k in ("import", "False", "True"))
        print(f"\nwarm cache, fresh process: import {t_imp:.2f} s, first B-spline fit "
              f"{t_b - t_imp:.2f} s, then the first NURBS fit {t_n - t_b:.2f} s")


def stop_latency(m=100_000, repeat=2):
    """Seconds between two states of a large fit (a Stop takes effect at the next one)."""
    print(f"\n## Seconds between two states, {m:,} points, 10 knots (Stop latency)\n")
    t, y = smooth_data(m, np.random.default_rng(0))
    for rational in (False, True):
        gaps, total = [], []
        for _ in range(repeat):
            run = kl.fit_states(t, y, n_knots=10, rational=rational, rng=0)
            t0 = prev = time.perf_counter()
            g = []
            for _state in run:
                now = time.perf_counter()
                g.append(now - prev)
                prev = now
            gaps.append(max(g))
            total.append(prev - t0)
        kind = "NURBS" if rational else "B-spline"
        print(f"{kind}: longest wait for a state {min(gaps):.3f} s (fit {min(total):.2f} s, "
              f"{len(g)} states; load {os.getloadavg()[0]:.1f})")


def _ratios(t, y, case, best, seeds, **kw):
    """rss / ``best`` and CPU seconds of ``kl.fit`` at ``rng=seeds`` (``kw``: more options)."""
    ratios, cpu = [], []
    for s in seeds:
        c0 = time.process_time()
        res = kl.fit(t, y, n_knots=case.n_knots, degree=case.degree, rational=case.rational,
                     rng=s, **kw)
        cpu.append(time.process_time() - c0)
        ratios.append(res.rss / best)
    return np.array(ratios), np.array(cpu)


def cases_table(peer_seconds=5.0, repeats=3, seeds=5):
    """The benchmark set: knotlab's default call against the best known, FITPACK, the peer;
    with ``seeds > 5`` also the share of ``rng=0..seeds-1`` within 5 % of the best known."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import find_best_known as fbk
    import fit_cases as fc

    x, y = kl.data.titanium()
    kl.fit(x, y, n_knots=5, rational=False, rng=0)  # load the compiled kernels first
    kl.fit(x, y, n_knots=5, rng=0)
    print(f"\n## The benchmark set (bench/fit_cases): default call, median over rng=0..4 "
          f"(1-minute load average {os.getloadavg()[0]:.1f} at the start, 2 cores)\n")
    more = f" within 5 % (rng=0..{seeds - 1}) | median, rng=0..{seeds - 1} |" if seeds > 5 else ""
    print("| case | degree, knots, m | best known rss | knotlab median / best | spread / best "
          "| s per fit (CPU) | FITPACK / best | SciPy peer / best (s) |" + more)
    print("|---|---|---:|---:|---|---:|---:|---:|" + ("---:|---:|" if seeds > 5 else ""))
    ratios, worst = [], 0.0
    for c in fc.CASES:
        t, yy = c.load()
        best = c.best_known().rss
        d = fbk.default_calls(t, yy, c, repeats, clock=time.process_time)
        rss, secs = d["rss"], d["seconds_min_of_repeats"]
        fp = fbk.fitpack(t, yy, c)
        fp_rss = fp.get("rss_nurbs_on_fitpack_knots", fp.get("rss", np.nan))
        fp_note = "" if fp.get("n_knots", c.n_knots) == c.n_knots else f" ({fp['n_knots']} knots)"
        peer = fbk.Peer(t, yy, c.degree, c.n_knots, c.rational)
        t0 = time.perf_counter()
        found, runs = fbk.peer_search(peer, peer_seconds, np.random.default_rng(0),
                                      [np.linspace(peer.a, peer.b, c.n_knots + 2)[1:-1]])
        peer_s = time.perf_counter() - t0
        peer_rss = min(fbk.rss_fixed(t, yy, kn, c.degree, c.rational)
                       for _, kn in fbk._distinct_top(found, 3))
        med = float(np.median(rss))
        ratios.append(med / best)
        worst = max(worst, float(np.median(secs)))
        extra = ""
        if seeds > 5:
            r = np.concatenate([np.array(rss) / best,
                                _ratios(t, yy, c, best, range(5, seeds))[0]])
            extra = f" {np.sum(r <= 1.05)} of {seeds} | {np.median(r):.3f} |"
        print(f"| {c.name} | {c.degree}, {c.n_knots}, {t.size}"
              f"{', NURBS' if c.rational else ''} | {best:.6g} | {med / best:.3f} | "
              f"{min(rss) / best:.3f}-{max(rss) / best:.3f} | {np.median(secs):.3f} | "
              f"{fp_rss / best:.3f}{fp_note} | {peer_rss / best:.3f} ({peer_s:.1f} s, "
              f"{runs} runs) |" + extra, flush=True)
    print(f"\n{sum(r <= 1.05 for r in ratios)} of {len(ratios)} cases within 5 % of the best "
          f"known; slowest median fit {worst:.3f} s CPU; load average at the end "
          f"{os.getloadavg()[0]:.1f}")


def effort_table(factors=(1, 3, 10), seeds=5):
    """What more effort buys on the benchmark set: per case, the share of the default call's
    CPU time spent on the count asked for (the counts below it are fitted first, each with
    its default search: ``rss(n + 1) <= rss(n)`` by construction), then the median over
    ``rng=0..seeds-1`` of rss / best known and the CPU seconds per fit with ``n_starts`` =
    ``factors`` times the default starts of that count (the counts below keep theirs)."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import fit_cases as fc

    x, y = kl.data.titanium()
    kl.fit(x, y, n_knots=5, rational=False, rng=0)  # load the compiled kernels first
    kl.fit(x, y, n_knots=5, rng=0)
    print(f"\n## More effort on the benchmark set: n_starts of the count asked for, median over "
          f"rng=0..{seeds - 1} (1-minute load average {os.getloadavg()[0]:.1f} at the start, "
          "2 cores)\n")
    print("| case | share of the default call's CPU on the count asked for | "
          + " | ".join(f"{f}x starts: median / best (CPU s)" for f in factors) + " |")
    print("|---|---:|" + "---:|" * len(factors))
    for c in fc.CASES:
        t, yy = c.load()
        best = c.best_known().rss
        c0 = prev = time.process_time()
        mine = 0.0
        run = kl.fit_states(t, yy, n_knots=c.n_knots, degree=c.degree, rational=c.rational,
                            rng=0)
        starts = run._default_starts(c.n_knots)  # the library's own default for that count
        for state in run:
            now = time.process_time()
            if state.free_knots.size == c.n_knots:
                mine += now - prev
            prev = now
        cells = []
        for f in factors:
            r, cpu = _ratios(t, yy, c, best, range(seeds), n_starts=f * starts)
            cells.append(f"{np.median(r):.3f} ({np.median(cpu):.2f})")
        print(f"| {c.name} ({starts} starts) | {mine / (prev - c0):.0%} | "
              + " | ".join(cells) + " |", flush=True)
    print(f"load average at the end {os.getloadavg()[0]:.1f}")


def auto_table(seeds=5):
    """``n_knots="auto"`` per seed: the count picked, median CPU seconds and rss per call, on
    titanium (NURBS, the default, and cubic and degree 4 B-splines) and the benchmark set's
    data with each case's degree and kind."""
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import fit_cases as fc

    x, y = kl.data.titanium()
    kl.fit(x, y, n_knots=2, rational=False, rng=0)  # load the compiled kernels first
    kl.fit(x, y, n_knots=2, rng=0)
    runs = [("titanium, cubic NURBS", x, y, 3, True), ("titanium, cubic B-spline", x, y, 3, False),
            ("titanium, degree 4 B-spline", x, y, 4, False)]
    for c in fc.CASES:
        if not c.name.startswith("titanium"):
            runs.append((c.name, *c.load(), c.degree, c.rational))
    print(f"\n## n_knots='auto' over rng=0..{seeds - 1} (1-minute load average "
          f"{os.getloadavg()[0]:.1f}, 2 cores)\n")
    print("| data | picks | CPU s per call (median) | rss (median) |")
    print("|---|---|---:|---:|")
    for name, t, yy, d, r in runs:
        picks, cpu, rss = [], [], []
        for s in range(seeds):
            c0 = time.process_time()
            res = kl.fit(t, yy, n_knots="auto", degree=d, rational=r, rng=s)
            cpu.append(time.process_time() - c0)
            picks.append(res.n_knots)
            rss.append(res.rss)
        print(f"| {name} | {', '.join(map(str, picks))} | {np.median(cpu):.2f} | "
              f"{np.median(rss):.6g} |", flush=True)


def main(quick=False):
    rng = np.random.default_rng(0)
    x, y = kl.data.titanium()
    # warm up the compiled kernels (numba cache) once
    kl.fit(x, y, n_knots=5, rational=False, rng=0)
    kl.fit(*kl.data.w_form(rng=0), n_knots=4, rng=0)
    kl.fit(*smooth_data(20000, rng), n_knots=10, rational=False, rng=0)

    print("## Titanium (de Boor), 49 points, cubic, 5 free interior knots\n")
    rows = []
    res, sec = timed(lambda: kl.fit(x, y, n_knots=5, rational=False, rng=0))
    rows.append(("knotlab `fit(x, y, n_knots=5, rational=False)` (default multi-start)",
                 res.rss, sec, res.n_evaluations))
    res_n, sec_n = timed(lambda: kl.fit(x, y, n_knots=5, rng=0))
    rows.append(("knotlab NURBS `fit(x, y, n_knots=5)`", res_n.rss, sec_n, res_n.n_evaluations))
    res_e, sec_e = timed(lambda: kl.fit(x, y, n_knots=5, rational=False,
                                        strategy="equidistant"))
    rows.append(("knotlab `strategy=\"equidistant\"` (the paper's LM)", res_e.rss, sec_e,
                 res_e.n_evaluations))
    (r_gn, nfev), sec_gn = timed(lambda: gauss_newton_equidistant(x, y, 5), repeat=3)
    rows.append(("Gauss-Newton from equidistant knots (SciPy `least_squares` lm)", r_gn, sec_gn,
                 nfev))
    (r_fp, _), sec_fp = timed(lambda: scipy_fitpack(x, y, 5))
    rows.append(("SciPy `generate_knots` + `make_lsq_spline`", r_fp, sec_fp, None))
    r_eq = rss_lsq(x, y, np.linspace(x[0], x[-1], 7)[1:-1])
    rows.append(("equidistant knots, no search", r_eq, None, None))
    print("| method | rss | seconds | evaluations |")
    print("|---|---:|---:|---:|")
    for name, rss_i, sec_i, ev in rows:
        s_i = "" if sec_i is None else f"{sec_i:.4f}"
        e_i = "" if ev is None else str(ev)
        print(f"| {name} | {rss_i:.6f} | {s_i} | {e_i} |")
    print(f"\nknotlab B-spline knots: {np.round(res.free_knots, 1)}; best known rss 0.007653")
    print(f"knotlab vs SciPy FITPACK knots: rss ratio {res.rss / r_fp:.3f}, "
          f"time ratio {sec / sec_fp:.1f}x")
    print(f"knotlab vs Gauss-Newton from equidistant: rss ratio {res.rss / r_gn:.3f}, "
          f"time ratio {sec / sec_gn:.2f}x")

    print("\n## W-form (75 points, noise amplitude 0.1), NURBS, 4 free knots, default call\n")
    t, p = kl.data.w_form(rng=1)
    rw, sw = timed(lambda: kl.fit(t, p, n_knots=4, rng=0), repeat=7)
    rb, sb = timed(lambda: kl.fit(t, p, n_knots=4, rational=False, rng=0), repeat=7)
    print(f"NURBS:    rss {rw.rss:.5f}  {sw * 1e3:.1f} ms  ({rw.n_evaluations} solves; "
          f"the paper: 12 s)")
    print(f"B-spline: rss {rb.rss:.5f}  {sb * 1e3:.1f} ms")

    print("\n## Cost against the number of points (B-spline, 10 free knots, default call)\n")
    print("| points | knotlab s | knotlab rss | SciPy FITPACK knots s | SciPy rss |")
    print("|---:|---:|---:|---:|---:|")
    secs = {}
    for m in (10**4, 10**5):
        tt, yy = smooth_data(m, rng)
        r, s = timed(lambda tt=tt, yy=yy: kl.fit(tt, yy, n_knots=10, rational=False, rng=0),
                     repeat=3)
        (rf, _), sf = timed(lambda tt=tt, yy=yy: scipy_fitpack(tt, yy, 10), repeat=1)
        secs[m] = s
        print(f"| {m:,} | {s:.3f} | {r.rss:.4f} | {sf:.3f} | {rf:.4f} |")
    print(f"\n1e4 -> 1e5 points: {secs[10**5] / secs[10**4]:.1f}x the time (target <= 12x; "
          f"above {_sub():,} points the global search runs on a thinned copy, then LM steps on "
          f"all points)")
    fixed = {}
    for m in (10**4, 10**5, 10**6) if not quick else (10**4, 10**5):
        tt, yy = smooth_data(m, rng)
        r, s = timed(lambda tt=tt, yy=yy: kl.fit(tt, yy, n_knots=10, rational=False,
                                                 strategy="equidistant", max_evaluations=60),
                     repeat=3 if m < 10**6 else 1)
        fixed[m] = s / r.n_evaluations
    print("fixed work (LM from equidistant knots, <= 60 solves), seconds per solve: "
          + ", ".join(f"{m:,}: {v * 1e3:.2f} ms" for m, v in fixed.items())
          + f"; 1e4 -> 1e5: {fixed[10**5] / fixed[10**4]:.1f}x")
    if not quick:
        tt, yy = smooth_data(10**6, rng)
        r, s = timed(lambda: kl.fit(tt, yy, n_knots=20, rational=False, rng=0), repeat=1)
        print(f"1e6 points, 20 knots: {s:.2f} s, rss {r.rss:.3f}, {r.n_evaluations} solves "
              f"(target <= 10 s)")


def cli() -> None:
    """Parse the options (an unknown one is refused, ``--help`` lists them) and run."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    only = ap.add_mutually_exclusive_group()
    only.add_argument("--cases", action="store_true", help="the benchmark-set table only")
    only.add_argument("--cold", action="store_true", help="the cold-start figures only")
    only.add_argument("--auto", action="store_true", help="the n_knots='auto' table only")
    only.add_argument("--effort", action="store_true",
                      help="what more starts buy on the benchmark set, only")
    ap.add_argument("--seeds", type=int, default=5,
                    help="--cases: seeds rng=0..N-1 for the within-5%% share (default 5)")
    ap.add_argument("--quick", action="store_true", help="skip the 1e6-point case")
    ap.add_argument("--repeat", type=int, default=2,
                    help="fresh-cache runs per cold start (default 2)")
    ap.add_argument("--peer-seconds", type=float, default=5.0,
                    help="the SciPy multistart peer's budget per case (default 5)")
    args = ap.parse_args()
    if args.seeds < 5:
        ap.error(f"--seeds must be at least 5 (the median is over rng=0..4), got {args.seeds}")
    if args.cases:
        cases_table(args.peer_seconds, seeds=args.seeds)
        return
    if args.effort:
        effort_table()
        return
    if args.auto:
        auto_table()
        return
    if not args.cold:
        main(quick=args.quick)
        cases_table(args.peer_seconds)
        auto_table()
        stop_latency()
    cold_start(args.repeat)


if __name__ == "__main__":
    cli()
