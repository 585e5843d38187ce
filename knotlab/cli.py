"""The ``knotlab`` command.

Every subcommand is a function ``_cmd_NAME(args) -> int`` registered by ``_add_NAME(sub)``.
Bad input (a ``ValueError``/``TypeError``/``OSError`` raised at the library's boundary, or an
argparse error) exits with status 2 and one line on stderr; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from typing import Any

import numpy as np


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


class UsageError(ValueError):
    """Bad command-line input that the library would not see (a file, a flag's format)."""


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def print_json(obj: dict) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(_jsonable(obj)) + "\n")


# --------------------------------------------------------------------------------------------
# subcommands
# --------------------------------------------------------------------------------------------
# (each subcommand: _add_NAME registers its arguments, _cmd_NAME runs it)


# --- fair (issue 3) --------------------------------------------------------------------------
def _add_fair(sub: Any) -> None:
    p = sub.add_parser("fair", help="fair a curve or patch by knot-vector annealing",
                       description="Fair one of the paper's shapes by annealing its knots "
                                   "(or print the results table with --table).")
    p.add_argument("--shape", default="wave", help="shape name (default wave): curves "
                   "wave, helix, gauss, circle; patches gauss, rugby, terrain, cloth, "
                   "question-mark")
    p.add_argument("--kind", choices=("curve", "surface"), default=None,
                   help="curve or surface, for names that are both (default: curve if the "
                        "name is a curve)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--shape-seed", type=int, default=None,
                   help="seed of the shape's control-point jitter (default: the fixed shape)")
    p.add_argument("--metric", default="curvature", help="energy (default curvature)")
    p.add_argument("--point", default=None, help="x,y[,z] for --metric distance")
    p.add_argument("--cooling", type=float, default=0.999, help="cooling factor (0.999)")
    p.add_argument("--t0", default="auto", help="initial temperature: auto or a number")
    p.add_argument("--k", type=float, default=1.0, help="Boltzmann constant (1.0)")
    p.add_argument("--t-min", type=float, default=None, help="final temperature "
                   "(default t0 * 1e-4)")
    p.add_argument("--bound", type=float, default=0.5, help="max knot displacement (0.5)")
    p.add_argument("--sampler", default="metropolis", help="metropolis or emcee")
    p.add_argument("--move", default="single", help="single or all (Metropolis)")
    p.add_argument("--sweeps", type=int, default=1, help="Metropolis steps per temperature")
    p.add_argument("--every", type=int, default=100, help="iterations per trace entry")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--table", action="store_true",
                   help="fair every shape and print the paper's Tables 1 and 2")
    p.set_defaults(func=_cmd_fair)


def _cmd_fair(args: argparse.Namespace) -> int:
    from . import shapes
    from .fairing import fair, format_table, results_table

    if args.table:
        rows = results_table(args.seed)
        if args.json:
            print_json({"rows": rows})
        else:
            sys.stdout.write(format_table(rows) + "\n")
        return 0
    name, kind = args.shape, args.kind
    if kind is None:
        if name not in shapes.CURVES and name not in shapes.SURFACES:
            raise ValueError(f"unknown shape {name!r}; valid curves: {', '.join(shapes.CURVES)};"
                             f" valid surfaces: {', '.join(shapes.SURFACES)}")
        kind = "curve" if name in shapes.CURVES else "surface"
    shape = (shapes.curve if kind == "curve" else shapes.surface)(name, rng=args.shape_seed)
    t0: Any = args.t0
    if t0 != "auto":
        try:
            t0 = float(t0)
        except ValueError:
            raise UsageError(f"--t0 must be 'auto' or a number, got {args.t0!r}") from None
    options: dict[str, Any] = {}
    if args.point is not None:
        try:
            options["point"] = [float(v) for v in args.point.split(",")]
        except ValueError:
            raise UsageError(f"--point must be numbers separated by commas, got {args.point!r}"
                             ) from None
    res = fair(shape, metric=args.metric, sampler=args.sampler, cooling=args.cooling, t0=t0,
               k=args.k, t_min=args.t_min, bound=args.bound, rng=args.seed, every=args.every,
               move=args.move, sweeps=args.sweeps, **options)
    if args.json:
        print_json({
            "shape": name, "kind": kind, "metric": args.metric,
            "initial_energy": res.initial_energy, "energy": res.energy,
            "iterations": res.n_iterations, "evaluations": res.n_evaluations,
            "knots": res.knots, "initial_knots": res.initial_knots, "t0": res.t0,
            "initial_acceptance": res.initial_acceptance, "seconds": res.seconds,
        })
        return 0
    rows = [
        ("shape", f"{kind} {name}"), ("metric", str(args.metric)),
        ("initial energy", f"{res.initial_energy:.6g}"), ("energy", f"{res.energy:.6g}"),
        ("change", f"{-100 * res.improvement:+.2f} %"), ("iterations", str(res.n_iterations)),
        ("evaluations", str(res.n_evaluations)), ("t0", f"{res.t0:.4g}"),
        ("initial acceptance", f"{res.initial_acceptance:.2f}"),
        ("initial knots", np.array2string(res.initial_knots, precision=4, separator=", ")),
        ("knots", np.array2string(res.knots, precision=4, separator=", ")),
        ("seconds", f"{res.seconds:.3f}"),
    ]
    width = max(len(k) for k, _ in rows)
    sys.stdout.write("".join(f"{k:<{width}}  {v}\n" for k, v in rows))
    return 0


# --- sweep (issue 7) -------------------------------------------------------------------------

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


def _add_sweep(sub) -> None:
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
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args) -> int:
    import time

    from .sweep import sweep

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


# --- report (issue 7) ------------------------------------------------------------------------


def _add_report(sub) -> None:
    p = sub.add_parser(
        "report",
        help="write one self-contained HTML report (the papers' tables and figures)",
        description="Recompute the fairing paper's Tables 1-2 and Figures 6-7, the free-knot "
        "fits (titanium, W-form) against FITPACK's knots and the Metropolis/emcee comparison, "
        "and write them to one HTML file that opens offline.",
    )
    p.add_argument("--out", required=True, help="the HTML file to write")
    p.add_argument("--quick", action="store_true", help="fast settings (well under a minute)")
    p.add_argument("--sweep", metavar="RESULTS.csv", help="add a sweep's heat maps")
    p.add_argument("--seed", type=int, default=0, help="seed of every random choice")
    p.add_argument("--sections", metavar="S1,S2",
                   help="a subset of fairing,fit,samplers (default all; '' for none)")
    p.set_defaults(func=_cmd_report)


def _cmd_report(args) -> int:
    import time
    from pathlib import Path

    from .report import ReportError, build_report

    if args.sweep is not None and not Path(args.sweep).is_file():
        raise UsageError(f"--sweep file {args.sweep!r} not found")
    if args.seed < 0:
        raise UsageError(f"--seed must be >= 0, got {args.seed}")
    sections = None if args.sections is None else [
        s.strip() for s in args.sections.split(",") if s.strip()]
    start = time.perf_counter()
    try:
        path = build_report(args.out, quick=args.quick, sweep=args.sweep, seed=args.seed,
                            sections=sections, strict=True)
    except ReportError as exc:  # the report is written, with the failures shown in it
        sys.stderr.write(f"knotlab report: error: {str(exc).splitlines()[0]}\n")
        return 1
    sys.stdout.write(f"wrote {path} ({path.stat().st_size / 1e6:.1f} MB) in "
                     f"{time.perf_counter() - start:.1f} s\n")
    return 0



# --- fit (issue 4) ---------------------------------------------------------------------------
def _add_fit(sub: Any) -> None:
    p = sub.add_parser(
        "fit", help="fit a NURBS or B-spline with free knots to CSV data",
        description="Least-squares NURBS (default) or B-spline (--bspline) with free knots. "
                    "DATA.csv: a header row, then rows t,x1[,x2,...]; with --params every "
                    "column is a coordinate and the parameters are computed.")
    p.add_argument("data", metavar="DATA.csv", help="CSV file with a header row")
    p.add_argument("--knots", required=True,
                   help="number of free interior knots, or 'auto' (BIC)")
    p.add_argument("--degree", type=int, default=3, help="degree (default 3)")
    p.add_argument("--bspline", action="store_true", help="B-spline instead of NURBS")
    p.add_argument("--alpha", type=float, default=1e9, help="penalty weight (default 1e9)")
    p.add_argument("--eps", type=float, default=1e-3,
                   help="minimum knot gap as a fraction of the domain (default 1e-3)")
    p.add_argument("--params", choices=("uniform", "chord", "centripetal"), default=None,
                   help="compute the parameters of a point cloud (all columns coordinates)")
    p.add_argument("--strategy", choices=("multistart", "equidistant"), default="multistart",
                   help="global multi-start (default) or the paper's equidistant start")
    p.add_argument("--starts", type=int, default=None, help="number of starts (default auto)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", metavar="OUT.html", default=None,
                   help="write a self-contained bokeh plot of data and fit")
    p.set_defaults(func=_cmd_fit)


def _cmd_fit(args: argparse.Namespace) -> int:
    import time

    from .data import read_csv
    from .fit import fit

    if args.knots == "auto":
        n_knots: int | str = "auto"
    else:
        try:
            n_knots = int(args.knots)
        except ValueError:
            raise UsageError(f"--knots must be an integer or 'auto', got {args.knots!r}") from None
    t, pts = read_csv(args.data)
    params: Any = t
    if args.params is not None:
        pts = np.column_stack([t, pts])
        params = args.params
    t0 = time.perf_counter()
    res = fit(params, pts, n_knots=n_knots, degree=args.degree, rational=not args.bspline,
              alpha=args.alpha, eps=args.eps, rng=args.seed, strategy=args.strategy,
              n_starts=args.starts)
    seconds = time.perf_counter() - t0
    c = res.curve
    if args.plot:
        _fit_plot(args.plot, res.params, pts, c)
    if args.json:
        out = {"rss": res.rss, "knots": c.interior_knots, "weights": c.weights,
               "control_points": c.control_points, "degree": c.degree,
               "full_knots": c.knots, "n_knots": res.n_knots,
               "n_evaluations": res.n_evaluations, "aic": res.aic, "bic": res.bic,
               "seconds": seconds}
        if res.criterion is not None:
            out["criterion"] = dict(res.criterion)
        print_json(out)
    else:
        kind = "B-spline" if args.bspline else "NURBS"
        sys.stdout.write(
            f"{kind} degree {c.degree}, {res.n_knots} interior knots, {len(t)} points\n"
            f"rss        {res.rss:.10g}\n"
            f"knots      {np.array2string(c.interior_knots, precision=6, separator=', ')}\n"
            f"evaluations {res.n_evaluations}, seconds {seconds:.3f}\n")
    return 0


def _fit_plot(path: str, params: np.ndarray, pts: np.ndarray, curve: Any) -> None:
    """Data and fitted curve as one self-contained bokeh HTML file (bokeh imported here)."""
    try:
        from bokeh.embed import file_html
        from bokeh.plotting import figure
        from bokeh.resources import INLINE
    except ImportError:
        raise UsageError("--plot needs bokeh (pip install bokeh)") from None
    pts = np.asarray(pts, dtype=float).reshape(len(params), -1)
    lo, hi = curve.domain
    u = np.linspace(lo, hi, 1000)
    xy = curve.evaluate(u)
    fig = figure(title="knotlab fit", width=800, height=450)
    if pts.shape[1] == 1:
        fig.scatter(params, pts[:, 0], size=5, legend_label="data")
        fig.line(u, xy[:, 0], line_width=2, color="firebrick", legend_label="fit")
        knots = curve.interior_knots
        fig.scatter(knots, curve.evaluate(knots)[:, 0], marker="triangle", size=9,
                    color="black", legend_label="knots")
    else:
        fig.scatter(pts[:, 0], pts[:, 1], size=5, legend_label="data")
        fig.line(xy[:, 0], xy[:, 1], line_width=2, color="firebrick", legend_label="fit")
        kp = curve.evaluate(curve.interior_knots)
        fig.scatter(kp[:, 0], kp[:, 1], marker="triangle", size=9, color="black",
                    legend_label="knots")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(file_html(fig, INLINE, "knotlab fit"))


def build_parser() -> argparse.ArgumentParser:
    """The ``knotlab`` argument parser with every subcommand."""
    parser = _Parser(prog="knotlab", description="Knot-vector optimisation for NURBS.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, obj in sorted(globals().items()):
        if name.startswith("_add_") and callable(obj):
            obj(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``knotlab`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, OSError, UsageError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"knotlab {args.command}: error: {msg}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"knotlab {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
