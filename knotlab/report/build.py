"""Static HTML reports: the papers' tables and figures, recomputed, in one offline file.

:func:`build_report` writes ONE self-contained HTML file (Bokeh's JavaScript inline, no
network resource) with

1. fairing, like the fairing paper's Tables 1 and 2 (curvature integral of the curves Wave,
   Helix, Gauss, Circle and of the patches Gauss, Rugby, Terrain, Cloth, Question-mark: original,
   improved, iteration steps; the paper's numbers alongside; computed by
   :mod:`knotlab.experiments.tables`, the rows ``knotlab fair --table`` prints) and its Figures
   6 and 7 (original grey, improved black, control points as triangles; patches as wireframes
   and bending-energy maps);
2. free-knot fits of the titanium heat data and the W-form, with figures and the comparison
   against the knots FITPACK (``scipy.interpolate.splrep``) places
   (:func:`knotlab.experiments.fits.compare_with_fitpack`); free-knot surfaces of Franke's
   function (gridded and scattered) against FITPACK's least-squares surface on equidistant
   knots (:func:`knotlab.experiments.fits.compare_surface_with_fitpack`);
3. Metropolis against the emcee ensemble (:func:`knotlab.experiments.compare.compare_samplers`);
4. given a sweep's results, its heat maps (:func:`knotlab.experiments.sweep.sweep_pivot`);
5. a dashboard's state (``state=``), and everything needed to reproduce the report: the
   settings, seeds and the versions of knotlab, numpy, numba, scipy and friends.

This module lays the sections out; the HTML writing (tables, the document, inline BokehJS, the
atomic write) is :mod:`.html`, the figures :mod:`.figures`, the computations are calls of the
library and of :mod:`knotlab.experiments`. Bokeh (the ``app`` extra) is imported only inside
the functions. A section whose computation fails shows its error in the report instead of
stopping the others.

``knotlab report --out report.html [--quick]`` (or ``python -m knotlab report``) runs it.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks
from .html import Doc, atomic_writer, esc, fmt, render, table

__all__ = ["ReportError", "ReportSettings", "build_report"]


class ReportError(RuntimeError):
    """Raised by ``build_report(..., strict=True)`` after writing a report with failed sections.

    Attributes
    ----------
    path : pathlib.Path
        The report, written with the errors shown in place.
    errors : list of str
        One line per failed section.
    """

    def __init__(self, path: Path, errors: list[str]):
        self.path, self.errors = path, list(errors)
        super().__init__(f"{len(errors)} report section(s) failed ({path}): {errors[0]}")


@dataclass(frozen=True)
class ReportSettings:
    """Every setting a report is computed with (printed in its "Reproduce" section).

    Attributes
    ----------
    seed : int
        Seed of every random choice: every row of Tables 1 and 2 is
        ``kl.fair(shape, rng=seed, cooling=...)`` (:mod:`knotlab.experiments.tables`); the
        other sections draw their seeds from it.
    curve_cooling, surface_cooling : float
        Geometric cooling factors for Tables 1 and 2 (``t0="auto"``, ``t_min = t0 * 1e-4``).
    fit_knots : dict
        Interior knots of the free-knot fits per data set.
    fit_starts : int or None
        Starts of the multi-start knot search (None: :func:`knotlab.fit`'s default).
    surface_knots : int
        Interior knots in u and v of the surface fits of Franke's function.
    surface_starts : int or None
        Starts of their search (None: :func:`knotlab.fit_surface`'s default).
    compare_shape : str
        The curve of the sampler comparison.
    compare_seeds : int
        Seeds per sampler.
    compare_budget : int
        Energy evaluations per run.
    """

    seed: int = 0
    curve_cooling: float = 0.999
    surface_cooling: float = 0.999
    fit_knots: dict = field(default_factory=lambda: {"titanium": 5, "w_form": 6})
    fit_starts: int | None = None
    surface_knots: int = 4
    surface_starts: int | None = None
    compare_shape: str = "wave"
    compare_seeds: int = 5
    compare_budget: int = 20000

    @classmethod
    def preset(cls, quick: bool, seed: int = 0) -> ReportSettings:
        """The full settings (the paper's cooling for curves) or fast ones (``quick``)."""
        if quick:
            return cls(seed=seed, curve_cooling=0.99, surface_cooling=0.95, fit_starts=4,
                       surface_starts=2, compare_seeds=2, compare_budget=3000)
        return cls(seed=seed)


# --------------------------------------------------------------------------------------------
# fairing: Tables 1 and 2, Figures 6 and 7
# --------------------------------------------------------------------------------------------


def _fairing_section(doc: Doc, s: ReportSettings) -> None:
    from bokeh.layouts import gridplot

    from ..experiments.tables import fairing_table
    from . import figures as F

    for kind, cool, num, fig_num in (("curve", s.curve_cooling, 1, 6),
                                     ("surface", s.surface_cooling, 2, 7)):
        what = "curves" if kind == "curve" else "patches"
        table_rows = fairing_table(kind, seed=s.seed, settings={"cooling": cool})
        results = [(row.name, row.shape, row.result) for row in table_rows]
        rows = []
        for row in table_rows:
            r, p = row.result, row.paper
            rows.append([row.name.capitalize(), r.initial_energy, r.energy, r.n_iterations,
                         f"{row.change:+.1f} %", r.seconds, p[0], p[1], p[2]])
        doc.add(table(
            ["Name", "Original", "Improved", "Iteration steps", "Change", "Seconds",
             "Paper: original", "Paper: improved", "Paper: steps"], rows,
            f"Table {num}: curvature integral of NURBS {what} before and after fairing "
            f"(each row kl.fair(shape, rng={s.seed}, cooling={cool}): t0 auto, "
            f"t_min = t0·1e-4)", table_id=f"table-{num}"))
        if kind == "curve":
            figs = [F.curve_before_after(shape, r.shape, name.capitalize())
                    for name, shape, r in results]
            doc.fig(gridplot(figs, ncols=2, toolbar_location="right"),
                    f"Figure {fig_num}: the curves before (grey) and after (black) fairing; "
                    "triangles are the control points (3-D curves in cabinet projection).")
            _cad_curves(doc, results, f"Figure {fig_num}c")
        else:
            _cad_patches(doc, results, f"Figure {fig_num}")
            from bokeh.layouts import column

            maps = [F.turning_pair(shape, r.shape, name.capitalize())
                    for name, shape, r in results]
            doc.fig(column(*maps),
                    f"Figure {fig_num}b: where the patches bend: the angle between each "
                    "facet's normal and its neighbours' on the metric's tessellation (5 "
                    "points per knot span), before and after; one colour scale per patch.")


def _cad_curves(doc: Doc, results: Sequence[tuple], label: str) -> None:
    """Curvature combs and curvature against arc length of each curve, before and after."""
    from . import cad_figures as P

    for name, shape, r in results:
        doc.plotly(P.comb_figure(shape, r.shape, f"{name.capitalize()}: curvature comb"),
                   f"{label}: the curvature comb of {name} before and after fairing "
                   "(teeth on the convex side, one scale; squares are the knots).")
        doc.plotly(P.curvature_figure(shape, r.shape, f"{name.capitalize()}: curvature "
                                      "against arc length"))


def _cad_patches(doc: Doc, results: Sequence[tuple], label: str) -> None:
    """Each patch shaded by its mean curvature (buttons: Gaussian, zebra), before and after."""
    from . import cad_figures as P

    for name, shape, r in results:
        doc.plotly(P.patch_figure(shape, r.shape, name.capitalize()),
                   f"{label}: {name} before and after fairing, coloured by mean "
                   "curvature (buttons: Gaussian curvature, zebra stripes); drag to turn both "
                   "views; black lines are the knots.")


# --------------------------------------------------------------------------------------------
# free-knot fits
# --------------------------------------------------------------------------------------------


def _fit_section(doc: Doc, s: ReportSettings) -> None:
    from .. import data
    from ..experiments.fits import compare_with_fitpack
    from . import figures as F

    seeds = np.random.SeedSequence(s.seed + 3).spawn(4)
    rows = []
    sets = (("titanium", "Titanium heat data", data.titanium),
            ("w_form", "W-form (75 points, noise 0.1)",
             lambda: data.w_form(rng=np.random.default_rng(seeds[3]))))
    for i, (key, label, load) in enumerate(sets):
        t, pts = load()
        t = np.asarray(t, dtype=float)
        pts = np.asarray(pts, dtype=float)
        n = int(s.fit_knots[key])
        cmp = compare_with_fitpack(t, pts, n, seed=seeds[i], n_starts=s.fit_starts)
        ref = cmp.fitpack
        rows += [[label, method, count, rss, _knot_text(at)]
                 for method, count, rss, at in cmp.rows()]
        curves = {f"free-knot NURBS ({n} knots)": cmp.nurbs.curve,
                  f"B-spline on FITPACK's knots ({ref['n_knots']})": ref["curve"]}
        knots = {"free knots": cmp.nurbs.curve.interior_knots, "FITPACK knots": ref["knots"]}
        doc.fig(F.fit_figure(t, pts, curves, f"{label}: {n} interior knots", knots),
                f"{label}: data (dots), the free-knot NURBS (black) and the least-squares "
                "B-spline on FITPACK's knots (dashed); vertical lines mark the knots (of a "
                "function of t only).")
    doc.add(table(["Data", "Method", "Interior knots", "RSS", "Interior knots at"], rows,
                  "Table 3: free-knot fits against FITPACK's knot placement (residual sum "
                  "of squares, lower is better)", table_id="table-3", digits=4))


def _surface_section(doc: Doc, s: ReportSettings) -> None:
    from .. import data
    from ..experiments.fits import compare_surface_with_fitpack
    from ..io import graph_surface
    from . import cad_figures as P
    from . import figures as F

    seeds = np.random.SeedSequence(s.seed + 5).spawn(4)
    noise = 0.01
    sets = (("33 x 33 grid", data.franke(33, noise=noise, rng=np.random.default_rng(seeds[0]))),
            ("1000 scattered points", data.franke(1000, grid=False, noise=noise,
                                                  rng=np.random.default_rng(seeds[1]))))
    rows = []
    for i, (label, (u, v, z)) in enumerate(sets):
        cmp = compare_surface_with_fitpack(u, v, z, s.surface_knots, seed=seeds[2 + i],
                                           n_starts=s.surface_starts)
        rows += [[label, method, rss, ratio, sec, _knot_text(ku), _knot_text(kv)]
                 for method, rss, ratio, sec, ku, kv in cmp.rows()]
        rows.append([label, "the noise, m sigma^2", z.size * noise**2,
                     z.size * noise**2 / cmp.fitpack["rss"], "", "", ""])
        if i:
            continue
        free, ref = cmp.nurbs.surface, cmp.fitpack["surface"]
        doc.plotly(P.patch_figure(graph_surface(ref), graph_surface(free),
                                  f"Franke's function, {label}: {s.surface_knots} x "
                                  f"{s.surface_knots} knots", labels=("FITPACK, equidistant "
                                                                      "knots", "free knots")),
                   "Figure 8: the fitted surfaces, FITPACK's least squares on equidistant knots "
                   "and the free-knot NURBS, coloured by mean curvature (buttons: Gaussian, "
                   "zebra); black lines are the knots; drag to turn both.")
        doc.fig(F.residual_pair(u, v, z, {"FITPACK": ref, "free knots": free},
                                f"{label}"),
                "Figure 8b: where each fit misses the data, |S(u, v) - z| on the grid (one "
                "scale); white lines are the knots.")
    doc.add(table(["Data", "Method", "RSS", "RSS / FITPACK", "Seconds", "u knots", "v knots"],
                  rows, f"Table 5: Franke's function plus noise (sigma {noise}), "
                  f"{s.surface_knots} x {s.surface_knots} interior knots, bicubic: free knots "
                  "against FITPACK's least-squares surface on equidistant knots (lower is "
                  "better)", table_id="table-5", digits=4))


def _knot_text(k: np.ndarray) -> str:
    return ", ".join(f"{v:.4g}" for v in np.asarray(k, dtype=float))


# --------------------------------------------------------------------------------------------
# samplers
# --------------------------------------------------------------------------------------------


def _compare_section(doc: Doc, s: ReportSettings) -> None:
    from ..experiments.compare import compare_samplers, summarize
    from . import figures as F

    seeds = [s.seed + 100 + i for i in range(s.compare_seeds)]
    df = compare_samplers(s.compare_shape, ("metropolis", "emcee"), seeds, s.compare_budget)
    summ = summarize(df)
    cols = [("median", "median best energy"), ("q25", "q25"), ("q75", "q75"), ("min", "best"),
            ("reached", "reached 0.5 % of best known"),
            ("median_evaluations_to_within", "evaluations to reach it (median)"),
            ("median_seconds", "seconds (median)"), ("runs", "runs"), ("rank", "rank")]
    cols = [(c, label) for c, label in cols if c in summ.columns]
    rows = [[name, *(summ.loc[name, c] for c, _ in cols)] for name in summ.index]
    doc.add(table(["Sampler", *(label for _, label in cols)], rows,
                  f"Table 4: Metropolis against the emcee ensemble on {s.compare_shape} at an "
                  f"equal budget of {s.compare_budget} energy evaluations per run, "
                  f"{len(seeds)} seeds", table_id="table-4", digits=3))
    traces = df.attrs.get("traces")
    if traces:
        doc.fig(F.traces_figure(traces, f"Best energy, {s.compare_shape}"),
                "Best energy against energy evaluations, one line per seed.")


# --------------------------------------------------------------------------------------------
# sweep, state, reproduce
# --------------------------------------------------------------------------------------------


def _sweep_axes(df: Any) -> tuple[list[str], str]:
    params = list(df.columns[: list(df.columns).index("seed")])
    varying = [p for p in params if df[p].astype(str).nunique() > 1]
    value = "rss" if "rss" in df.columns and "energy" not in df.columns else "energy"
    return varying, value


def _sweep_section(doc: Doc, sweep: Any) -> None:
    import itertools

    import pandas as pd

    from ..experiments.sweep import read_results, sweep_pivot
    from . import figures as F

    if isinstance(sweep, str | os.PathLike):
        source = str(sweep)
        df = read_results(sweep)
    elif isinstance(sweep, pd.DataFrame):
        source, df = "a DataFrame", sweep
    else:
        raise TypeError(f"sweep must be a results CSV path or a DataFrame, got "
                        f"{type(sweep).__name__}")
    varying, value = _sweep_axes(df)
    ok = df["error"].astype(str) == "" if "error" in df.columns else pd.Series(True, df.index)
    doc.add(f"<p>{len(df)} runs from {esc(source)} ({int((~ok).sum())} failed); "
            f"parameters varied: {esc(', '.join(varying) or 'none')}.</p>")
    if len(varying) == 0:
        x, y, others = "seed", None, []
    elif len(varying) == 1:
        x, y, others = varying[0], "seed", []
    else:
        by_size = sorted(varying, key=lambda p: -df[p].astype(str).nunique())
        x, y, others = by_size[0], by_size[1], by_size[2:]
    if varying:
        good = df[ok].assign(**{value: df.loc[ok, value].astype(float)})
        g = good.groupby([good[p].astype(str) for p in varying], sort=False)[value]
        best = g.agg(["mean", "std", "min", "count"]).sort_values("mean").head(5)
        rows = [[*(k if isinstance(k, tuple) else (k,)), *best.loc[k, ["mean", "std", "min"]],
                 int(best.loc[k, "count"])] for k in best.index]
        doc.add(table([*varying, f"mean {value}", "std", "best", "runs"], rows,
                      "Sweep: the five best configurations (mean over seeds)",
                      table_id="sweep-best", digits=4))
    if y is None:
        doc.add(table(["seed", value], df[["seed", value]].to_numpy().tolist(),
                      "Sweep results", table_id="sweep-table"))
        return
    from ..experiments.sweep import _order

    combos = list(itertools.product(*[_order(df[o]) for o in others]))[:12]
    for n, combo in enumerate(combos):
        fixed = dict(zip(others, combo, strict=True))
        pv = sweep_pivot(df, x, y, value, **fixed)
        label = ", ".join(f"{k}={v}" for k, v in fixed.items())
        title = f"mean {value} over seeds" + (f" ({label})" if label else "")
        doc.fig(F.heatmap(pv, title, value), f"Sweep: {title}; rows {y}, columns {x}.")
        rows = [[fmt(i, 4), *pv.loc[i].tolist()] for i in pv.index]
        doc.add(table([f"{y} \\ {x}", *[fmt(c, 4) for c in pv.columns]], rows,
                      f"Sweep table: {title}",
                      table_id="sweep-table" if n == 0 else f"sweep-table-{n + 1}", digits=4))
    if len(combos) < math.prod(len(_order(df[o])) for o in others):
        doc.add("<p>(first 12 combinations of the other parameters shown)</p>")


def _state_section(doc: Doc, state: Mapping[str, Any]) -> None:
    from . import figures as F

    if not isinstance(state, Mapping):
        raise TypeError(f"state must be a mapping, got {type(state).__name__}")
    params = dict(state.get("parameters", {}))
    params.update({k: v for k, v in state.items()
                   if isinstance(v, str | int | float | bool | np.number) and k != "title"})
    if params:
        doc.add(table(["Parameter", "Value"], [[k, v] for k, v in params.items()],
                      "Dashboard parameters", table_id="state-parameters", digits=6))
    res = state.get("fairing")
    if res is not None:
        doc.add(table(["Original", "Improved", "Iterations", "Evaluations"],
                      [[res.initial_energy, res.energy, res.n_iterations, res.n_evaluations]],
                      "Dashboard fairing run", table_id="state-fairing"))
        before = state.get("shape")
        if before is None:
            before = res.problem.shape_at(res.initial_free_knots)
        if hasattr(res.shape, "knots_u"):
            _cad_patches(doc, [("the dashboard patch", before, res)], "Dashboard")
        else:
            doc.fig(F.curve_before_after(before, res.shape, "dashboard curve"))
            _cad_curves(doc, [("the dashboard curve", before, res)], "Dashboard")
    fitres = state.get("fit")
    if fitres is not None:
        knots = fitres.curve.interior_knots
        doc.add(table(["RSS", "Evaluations", "Interior knots"],
                      [[fitres.rss, fitres.n_evaluations, _knot_text(knots)]],
                      "Dashboard fit", table_id="state-fit", digits=4))
        if state.get("data") is not None:
            t, pts = state["data"]
            doc.fig(F.fit_figure(np.asarray(t), np.asarray(pts), {"fit": fitres.curve},
                                 "dashboard fit", {"knots": fitres.curve.interior_knots}))
    comp = state.get("compare")
    if comp is not None:
        from ..experiments.compare import summarize

        summ = summarize(comp)
        cols = [c for c in ("median", "q25", "q75", "min", "reached", "median_seconds", "runs")
                if c in summ.columns]
        doc.add(table(["Sampler", *cols], [[i, *summ.loc[i, cols]] for i in summ.index],
                      "Dashboard sampler comparison", table_id="state-compare", digits=3))
    if state.get("sweep") is not None:
        _sweep_section(doc, state["sweep"])


def _versions() -> list[list[str]]:
    from importlib import metadata

    from .. import __version__

    rows = [["knotlab", __version__], ["python", sys.version.split()[0]],
            ["platform", platform.platform()]]
    for pkg in ("numpy", "numba", "scipy", "pandas", "emcee", "bokeh", "dask", "distributed"):
        try:
            rows.append([pkg, metadata.version(pkg)])
        except metadata.PackageNotFoundError:
            rows.append([pkg, "not installed"])
    return rows


# --------------------------------------------------------------------------------------------
# the document
# --------------------------------------------------------------------------------------------

#: The computed sections: (name and anchor, title, introduction, what failed, function).
_SECTIONS: tuple[tuple[str, str, str, str, Any], ...] = (
    ("fairing", "Fairing by knot-vector annealing (Tables 1, 2; Figures 6, 7)",
     "<p>Control points and weights fixed; the interior knots move (each within 0.5 of its "
     "default, never reordering) to minimise the curvature integral, by simulated annealing "
     "with Metropolis sampling. The paper's values are shown for reference; its shapes were "
     "randomised by hand, so the absolute numbers differ.</p>",
     "the fairing tables", _fairing_section),
    ("fit", "Free-knot NURBS approximation (titanium, W-form)",
     "<p>Weights and control points from the linear solve for each knot vector; the knots by "
     "Levenberg-Marquardt with the order penalty and a multi-start global search. FITPACK's "
     "knots: <code>scipy.interpolate.splrep</code>'s smoothing spline with the same number of "
     "interior knots.</p>",
     "the free-knot fits", _fit_section),
    ("surfaces", "Free-knot surfaces (Franke's function against FITPACK)",
     "<p>Tensor-product NURBS and B-spline surfaces with free knots in u and v "
     "(<code>kl.fit_surface</code>): the surface analogue of the linear solve for each pair of "
     "knot vectors, then Levenberg-Marquardt over both with the order penalty in each "
     "direction and the curve fit's global search. The peer is FITPACK's least-squares surface "
     "with the same numbers of knots placed equidistantly "
     "(<code>scipy.interpolate.LSQBivariateSpline</code>).</p>",
     "the surface fits", _surface_section),
    ("samplers", "Metropolis against emcee", "", "the sampler comparison", _compare_section),
)


def _document(s: ReportSettings, *, quick: bool, sweep: Any, state: Mapping[str, Any] | None,
              chosen: Sequence[str]) -> Doc:
    """Every chosen section computed and laid out (failed ones show their error)."""
    start = time.perf_counter()
    doc = Doc()
    if state is not None:
        doc.h2("state", str(state.get("title", "Dashboard")))
        doc.section("the dashboard state", lambda: _state_section(doc, state))
    for key, title, intro, what, fn in _SECTIONS:
        if key in chosen:
            doc.h2(key, title)
            if intro:
                doc.add(intro)
            doc.section(what, lambda fn=fn: fn(doc, s))
    if sweep is not None:
        doc.h2("sweep", "Parameter sweep")
        doc.section("the sweep heat maps", lambda: _sweep_section(doc, sweep))
    seconds = time.perf_counter() - start
    doc.h2("reproduce", "Reproduce")
    cmd = "knotlab report --out REPORT.html" + (" --quick" if quick else "")
    if s.seed:
        cmd += f" --seed {s.seed}"
    if isinstance(sweep, str | os.PathLike):
        cmd += f" --sweep {sweep}"
    doc.add(f"<p>Command: <code>{esc(cmd)}</code>; computed in {seconds:.1f} s on "
            f"{esc(_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC'))}.</p>")
    doc.add(table(["Setting", "Value"], [[k, v] for k, v in asdict(s).items()],
                  "Settings", table_id="settings", digits=6))
    doc.add(table(["Package", "Version"], _versions(), "Versions", table_id="versions"))
    if doc.errors:
        doc.add(table(["Section error"], [[e] for e in doc.errors], "Errors",
                      table_id="errors"))
    return doc


def build_report(path: str | os.PathLike, *, quick: bool = False, sweep: Any = None,
                 state: Mapping[str, Any] | None = None, seed: int = 0,
                 sections: Sequence[str] | None = None,
                 settings: ReportSettings | None = None, strict: bool = False) -> Path:
    """Compute the papers' experiments and write them as one self-contained HTML file.

    Parameters
    ----------
    path : str or path-like
        The HTML file (written to a temporary file beside it, then renamed into place).
    quick : bool, optional
        Fast settings (faster cooling, fewer starts and seeds; well under a minute) instead of
        the paper's (cooling 0.999 for curves).
    sweep : str, path-like or pandas.DataFrame, optional
        A sweep's results (the CSV of :func:`knotlab.experiments.sweep.sweep`); adds its heat maps.
    state : mapping, optional
        What a dashboard shows: ``parameters`` (a mapping; any other scalar entries are added
        to it), ``fairing`` (a :class:`~knotlab.fairing.fair.FairingResult`; ``shape`` the shape it
        started from), ``fit`` (a :class:`~knotlab.fitting.curve.FitResult`) with ``data`` ``(t,
        points)``, ``compare`` (a :func:`~knotlab.experiments.compare.compare_samplers` table),
        ``sweep``
        (as ``sweep=``), ``title``. Shown first.
    seed : int, optional
        Seed of every random choice (default 0); same seed, same report numbers.
    sections : sequence of str or str, optional
        A subset of ``("fairing", "fit", "surfaces", "samplers")`` (or a comma-separated
        string; default all, ``()`` none); the sweep and state sections appear when given.
    settings : ReportSettings, optional
        Overrides ``quick``/``seed``.
    strict : bool, optional
        Raise :class:`ReportError` (after writing the file) if a section failed; by default
        a failed section shows its error in the report and the others are kept.

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    ValueError
        Unknown section names, a bad ``seed``.
    TypeError
        ``state`` not a mapping.
    ReportError
        With ``strict=True``, when a section failed.
    """
    all_sections = tuple(key for key, *_ in _SECTIONS)
    if isinstance(sections, str):
        sections = [x.strip() for x in sections.split(",") if x.strip()]
    chosen = all_sections if sections is None else tuple(sections)
    bad = [x for x in chosen if x not in all_sections]
    if bad:
        raise ValueError(f"sections must be among {all_sections}, got {bad}")
    seed = _checks.integer("seed", seed, low=0)
    if state is not None and not isinstance(state, Mapping):
        raise TypeError(f"state must be a mapping of dashboard values, got "
                        f"{type(state).__name__}")
    s = settings if settings is not None else ReportSettings.preset(bool(quick), int(seed))
    path = Path(path)
    with atomic_writer(path) as out:  # an unwritable path fails here, before any computing
        doc = _document(s, quick=quick, sweep=sweep, state=state, chosen=chosen)
        title = "knotlab report" + (" (quick)" if quick else "")
        out.write(render(doc, title, f"seed {s.seed}; {len(doc.models) + doc.n_plotly} figures; "
                         f"{len(doc.errors)} section errors"))
    if strict and doc.errors:
        raise ReportError(path, doc.errors)
    return path
