"""``knotlab sweep``: a grid of fair/fit settings times seeds, one CSV row per run."""

from __future__ import annotations

import sys
from typing import Any

from ._common import UsageError, print_json

_SWEEP_LISTS = (
    # (flag, parameter, help)
    ("--shape", "shape", "shape names (default wave), e.g. wave,helix"),
    ("--kind", "kind", "curve or surface (for names that are both, e.g. gauss)"),
    ("--metric", "metric", "fairness metrics, e.g. curvature,length"),
    ("--sampler", "sampler", "metropolis,emcee"),
    ("--cooling", "cooling", "cooling factors, e.g. 0.99,0.995,0.999"),
    ("--t0", "t0", "start temperatures, e.g. auto,1,10"),
    ("--k", "k", "Boltzmann constants"),
    ("--t-min", "t_min", "final temperatures"),
    ("--bound", "bound", "knot bounds"),
    ("--sweeps", "sweeps", "Metropolis sweeps per iteration"),
    ("--data", "data", "fit data: titanium, w_form or a CSV path (with --task fit)"),
    ("--n-knots", "n_knots", "numbers of interior knots (with --task fit)"),
    ("--alpha", "alpha", "order-penalty weights (with --task fit)"),
    ("--eps", "eps", "order-penalty margins (with --task fit)"),
    ("--degree", "degree", "spline degrees"),
)


def _sweep_value(text: str) -> Any:
    text = text.strip()
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def _sweep_list(flag: str, text: str) -> list[Any]:
    items = [s for s in text.split(",")]
    if not text.strip() or any(not s.strip() for s in items):
        raise UsageError(f"{flag} wants a comma-separated list of values, got {text!r}")
    return [_sweep_value(s) for s in items]


def add(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a grid of fair/fit parameters times seeds; one CSV row per run",
        description="Run every combination of the given comma-separated values once per seed, "
        "locally (a process pool) or on a Dask cluster (--scheduler). Rows are appended to --out "
        "as runs finish; a rerun skips the configurations already there.",
    )
    p.add_argument("--task", choices=("fair", "fit"), default="fair")
    for flag, _, help_ in _SWEEP_LISTS:
        p.add_argument(flag, metavar="V1,V2,...", help=help_)
    p.add_argument("--set", action="append", default=[], metavar="NAME=V1,V2",
                   help="any other keyword of fair/fit, e.g. --set sweeps=1,2 (repeatable)")
    p.add_argument("--seeds", type=int, default=1, metavar="N", help="seeds per configuration")
    p.add_argument("--first-seed", type=int, default=0, metavar="S", help="seeds S..S+N-1")
    p.add_argument("--out", required=True, help="results CSV (appended to; resumes a sweep)")
    p.add_argument("--scheduler", metavar="ADDR", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--workers", type=int, metavar="N",
                   help="local worker processes (0: in this process; default: in this "
                   "process for short sweeps, else one per core)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print a JSON summary")
    p.set_defaults(func=run)


def run(args) -> int:
    import time

    from ..experiments.sweep import sweep

    grid: dict[str, Any] = {}
    for flag, name, _ in _SWEEP_LISTS:
        text = getattr(args, name)
        if text is not None:
            grid[name] = _sweep_list(flag, text)
    for item in args.set:
        name, sep, text = item.partition("=")
        if not sep or not name.strip().isidentifier():
            raise UsageError(f"--set wants NAME=V1,V2,..., got {item!r}")
        grid[name.strip()] = _sweep_list(f"--set {name}", text)
    if args.task == "fair":
        grid.setdefault("shape", ["wave"])
    if args.seeds < 1 or args.first_seed < 0:
        raise UsageError(f"--seeds must be >= 1 and --first-seed >= 0, got {args.seeds}, "
                         f"{args.first_seed}")
    if args.workers is not None and args.workers < 0:
        raise UsageError(f"--workers must be >= 0, got {args.workers}")
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    start = time.perf_counter()
    df = sweep(grid, task=args.task, seeds=seeds, out=args.out, workers=args.workers,
               scheduler=args.scheduler, progress=not args.quiet)
    failed = int((df["error"].astype(str) != "").sum())
    seconds = time.perf_counter() - start
    if args.json:
        print_json({"runs": len(df), "failed": failed, "out": str(args.out), "seconds": seconds})
    else:
        value = "rss" if args.task == "fit" else "energy"
        best = df[value].astype(float).min() if len(df) > failed else float("nan")
        sys.stdout.write(f"{len(df)} runs ({failed} failed) in {args.out}; "
                         f"best {value} {best:.6g}; {seconds:.1f} s\n")
    return 0
