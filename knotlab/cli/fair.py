"""``knotlab fair``: fair one of the papers' shapes, every NURBS of a CAD file, or print the
paper's tables."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ._common import UsageError, print_json


def add(sub: Any) -> None:
    p = sub.add_parser("fair", help="fair a curve or patch by knot-vector annealing",
                       description="Fair one of the paper's shapes by annealing its knots "
                                   "(or print the results table with --table), or every "
                                   "NURBS curve and surface of MODEL.3dm / MODEL.json "
                                   "(--out; everything else in the file is kept).")
    p.add_argument("model", nargs="?", default=None, metavar="MODEL",
                   help="a .3dm (Rhino) or geomdl .json file: fair each of its NURBS curves "
                        "and surfaces, write the file with the new knots to --out")
    p.add_argument("--out", default=None, metavar="OUT",
                   help="with MODEL: the faired file (same format), written atomically")
    p.add_argument("--shape", default=None, help="shape name (default wave): curves "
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
    p.add_argument("--max-iterations", type=int, default=None,
                   help="refuse a longer schedule (default: kl.fair's, ten million)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--table", action="store_true",
                   help="fair every shape of the paper (each row kl.fair(shape, rng=--seed, "
                        "**the other flags)) and print Tables 1 and 2")
    p.set_defaults(func=run)


def _settings(args: argparse.Namespace) -> dict[str, Any]:
    """The keyword arguments of ``kl.fair`` the flags give (besides the shape and ``rng``)."""
    t0: Any = args.t0
    if t0 != "auto":
        try:
            t0 = float(t0)
        except ValueError:
            raise UsageError(f"--t0 must be 'auto' or a number, got {args.t0!r}") from None
    given = {} if args.max_iterations is None else {"max_iterations": args.max_iterations}
    return {**given, "metric": args.metric, "sampler": args.sampler, "cooling": args.cooling,
            "t0": t0, "k": args.k, "t_min": args.t_min, "bound": args.bound, "every": args.every,
            "move": args.move, "sweeps": args.sweeps}


def _point(args: argparse.Namespace) -> dict[str, Any]:
    """``{"point": [x, y, ...]}`` from ``--point`` (the distance metric's), or ``{}``."""
    if args.point is None:
        return {}
    try:
        return {"point": [float(v) for v in args.point.split(",")]}
    except ValueError:
        raise UsageError(f"--point must be numbers separated by commas, got {args.point!r}"
                         ) from None


def _table(args: argparse.Namespace) -> int:
    """``--table``: Tables 1 and 2, each row ``kl.fair(shape, rng=--seed, **the flags)``."""
    from ..experiments.tables import fairing_tables, format_table

    given = [flag for flag, value in (("--shape", args.shape), ("--kind", args.kind),
                                      ("--shape-seed", args.shape_seed),
                                      ("--point", args.point),
                                      ("--metric", None if args.metric == "curvature"
                                       else args.metric)) if value is not None]
    if given:
        raise UsageError(f"--table fairs every shape of the paper by its curvature integral; "
                         f"drop {', '.join(given)}")
    rows = fairing_tables(seed=args.seed, settings=_settings(args))
    if args.json:
        settings = {k: v for k, v in rows[0].settings.items()}
        print_json({"seed": args.seed, "settings": settings,
                    "rows": [r.as_dict() for r in rows]})
    else:
        sys.stdout.write(format_table(rows) + "\n")
    return 0


def run(args: argparse.Namespace) -> int:
    from .. import shapes
    from ..fairing.fair import fair

    if args.model is not None:
        return run_model(args)
    if args.out is not None:
        raise UsageError("--out needs a MODEL file (knotlab fair MODEL.3dm --out OUT.3dm)")
    if args.table:
        return _table(args)
    name = args.shape or "wave"
    kind, shape = shapes.named(name, args.kind, rng=args.shape_seed)
    res = fair(shape, rng=args.seed, **_settings(args), **_point(args))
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


def run_model(args: argparse.Namespace) -> int:
    """``knotlab fair MODEL --out OUT``: fair every native NURBS curve and surface of a CAD
    file, keep everything else, write OUT atomically; a JSON entry per object with --json."""
    import time

    from ..fairing.energy import check_metric
    from ..fairing.fair import check_settings, fair
    from ..geometry.nurbs import NurbsCurve
    from ..io import format_of, load

    for flag, given in (("--table", args.table), ("--shape", args.shape is not None),
                        ("--kind", args.kind is not None),
                        ("--shape-seed", args.shape_seed is not None)):
        if given:
            raise UsageError(f"{flag} does not go with a MODEL file")
    if args.out is None:
        raise UsageError(f"fairing {args.model} needs --out OUT (the faired file)")
    fmt = format_of(args.model)
    if format_of(args.out) != fmt:
        raise UsageError(f"--out {args.out} must be a .{fmt} file like {args.model}")
    options = {**_settings(args), **_point(args)}
    # settings that need no shape fail here (exit 2); what one shape cannot take is reported
    # for that object (an energy that is NaN on a degenerate patch, a curve-only metric)
    check_settings(**{k: v for k, v in options.items() if k not in ("metric", "point")})
    check_metric(options["metric"], NurbsCurve(np.zeros((2, 1)), degree=1))  # the name only
    start = time.perf_counter()
    try:
        model = load(args.model)
    except ImportError as exc:
        raise UsageError(str(exc)) from None
    # one independent stream per object, by its place in the file: reproducible per object
    streams = np.random.SeedSequence(args.seed).spawn(len(model.objects))
    entries, replace = [], {}
    for obj, stream in zip(model.objects, streams, strict=True):
        entry: dict[str, Any] = {"index": obj.index, "name": obj.name, "layer": obj.layer,
                                 "kind": obj.kind, "source": obj.source}
        reason = _not_faired(obj)
        if reason:
            entries.append({**entry, "status": "kept", "reason": reason})
            continue
        try:
            res = fair(obj.shape, rng=np.random.default_rng(stream), **options)
        except ValueError as exc:
            entries.append({**entry, "status": "kept", "reason": f"not faired: {exc}"})
            continue
        replace[obj.index] = res.shape
        entries.append({**entry, "status": "faired", "initial_energy": res.initial_energy,
                        "energy": res.energy, "iterations": res.n_iterations,
                        "evaluations": res.n_evaluations, "initial_knots": res.initial_free_knots,
                        "knots": res.free_knots, "seconds": res.seconds})
        if obj.kind == "surface":
            entries[-1]["n_knots_u"] = res.problem.n_free_u
    model.write(args.out, replace)
    seconds = time.perf_counter() - start
    if args.json:
        print_json({"file": str(args.model), "out": str(args.out), "metric": args.metric,
                    "faired": len(replace), "objects": entries, "seconds": seconds})
        return 0
    lines = [f"{args.model}: {len(replace)} of {len(entries)} objects faired -> {args.out}"]
    for e in entries:
        label = f"{e['index']:>3} {e['kind']:<7} {e['name'] or '-':<16.16} {e['source']:<13.13}"
        if e["status"] == "faired":
            change = 100.0 * (e["energy"] / e["initial_energy"] - 1.0) if e["initial_energy"] \
                else 0.0
            lines.append(f"{label} {e['initial_energy']:.6g} -> {e['energy']:.6g} "
                         f"({change:+.2f} %)")
        else:
            lines.append(f"{label} kept: {e['reason']}")
    lines.append(f"seconds {seconds:.3f}")
    sys.stdout.write("\n".join(lines) + "\n")
    return 0


def _not_faired(obj: Any) -> str:
    """Why an object of a model is kept as it is ("" when it is faired)."""
    if obj.kind == "other":
        return obj.note
    if not obj.native:
        return (f"a {obj.source}, not a NURBS in the file (its NURBS form is read, not "
                f"faired)")
    shape = obj.shape
    free = shape.interior_knots if obj.kind == "curve" else np.concatenate(shape.interior_knots)
    if free.size == 0:
        return "no interior knots to move"
    if shape.dim > 3:
        return f"dim={shape.dim}: the fairing metrics need 1 to 3 coordinates"
    return ""
