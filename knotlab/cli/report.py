"""``knotlab report``: one self-contained HTML report."""

from __future__ import annotations

import sys

from ._common import UsageError


def add(sub) -> None:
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
                   help="a subset of fairing,fit,surfaces,samplers (default all; '' for none)")
    p.set_defaults(func=run)


def run(args) -> int:
    import time
    from pathlib import Path

    from ..report.build import ReportError, build_report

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
