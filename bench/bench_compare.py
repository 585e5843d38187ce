"""Metropolis against emcee on the paper's four curves at an equal energy-evaluation budget.

Prints, per curve, the tidy table of :func:`knotlab.compare_samplers` (one row per sampler and
seed), a per-sampler summary (median / quartiles of the best energy, gap to the best known,
evaluations to come within 0.5 %, wall time and its ratio to Metropolis' single-knot moves),
which sampler wins at equal budget, and whether the best emcee run comes within 2 % of
Metropolis' best (the issue's goal).

    .venv/bin/python bench/bench_compare.py [--budget 10000] [--seeds 3] [--shapes wave ...]
                                            [--samplers NAME ...] [--brief]
"""

from __future__ import annotations

import argparse
import time

import pandas as pd

import knotlab as kl
from knotlab.experiments.compare import DEFAULT_SAMPLERS, summarize


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=10_000, help="energy evaluations per run")
    ap.add_argument("--seeds", type=int, default=3, help="seeds per sampler")
    ap.add_argument("--shapes", nargs="+", default=list(kl.shapes.CURVES))
    ap.add_argument("--samplers", nargs="+", default=list(DEFAULT_SAMPLERS))
    ap.add_argument("--brief", action="store_true", help="summaries only, not every run")
    args = ap.parse_args()
    pd.set_option("display.width", 200)
    pd.set_option("display.max_columns", 20)
    pd.set_option("display.precision", 4)

    seeds = list(range(args.seeds))
    verdicts = []
    start = time.perf_counter()
    for name in args.shapes:
        t = time.perf_counter()
        df = kl.compare_samplers(name, args.samplers, seeds, args.budget, n_points=100)
        ndim = len(kl.shapes.curve(name).interior_knots)
        print(f"\n=== {name}: {ndim} free knots, budget {args.budget} evaluations, "
              f"{len(seeds)} seeds, initial energy {df['initial_energy'].iloc[0]:.3f}, "
              f"t0 {df['t0'].iloc[0]:.4g} ({time.perf_counter() - t:.1f} s)")
        if not args.brief:
            cols = ["sampler", "seed", "best_energy", df.attrs["within_column"],
                    df.attrs["improvement_column"], "n_evaluations", "seconds", "gap_percent"]
            print(df[cols].to_string(index=False))
        s = summarize(df)
        base = "metropolis-single" if "metropolis-single" in s.index else s.index[0]
        s["time_ratio"] = s["median_seconds"] / s.loc[base, "median_seconds"]
        shown = s[["median", "q25", "q75", "min", "median_gap_percent", "reached",
                   "median_evaluations_to_within", "median_evaluations_to_improvement",
                   "median_seconds", "time_ratio", "rank"]]
        print(shown.rename(columns={
            "median_gap_percent": "gap%", "median_evaluations_to_within": "evals_to_0.5%",
            "median_evaluations_to_improvement": "evals_to_95%_impr",
            "median_seconds": "seconds", "time_ratio": "time_vs_" + base}).to_string())
        winner = s["median"].idxmin()
        metro = s[s.index.str.startswith("metropolis")]
        ens = s[s.index.str.startswith("emcee")]
        line = f"{name}: winner at equal budget (median best energy): {winner}"
        if len(metro) and len(ens):
            m_best, e_best = metro["min"].min(), ens["min"].min()
            e_med = ens["median"].min()
            m_med = metro["median"].min()
            gap = 100 * (e_best - m_best) / abs(m_best)
            gap_med = 100 * (e_med - m_med) / abs(m_med)
            line += (f"; best emcee run vs best Metropolis run: {gap:+.3f} % "
                     f"({'within' if gap <= 2 else 'NOT within'} 2 %); best emcee median vs "
                     f"best Metropolis median: {gap_med:+.3f} %")
        print(line)
        verdicts.append(line)
    print("\n=== verdicts")
    for v in verdicts:
        print(v)
    print(f"total {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
