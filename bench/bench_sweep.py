"""Sweep throughput: 1 worker process against 2 on the same 40-run fairing sweep.

The ratio is only meaningful on an otherwise idle machine: the load average is printed.

Prints runs per second for each, the ratio (goal: 2 workers >= 1.7x the throughput of 1 on a
2-core machine), the in-process time of the same runs, and the cold time (pool start included).
The pools are warmed up first (workers spawned, knotlab imported, numba caches loaded), so the
ratio measures the sweep itself.

    .venv/bin/python bench/bench_sweep.py [--runs-per-config N]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import time
from concurrent.futures import ProcessPoolExecutor, wait

from knotlab.experiments.sweep import sweep

GRID = {"shape": ["wave", "helix", "gauss", "circle"], "cooling": [0.999, 0.9995]}


def _warm(delay: float) -> int:
    from knotlab.fairing.fair import fair
    from knotlab.shapes import curve

    for name in GRID["shape"]:
        fair(curve(name), cooling=0.5, rng=0)
    time.sleep(delay)  # keep this worker busy so the next warm-up goes to another one
    return os.getpid()


def _spin(n: int) -> int:
    """Pure CPU work (the peer: what two processes get from this machine at best)."""
    acc = 0
    for i in range(n):
        acc = (acc + i * i) % 1_000_003
    return acc


def _spin_rate(ex: ProcessPoolExecutor, tasks: int = 40, n: int = 600_000) -> float:
    t = time.perf_counter()
    list(ex.map(_spin, [n] * tasks))
    return tasks / (time.perf_counter() - t)


def _pool(n: int) -> ProcessPoolExecutor:
    ex = ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn"))
    pids = {f.result() for f in wait([ex.submit(_warm, 0.5) for _ in range(2 * n)]).done}
    if len(pids) != n:
        print(f"  (warm-up reached {len(pids)} of {n} workers)")
    return ex


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds per configuration (default 5)")
    args = ap.parse_args()
    n_runs = args.seeds * len(GRID["shape"]) * len(GRID["cooling"])
    print(f"sweep: {n_runs} fairing runs ({len(GRID['shape'])} curves x cooling "
          f"{GRID['cooling']} x {args.seeds} seeds), os.cpu_count()={os.cpu_count()}")

    _warm(0.0)
    t = time.perf_counter()
    local = sweep(GRID, seeds=args.seeds, workers=0)
    t_local = time.perf_counter() - t
    print(f"  in-process      : {t_local:7.2f} s  {n_runs / t_local:6.2f} runs/s "
          f"(mean run {local['seconds'].mean() * 1e3:.0f} ms)")

    rates, spins = {}, {}
    for n in (1, 2):
        with _pool(n) as ex:
            t = time.perf_counter()
            df = sweep(GRID, seeds=args.seeds, executor=ex)
            secs = time.perf_counter() - t
            spins[n] = _spin_rate(ex)
        bad = int((df["error"] != "").sum())
        rates[n] = n_runs / secs
        print(f"  {n} worker{'s' if n > 1 else ' '} (warm) : {secs:7.2f} s  {rates[n]:6.2f} runs/s"
              f"  (mean run {df['seconds'].mean() * 1e3:.0f} ms; {bad} failed)")
        same = (df.sort_values(["shape", "cooling", "seed"])["energy"].to_numpy()
                == local.sort_values(["shape", "cooling", "seed"])["energy"].to_numpy()).all()
        print(f"                    same energies as in-process: {bool(same)}")

    t = time.perf_counter()
    sweep(GRID, seeds=args.seeds, workers=2)
    t_cold = time.perf_counter() - t
    print(f"  2 workers (cold, pool start included): {t_cold:7.2f} s  "
          f"{n_runs / t_cold:6.2f} runs/s")
    print(f"throughput ratio 2 workers / 1 worker: {rates[2] / rates[1]:.2f}x (goal >= 1.7x)")
    print(f"peer, same pools, pure-CPU spin tasks: {spins[2] / spins[1]:.2f}x "
          "(what 2 processes get from this machine right now)")
    load = ", ".join(f"{v:.1f}" for v in os.getloadavg())
    print(f"load average now: {load} (other processes on a {os.cpu_count()}-core machine take "
          "cores from the 2-worker pool; a run's mean time above shows it)")


if __name__ == "__main__":
    main()
