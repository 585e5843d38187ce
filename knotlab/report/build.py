"""Static HTML reports: the papers' tables and figures, recomputed, in one offline file.

:func:`build_report` writes ONE self-contained HTML file (Bokeh's JavaScript inline, no
network resource) with

1. fairing, like the fairing paper's Tables 1 and 2 (curvature integral of the curves Wave,
   Helix, Gauss, Circle and of the patches Gauss, Rugby, Terrain, Cloth, Question-mark: original,
   improved, iteration steps; the paper's numbers alongside) and its Figures 6 and 7 (original
   grey, improved black, control points as triangles; patches as wireframes and bending-energy
   maps);
2. free-knot fits of the titanium heat data and the W-form, with figures and the comparison
   against the knots FITPACK (``scipy.interpolate.splrep``) places;
3. Metropolis against the emcee ensemble (:func:`knotlab.experiments.compare.compare_samplers`);
4. given a sweep's results, its heat maps (:func:`knotlab.experiments.sweep.sweep_pivot`);
5. a dashboard's state (``state=``), and everything needed to reproduce the report: the
   settings, seeds and the versions of knotlab, numpy, numba, scipy and friends.

Bokeh (the ``app`` extra) is imported only inside the functions here. A section whose
computation fails shows its error in the report instead of stopping the others.

``knotlab report --out report.html [--quick]`` (or ``python -m knotlab report``) runs it.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import html
import math
import os
import platform
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["PAPER_TABLES", "ReportError", "ReportSettings", "build_report", "fitpack_reference"]

#: The fairing paper's Tables 1 and 2: name -> (original, improved, iteration steps).
PAPER_TABLES: dict[str, dict[str, tuple[float, float, int]]] = {
    "curve": {"wave": (408.83, 352.42, 12000), "helix": (841.33, 833.90, 10000),
              "gauss": (280.46, 267.50, 11000), "circle": (344.26, 333.96, 13000)},
    "surface": {"gauss": (7109.1, 6867.1, 6000), "rugby": (9480.9, 9205.0, 7000),
                "terrain": (13564.3, 12799.9, 5200), "cloth": (5464.0, 5433.7, 3200)},
}

_CURVES = ("wave", "helix", "gauss", "circle")
_SURFACES = ("gauss", "rugby", "terrain", "cloth", "question-mark")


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
        Seed of every random choice (each run draws its own seed from it).
    curve_cooling, surface_cooling : float
        Geometric cooling factors for Tables 1 and 2 (``t0="auto"``, ``t_min = t0 * 1e-4``).
    fit_knots : dict
        Interior knots of the free-knot fits per data set.
    fit_starts : int or None
        Starts of the multi-start knot search (None: :func:`knotlab.fit`'s default).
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
    compare_shape: str = "wave"
    compare_seeds: int = 5
    compare_budget: int = 20000

    @classmethod
    def preset(cls, quick: bool, seed: int = 0) -> ReportSettings:
        """The full settings (the paper's cooling for curves) or fast ones (``quick``)."""
        if quick:
            return cls(seed=seed, curve_cooling=0.99, surface_cooling=0.95, fit_starts=4,
                       compare_seeds=2, compare_budget=3000)
        return cls(seed=seed)


# --------------------------------------------------------------------------------------------
# small HTML helpers
# --------------------------------------------------------------------------------------------


def _esc(x: Any) -> str:
    return html.escape(str(x), quote=True)


def _fmt(v: Any, digits: int = 2) -> str:
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, int | np.integer):
        return f"{int(v):d}"
    if isinstance(v, float | np.floating):
        f = float(v)
        if math.isnan(f):
            return "–"
        if f != 0 and (abs(f) >= 1e6 or abs(f) < 10 ** (-digits)):
            return f"{f:.{digits + 2}g}"
        return f"{f:.{digits}f}"
    return str(v)


def _table(columns: Sequence[str], rows: Sequence[Sequence[Any]], caption: str, *,
           table_id: str = "", digits: int = 2) -> str:
    head = "".join(f"<th>{_esc(c)}</th>" for c in columns)
    def cell(v: Any) -> str:
        num = isinstance(v, int | float | np.number) and not isinstance(v, bool)
        return f"<td>{_esc(_fmt(v, digits))}</td>" if num else (
            f'<td class="t">{_esc(_fmt(v, digits))}</td>')

    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows)
    ident = f' id="{_esc(table_id)}"' if table_id else ""
    return (f'<table class="data"{ident}><caption>{_esc(caption)}</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def _error_box(what: str, exc: BaseException) -> str:
    last = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return f'<div class="error">Could not compute {_esc(what)}: {_esc(last)}</div>'


class _Doc:
    """Collects HTML fragments and Bokeh models; figures are placed by token."""

    def __init__(self) -> None:
        self.parts: list[str] = []
        self.models: dict[str, Any] = {}
        self.errors: list[str] = []
        self.toc: list[tuple[str, str]] = []

    def h2(self, anchor: str, title: str) -> None:
        self.toc.append((anchor, title))
        self.parts.append(f'<h2 id="{_esc(anchor)}">{_esc(title)}</h2>')

    def add(self, fragment: str) -> None:
        self.parts.append(fragment)

    def fig(self, model: Any, caption: str = "") -> None:
        name = f"fig{len(self.models)}"
        self.models[name] = model
        cap = f"<figcaption>{_esc(caption)}</figcaption>" if caption else ""
        self.parts.append(f'<figure>\x00{name}\x00{cap}</figure>')

    def section(self, what: str, fn: Callable[[], None]) -> None:
        try:
            fn()
        except Exception as exc:  # one failed section must not cost the rest of the report
            self.errors.append(f"{what}: {type(exc).__name__}: {exc}")
            self.parts.append(_error_box(what, exc))


# --------------------------------------------------------------------------------------------
# fairing: Tables 1 and 2, Figures 6 and 7
# --------------------------------------------------------------------------------------------


def _fair_all(kind: str, names: Sequence[str], cooling: float, seed: int) -> list[tuple]:
    from .. import shapes
    from ..fairing.fair import fair

    seeds = np.random.SeedSequence(seed).spawn(len(names))
    warm = shapes.curve("gauss") if kind == "curve" else shapes.surface("question-mark")
    fair(warm, cooling=0.5, rng=0)  # load the compiled kernels: "Seconds" times the runs only
    out = []
    for name, ss in zip(names, seeds, strict=True):
        shape = shapes.curve(name) if kind == "curve" else shapes.surface(name)
        res = fair(shape, cooling=cooling, rng=np.random.default_rng(ss), every=500)
        out.append((name, shape, res))
    return out


def _fairing_section(doc: _Doc, s: ReportSettings) -> None:
    from bokeh.layouts import gridplot

    from . import figures as F

    for kind, names, cool, num, fig_num in (
            ("curve", _CURVES, s.curve_cooling, 1, 6),
            ("surface", _SURFACES, s.surface_cooling, 2, 7)):
        what = "curves" if kind == "curve" else "patches"
        results = _fair_all(kind, names, cool, s.seed + num)
        paper = PAPER_TABLES[kind]
        rows = []
        for name, _, r in results:
            p = paper.get(name, (math.nan, math.nan, None))
            change = 100.0 * (r.energy / r.initial_energy - 1.0)
            rows.append([name.capitalize(), r.initial_energy, r.energy, r.n_iterations,
                         f"{change:+.1f} %", r.seconds, p[0], p[1], p[2]])
        doc.add(_table(
            ["Name", "Original", "Improved", "Iteration steps", "Change", "Seconds",
             "Paper: original", "Paper: improved", "Paper: steps"], rows,
            f"Table {num}: curvature integral of NURBS {what} before and after fairing "
            f"(cooling {cool}, t0 auto, t_min = t0·1e-4)", table_id=f"table-{num}"))
        if kind == "curve":
            figs = [F.curve_before_after(shape, r.shape, name.capitalize())
                    for name, shape, r in results]
            doc.fig(gridplot(figs, ncols=2, toolbar_location="right"),
                    f"Figure {fig_num}: the curves before (grey) and after (black) fairing; "
                    "triangles are the control points (3-D curves in cabinet projection).")
        else:
            figs = [F.surface_wireframe(shape, r.shape, name.capitalize())
                    for name, shape, r in results]
            doc.fig(gridplot(figs, ncols=3, toolbar_location="right"),
                    f"Figure {fig_num}: the patches' isoparametric lines before (grey) and "
                    "after (black) fairing; triangles are the control net.")
            from bokeh.layouts import column

            maps = [F.turning_pair(shape, r.shape, name.capitalize())
                    for name, shape, r in results]
            doc.fig(column(*maps),
                    f"Figure {fig_num}b: where the patches bend: the angle between each "
                    "facet's normal and its neighbours' on the metric's tessellation (5 "
                    "points per knot span), before and after; one colour scale per patch.")


# --------------------------------------------------------------------------------------------
# free-knot fits
# --------------------------------------------------------------------------------------------


def fitpack_reference(x: Any, y: Any, n_knots: int, degree: int = 3) -> dict[str, Any]:
    """The interior knots FITPACK's smoothing spline places, for a given count.

    FITPACK's ``curfit`` (``scipy.interpolate.splrep``; ``parcur``/``splprep`` for points in
    the plane or space) adds knots where the residual is large as its smoothing factor ``s``
    falls. The largest ``s`` at which it uses ``n_knots`` interior knots is searched
    (bisection in ``log s``); reported are its knots, the smoothing spline's residual and the
    least-squares B-spline on those knots (``make_lsq_spline``), the fair comparison for a
    free-knot fit with the same number of knots.

    Parameters
    ----------
    x : array_like, shape (m,)
        Increasing parameters.
    y : array_like, shape (m,) or (m, dim)
        Values or points.
    n_knots : int
        Interior knots wanted.
    degree : int, optional
        Spline degree (default 3).

    Returns
    -------
    dict
        ``knots`` (interior, ``(k,)``), ``n_knots`` (``k``; FITPACK may skip a count, then
        the nearest count above), ``s``, ``rss_smoothing`` (FITPACK's smoothing spline),
        ``rss`` (least squares on FITPACK's knots) and ``curve`` (that least-squares
        B-spline as a :class:`~knotlab.geometry.nurbs.NurbsCurve`).
    """
    from scipy.interpolate import make_lsq_spline, splprep, splrep

    from ..geometry.nurbs import NurbsCurve

    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    if isinstance(n_knots, bool) or not isinstance(n_knots, int | np.integer) or n_knots < 0:
        raise ValueError(f"n_knots must be an integer >= 0, got {n_knots!r}")
    if y.ndim == 2 and y.shape[1] == 1:
        y = y[:, 0]
    if y.shape[0] != x.shape[0]:
        raise ValueError(f"x and y differ in length: {x.shape[0]} != {y.shape[0]}")

    def smooth(s: float) -> tuple[int, np.ndarray, float]:
        if y.ndim == 1:
            (t, _, _), fp, _, _ = splrep(x, y, k=degree, s=s, full_output=True, quiet=1)
        else:
            ((t, _, _), _), fp, _, _ = splprep(list(y.T), u=x, k=degree, s=s,
                                               full_output=True, quiet=1)
        return len(t) - 2 * (degree + 1), np.asarray(t, dtype=float), float(fp)

    scale = float(np.sum((y - y.mean(axis=0)) ** 2)) or 1.0
    lo, hi = math.log(scale * 1e-12), math.log(scale * 10)  # many knots at lo, few at hi
    best = None
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        n, t, fp = smooth(math.exp(mid))
        if n >= n_knots:
            if best is None or n < best[0] or (n == best[0] and mid > math.log(best[3])):
                best = (n, t, fp, math.exp(mid))
            lo = mid  # try a larger s (fewer knots)
        else:
            hi = mid
        if hi - lo < 1e-4:
            break
    if best is None:
        raise ValueError(f"FITPACK did not reach {n_knots} interior knots on these data")
    n, t, fp, s = best
    lsq = make_lsq_spline(x, y, t, k=degree)
    rss = float(np.sum((lsq(x) - y) ** 2))
    n_basis = len(t) - degree - 1
    curve = NurbsCurve(np.asarray(lsq.c[:n_basis], dtype=float), knots=t, degree=degree)
    return {"knots": t[degree + 1: len(t) - degree - 1], "n_knots": n, "s": s,
            "rss_smoothing": fp, "rss": rss, "curve": curve}


def _fit_section(doc: _Doc, s: ReportSettings) -> None:
    from .. import data
    from ..fitting.curve import fit, fixed_knot_fit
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
        kw = {} if s.fit_starts is None else {"n_starts": s.fit_starts}
        nurbs = fit(t, pts, n_knots=n, rng=np.random.default_rng(seeds[i]), **kw)
        bspl = fit(t, pts, n_knots=n, rational=False, rng=np.random.default_rng(seeds[i]), **kw)
        curves: dict[str, Any] = {f"free-knot NURBS ({n} knots)": nurbs.curve}
        knots: dict[str, np.ndarray] = {"free knots": _interior(nurbs.curve)}
        ref = fitpack_reference(t, pts, n)
        on_ref = fixed_knot_fit(t, pts, ref["knots"], rational=True)
        res = on_ref.evaluate(t) - pts.reshape(len(t), -1)
        curves[f"B-spline on FITPACK's knots ({ref['n_knots']})"] = ref["curve"]
        knots["FITPACK knots"] = ref["knots"]
        kt = _knot_text(ref["knots"])
        ref_rows = [[label, f"FITPACK smoothing spline (splrep/splprep, s={ref['s']:.3g})",
                     ref["n_knots"], ref["rss_smoothing"], kt],
                    [label, "least-squares B-spline on FITPACK's knots", ref["n_knots"],
                     ref["rss"], kt],
                    [label, "NURBS on FITPACK's knots (linear solve)", ref["n_knots"],
                     float(np.sum(res**2)), kt]]
        rows += [[label, "free knots, NURBS (this library)", n, nurbs.rss,
                  _knot_text(_interior(nurbs.curve))],
                 [label, "free knots, B-spline (this library)", n, bspl.rss,
                  _knot_text(_interior(bspl.curve))], *ref_rows]
        doc.fig(F.fit_figure(t, pts, curves, f"{label}: {n} interior knots", knots),
                f"{label}: data (dots), the free-knot NURBS (black) and the least-squares "
                "B-spline on FITPACK's knots (dashed); vertical lines mark the knots (of a "
                "function of t only).")
    doc.add(_table(["Data", "Method", "Interior knots", "RSS", "Interior knots at"], rows,
                   "Table 3: free-knot fits against FITPACK's knot placement (residual sum "
                   "of squares, lower is better)", table_id="table-3", digits=4))


def _interior(curve: Any) -> np.ndarray:
    return np.asarray(curve.knots[curve.degree + 1: len(curve.knots) - curve.degree - 1])


def _knot_text(k: np.ndarray) -> str:
    return ", ".join(f"{v:.4g}" for v in np.asarray(k, dtype=float))


# --------------------------------------------------------------------------------------------
# samplers
# --------------------------------------------------------------------------------------------


def _compare_section(doc: _Doc, s: ReportSettings) -> None:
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
    doc.add(_table(["Sampler", *(label for _, label in cols)], rows,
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


def _sweep_section(doc: _Doc, sweep: Any) -> None:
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
    doc.add(f"<p>{len(df)} runs from {_esc(source)} ({int((~ok).sum())} failed); "
            f"parameters varied: {_esc(', '.join(varying) or 'none')}.</p>")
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
        doc.add(_table([*varying, f"mean {value}", "std", "best", "runs"], rows,
                       "Sweep: the five best configurations (mean over seeds)",
                       table_id="sweep-best", digits=4))
    if y is None:
        doc.add(_table(["seed", value], df[["seed", value]].to_numpy().tolist(),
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
        rows = [[_fmt(i, 4), *pv.loc[i].tolist()] for i in pv.index]
        doc.add(_table([f"{y} \\ {x}", *[_fmt(c, 4) for c in pv.columns]], rows,
                       f"Sweep table: {title}",
                       table_id="sweep-table" if n == 0 else f"sweep-table-{n + 1}", digits=4))
    if len(combos) < math.prod(len(_order(df[o])) for o in others):
        doc.add("<p>(first 12 combinations of the other parameters shown)</p>")


def _state_section(doc: _Doc, state: Mapping[str, Any]) -> None:
    from . import figures as F

    if not isinstance(state, Mapping):
        raise TypeError(f"state must be a mapping, got {type(state).__name__}")
    params = dict(state.get("parameters", {}))
    params.update({k: v for k, v in state.items()
                   if isinstance(v, str | int | float | bool | np.number) and k != "title"})
    if params:
        doc.add(_table(["Parameter", "Value"], [[k, v] for k, v in params.items()],
                       "Dashboard parameters", table_id="state-parameters", digits=6))
    res = state.get("fairing")
    if res is not None:
        doc.add(_table(["Original", "Improved", "Iterations", "Evaluations"],
                       [[res.initial_energy, res.energy, res.n_iterations, res.n_evaluations]],
                       "Dashboard fairing run", table_id="state-fairing"))
        before = state.get("shape")
        if before is None:
            before = res.problem.shape_at(res.initial_free_knots)
        if hasattr(res.shape, "knots_u"):
            doc.fig(F.surface_wireframe(before, res.shape, "dashboard patch"))
        else:
            doc.fig(F.curve_before_after(before, res.shape, "dashboard curve"))
    fitres = state.get("fit")
    if fitres is not None:
        doc.add(_table(["RSS", "Evaluations", "Interior knots"],
                       [[fitres.rss, fitres.n_evaluations, _knot_text(_interior(fitres.curve))]],
                       "Dashboard fit", table_id="state-fit", digits=4))
        if state.get("data") is not None:
            t, pts = state["data"]
            doc.fig(F.fit_figure(np.asarray(t), np.asarray(pts), {"fit": fitres.curve},
                                 "dashboard fit", {"knots": _interior(fitres.curve)}))
    comp = state.get("compare")
    if comp is not None:
        from ..experiments.compare import summarize

        summ = summarize(comp)
        cols = [c for c in ("median", "q25", "q75", "min", "reached", "median_seconds", "runs")
                if c in summ.columns]
        doc.add(_table(["Sampler", *cols], [[i, *summ.loc[i, cols]] for i in summ.index],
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

_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1180px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}
table.data{border-collapse:collapse;margin:1em 0;font-size:.9em}
table.data caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
table.data th,table.data td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
table.data th{background:#f3f3f3}table.data td.t{text-align:left}
figure{margin:1em 0}figcaption{font-size:.85em;color:#555;max-width:900px}
.error{background:#fee;border:1px solid #c66;padding:.5em;margin:1em 0}
.meta{color:#666;font-size:.9em}nav a{margin-right:1em}
"""


def _bokeh_assets(models: Sequence[Any]) -> str:
    """BokehJS and its CSS as inline ``<script>``/``<style>`` text, and nothing by reference.

    Always ``Resources(mode="inline")``, whatever ``BOKEH_RESOURCES``/``bokeh.settings`` or
    Panel set. Bokeh adds to any bundle the ``__javascript__``/``__css__`` URLs of EVERY model
    class registered in the process (not only those in ``models``); once Panel is imported
    (and its Tabulator, ESM models loaded, as in ``panel serve``) these are links relative to
    Panel's server (``static/extensions/panel/...``) that a saved file cannot load. The report
    uses Bokeh's own models only, so those references are dropped: only inline code is kept.
    """
    from bokeh.core.templates import CSS_RESOURCES, JS_RESOURCES
    from bokeh.resources import Resources

    inline = Resources(mode="inline")
    try:
        from bokeh.embed.bundle import bundle_for_objs_and_resources

        bundle = bundle_for_objs_and_resources(list(models), inline)
        js_raw, css_raw = bundle.js_raw, bundle.css_raw
    except Exception:  # API moved: ship the whole inline bundle instead
        js_raw, css_raw = inline.js_raw, inline.css_raw
    return (JS_RESOURCES.render(js_raw=js_raw, js_files=[])
            + CSS_RESOURCES.render(css_raw=css_raw, css_files=[]))


def _render(doc: _Doc, title: str, subtitle: str) -> str:
    from bokeh.embed import components

    script, divs = ("", {})
    assets = ""
    if doc.models:
        script, divs = components(doc.models)
        assets = _bokeh_assets(list(doc.models.values()))
    body = "\n".join(doc.parts)
    for name, div in divs.items():
        body = body.replace(f"\x00{name}\x00", div)
    nav = " ".join(f'<a href="#{_esc(a)}">{_esc(t)}</a>' for a, t in doc.toc)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{_esc(title)}</title><style>{_CSS}</style>{assets}</head><body>"
            f"<h1>{_esc(title)}</h1><p class=\"meta\">{_esc(subtitle)}</p><nav>{nav}</nav>"
            f"{body}{script}</body></html>\n")


def _write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        # mkstemp makes the file private (0600); a report is an ordinary, shareable file
        # (not 0666 & ~umask: reading the umask means setting it, a race with other threads)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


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
        A subset of ``("fairing", "fit", "samplers")`` (or a comma-separated string; default
        all, ``()`` none); the sweep and state sections appear when given.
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
    all_sections = ("fairing", "fit", "samplers")
    if isinstance(sections, str):
        sections = [x.strip() for x in sections.split(",") if x.strip()]
    chosen = all_sections if sections is None else tuple(sections)
    bad = [x for x in chosen if x not in all_sections]
    if bad:
        raise ValueError(f"sections must be among {all_sections}, got {bad}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    if state is not None and not isinstance(state, Mapping):
        raise TypeError(f"state must be a mapping of dashboard values, got "
                        f"{type(state).__name__}")
    s = settings if settings is not None else ReportSettings.preset(bool(quick), int(seed))
    path = Path(path)
    start = time.perf_counter()
    doc = _Doc()
    if state is not None:
        doc.h2("state", str(state.get("title", "Dashboard")))
        doc.section("the dashboard state", lambda: _state_section(doc, state))
    if "fairing" in chosen:
        doc.h2("fairing", "Fairing by knot-vector annealing (Tables 1, 2; Figures 6, 7)")
        doc.add("<p>Control points and weights fixed; the interior knots move (each within "
                "0.5 of its default, never reordering) to minimise the curvature integral, "
                "by simulated annealing with Metropolis sampling. The paper's values are "
                "shown for reference; its shapes were randomised by hand, so the absolute "
                "numbers differ.</p>")
        doc.section("the fairing tables", lambda: _fairing_section(doc, s))
    if "fit" in chosen:
        doc.h2("fit", "Free-knot NURBS approximation (titanium, W-form)")
        doc.add("<p>Weights and control points from the linear solve for each knot vector; "
                "the knots by Levenberg-Marquardt with the order penalty and a multi-start "
                "global search. FITPACK's knots: <code>scipy.interpolate.splrep</code>'s "
                "smoothing spline with the same number of interior knots.</p>")
        doc.section("the free-knot fits", lambda: _fit_section(doc, s))
    if "samplers" in chosen:
        doc.h2("samplers", "Metropolis against emcee")
        doc.section("the sampler comparison", lambda: _compare_section(doc, s))
    if sweep is not None:
        doc.h2("sweep", "Parameter sweep")
        doc.section("the sweep heat maps", lambda: _sweep_section(doc, sweep))
    seconds = time.perf_counter() - start
    doc.h2("reproduce", "Reproduce")
    cmd = "knotlab report --out REPORT.html" + (" --quick" if quick else "")
    if seed:
        cmd += f" --seed {seed}"
    if isinstance(sweep, str | os.PathLike):
        cmd += f" --sweep {sweep}"
    doc.add(f"<p>Command: <code>{_esc(cmd)}</code>; computed in {seconds:.1f} s on "
            f"{_esc(_dt.datetime.now(_dt.UTC).strftime('%Y-%m-%d %H:%M UTC'))}.</p>")
    doc.add(_table(["Setting", "Value"], [[k, v] for k, v in asdict(s).items()],
                   "Settings", table_id="settings", digits=6))
    doc.add(_table(["Package", "Version"], _versions(), "Versions", table_id="versions"))
    if doc.errors:
        doc.add(_table(["Section error"], [[e] for e in doc.errors], "Errors",
                       table_id="errors"))
    title = "knotlab report" + (" (quick)" if quick else "")
    text = _render(doc, title, f"seed {s.seed}; {len(doc.models)} figures; "
                   f"{len(doc.errors)} section errors")
    _write_atomic(path, text)
    if strict and doc.errors:
        raise ReportError(path, doc.errors)
    return path
