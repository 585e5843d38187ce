"""``knotlab fair``: fair one of the papers' shapes, or print the paper's tables."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ._common import UsageError, print_json


def add(sub: Any) -> None:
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
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from .. import shapes
    from ..fairing.fair import fair, format_table, results_table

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
            "knots": res.free_knots, "initial_knots": res.initial_free_knots, "t0": res.t0,
            "initial_acceptance": res.initial_acceptance, "seconds": res.seconds,
        })
        return 0
    rows = [
        ("shape", f"{kind} {name}"), ("metric", str(args.metric)),
        ("initial energy", f"{res.initial_energy:.6g}"), ("energy", f"{res.energy:.6g}"),
        ("change", f"{-100 * res.improvement:+.2f} %"), ("iterations", str(res.n_iterations)),
        ("evaluations", str(res.n_evaluations)), ("t0", f"{res.t0:.4g}"),
        ("initial acceptance", f"{res.initial_acceptance:.2f}"),
        ("initial knots", np.array2string(res.initial_free_knots, precision=4, separator=", ")),
        ("knots", np.array2string(res.free_knots, precision=4, separator=", ")),
        ("seconds", f"{res.seconds:.3f}"),
    ]
    width = max(len(k) for k, _ in rows)
    sys.stdout.write("".join(f"{k:<{width}}  {v}\n" for k, v in rows))
    return 0
