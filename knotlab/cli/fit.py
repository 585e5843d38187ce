"""``knotlab fit``: a NURBS or B-spline with free knots fitted to CSV data."""

from __future__ import annotations

import argparse
import sys
from typing import Any

import numpy as np

from ._common import UsageError, print_json


def add(sub: Any) -> None:
    p = sub.add_parser(
        "fit", help="fit a NURBS or B-spline with free knots to CSV data",
        description="Least-squares NURBS (default) or B-spline (--bspline) with free knots. "
                    "DATA.csv: a header row, then rows t,x1[,x2,...]; with --params every "
                    "column is a coordinate and the parameters are computed.")
    p.add_argument("data", metavar="DATA.csv", help="CSV file with a header row")
    p.add_argument("--knots", required=True,
                   help="number of free interior knots, or 'auto' (BIC); with --surface N "
                        "or NU,NV")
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
    p.add_argument("--out", metavar="OUT.3dm|OUT.json", default=None,
                   help="write the fitted curve to a .3dm (Rhino) or geomdl .json file; a "
                        "scalar fit y(t) goes into a .3dm as the plane curve (t, y(t))")
    p.add_argument("--surface", action="store_true",
                   help="fit a surface: columns u, v, z[, ...] (or x, y, z); --knots N, NU,NV "
                        "or auto; a full grid of (u, v) pairs is fitted as a grid; a scalar "
                        "z(u, v) goes into a .3dm as the surface (u, v, z(u, v))")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.surface:
        return run_surface(args)
    import time

    from ..data import read_csv
    from ..fitting.curve import fit

    if args.knots == "auto":
        n_knots: int | str = "auto"
    else:
        try:
            n_knots = int(args.knots)
        except ValueError:
            raise UsageError(f"--knots must be an integer or 'auto', got {args.knots!r}") from None
    if args.out:
        from ..io import format_of

        format_of(args.out)  # an unknown suffix fails before the fit, not after it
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
    if args.out:
        _write_fit(args.out, c, args.data)
    if args.plot:
        _fit_plot(args.plot, res.params, pts, c)
    if args.json:
        out = {"rss": res.rss, "knots": c.interior_knots, "weights": c.weights,
               "control_points": c.control_points, "degree": c.degree,
               "full_knots": c.knots, "n_knots": res.n_knots,
               "iterations": len(res.trace["iteration"]), "evaluations": res.n_evaluations,
               "aic": res.aic, "bic": res.bic, "seconds": seconds}
        _print_json(out, args, res)
    else:
        kind = "B-spline" if args.bspline else "NURBS"
        sys.stdout.write(
            f"{kind} degree {c.degree}, {res.n_knots} interior knots, {len(t)} points\n"
            f"rss        {res.rss:.10g}\n"
            f"knots      {np.array2string(c.interior_knots, precision=6, separator=', ')}\n"
            f"evaluations {res.n_evaluations}, seconds {seconds:.3f}\n")
    return 0


def _print_json(out: dict, args: argparse.Namespace, res: Any) -> None:
    """A fit's JSON object, with the file written (``--out``) and the criterion table (auto)."""
    if args.out:
        out["out"] = str(args.out)
    if res.criterion is not None:
        out["criterion"] = dict(res.criterion)
    print_json(out)


def _fit_plot(path: str, params: np.ndarray, pts: np.ndarray, curve: Any) -> None:
    """Data and fitted curve as one self-contained bokeh HTML file (bokeh imported here)."""
    try:
        from bokeh.embed import file_html
        from bokeh.plotting import figure
        from bokeh.resources import INLINE
    except ImportError:
        raise UsageError("--plot needs bokeh (pip install bokeh)") from None
    from ..report.html import write_atomic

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
    write_atomic(path, file_html(fig, INLINE, "knotlab fit"))


def _write_fit(path: str, curve: Any, data: str) -> None:
    """The fitted curve, named after the data file, to ``path`` (.3dm or .json, atomically).

    A .3dm holds geometry: a scalar fit ``y(t)`` goes there as its graph ``(t, y(t))``
    (:func:`knotlab.io.graph_curve`); a .json keeps the curve as it is."""
    from pathlib import Path

    from ..io import format_of, graph_curve, write

    fmt = format_of(path)
    shape = curve.with_meta(name=f"fit {Path(data).stem}", layer="knotlab")
    if fmt == "3dm" and shape.dim == 1:
        shape = graph_curve(shape)
    try:
        write(path, [shape])
    except ImportError as exc:
        raise UsageError(str(exc)) from None


# --------------------------------------------------------------------------------------------
# --surface
# --------------------------------------------------------------------------------------------
def _surface_knots(text: str) -> int | tuple[int, int] | str:
    """``--knots`` of a surface: ``N``, ``NU,NV`` or ``auto``."""
    if text == "auto":
        return "auto"
    parts = text.split(",")
    try:
        counts = [int(x) for x in parts]
    except ValueError:
        counts = []
    if len(counts) not in (1, 2) or len(counts) != len(parts):
        raise UsageError(f"--knots must be N, NU,NV or 'auto' for --surface, got {text!r}")
    return counts[0] if len(counts) == 1 else (counts[0], counts[1])


def run_surface(args: argparse.Namespace) -> int:
    """``knotlab fit DATA.csv --surface``: a NURBS (or B-spline) surface with free knots."""
    import time

    from ..data import read_csv, surface_rows
    from ..fitting.surface import fit_surface

    n_knots = _surface_knots(args.knots)
    for flag, value in (("--params", args.params), ("--plot", args.plot)):
        if value is not None:
            raise UsageError(f"{flag} does not apply to --surface")
    if args.strategy != "multistart":
        raise UsageError("--strategy does not apply to --surface (it runs the multi-start "
                         "search)")
    if args.out:
        from ..io import format_of

        format_of(args.out)  # an unknown suffix fails before the fit, not after it
    u, rest = read_csv(args.data)
    if rest.shape[1] < 2:
        raise UsageError(f"{args.data}: --surface needs at least 3 columns (u, v, z), got "
                         f"{1 + rest.shape[1]}")
    *data, grid = surface_rows(u, rest[:, 0], rest[:, 1:])
    t0 = time.perf_counter()
    res = fit_surface(*data, n_knots=n_knots, degree=args.degree, rational=not args.bspline,
                      alpha=args.alpha, eps=args.eps, rng=args.seed, n_starts=args.starts,
                      grid=grid)
    seconds = time.perf_counter() - t0
    s = res.surface
    if args.out:
        _write_surface(args.out, s, args.data)
    shape = f"{data[0].size} x {data[1].size} grid" if grid else "scattered"
    if args.json:
        out = {"rss": res.rss, "knots": res.free_knots, "knots_u": res.free_knots_u,
               "knots_v": res.free_knots_v, "weights": s.weights,
               "control_points": s.control_points, "degree": [s.degree_u, s.degree_v],
               "full_knots_u": s.knots_u, "full_knots_v": s.knots_v,
               "n_knots": list(res.n_knots), "points": int(u.size), "grid": res.grid,
               "iterations": len(res.trace["iteration"]), "evaluations": res.n_evaluations,
               "aic": res.aic, "bic": res.bic, "seconds": seconds}
        _print_json(out, args, res)
    else:
        kind = "B-spline" if args.bspline else "NURBS"
        fmt = {"precision": 6, "separator": ", "}
        sys.stdout.write(
            f"{kind} surface degree ({s.degree_u}, {s.degree_v}), {res.n_knots[0]} x "
            f"{res.n_knots[1]} interior knots, {u.size} points ({shape})\n"
            f"rss        {res.rss:.10g}\n"
            f"knots u    {np.array2string(res.free_knots_u, **fmt)}\n"
            f"knots v    {np.array2string(res.free_knots_v, **fmt)}\n"
            f"evaluations {res.n_evaluations}, seconds {seconds:.3f}\n")
    return 0


def _write_surface(path: str, surface: Any, data: str) -> None:
    """The fitted surface, named after the data file, to ``path`` (.3dm or .json,
    atomically); a scalar ``z(u, v)`` goes into a .3dm as its graph (u, v, z(u, v))."""
    from pathlib import Path

    from ..io import format_of, graph_surface, write

    shape = surface.with_meta(name=f"fit {Path(data).stem}", layer="knotlab")
    if format_of(path) == "3dm" and shape.dim == 1:
        shape = graph_surface(shape)
    try:
        write(path, [shape])
    except ImportError as exc:
        raise UsageError(str(exc)) from None
