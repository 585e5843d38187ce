"""Metropolis against the emcee ensemble at an equal number of energy evaluations.

:func:`compare_samplers` runs every sampler with every seed on one fairing problem and returns a
tidy :class:`pandas.DataFrame`, one row per (sampler, seed); ``df.attrs["traces"]`` holds the
per-run traces (best energy against evaluations) and :func:`trace_quantiles` turns them into
median / quartile curves. Plain data only: the dashboard and the report draw them.

How the budget is shared
------------------------
All runs of one comparison use the same initial temperature ``t0`` (by default
:func:`~knotlab.fairing.anneal.auto_temperature` at seed 0, the paper's 80 % rule), the same
``t_min``
and a geometric schedule from ``t0`` to ``t_min``. A run may spend at most ``budget`` energy
evaluations, as each sampler counts them in ``State.n_evaluations``: Metropolis counts only
proposals inside the feasible set (infeasible ones are rejected for free), the ensemble counts
every proposal of every walker (conservative). The schedule is stretched so that each sampler
finishes cooling at about its budget: the ensemble's schedule is indexed by evaluations, so it
gets ``budget`` ticks and ``max_evaluations=budget``; for any other sampler a first run with
``budget`` ticks measures its evaluations per tick ``r`` and, if it spent less than 98 % of the
budget, the next run uses ``budget / r`` ticks (up to three calibration runs; only the last
run's time is counted). The
stream of states is cut at the budget: the reported ``best_energy`` is that of the last state
within it.

``evaluations_to_within_0.5%_of_best_known``: the first yielded state whose best energy is
within ``tolerance`` (relative) of the best known energy (the best of all runs of the
comparison, or ``best_known`` if lower), resolved to the states yielded (about ``n_points``
per run); NaN if never reached. Where the start is already within 0.5 % (helix, circle) this
is just the first state, so ``evaluations_to_95%_of_improvement`` also records the first state
whose best energy has made 95 % of the way from the initial energy to the best known.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from .. import _checks
from ..fairing.anneal import GeometricCooling, Metropolis, auto_temperature
from ..fairing.ensemble import EnsembleSampler
from ..fairing.problem import FairingProblem

__all__ = [
    "DEFAULT_SAMPLERS",
    "SAMPLERS",
    "compare_samplers",
    "summarize",
    "trace_quantiles",
    "traces_frame",
]

#: Named samplers: a factory per name (fresh objects for every comparison).
SAMPLERS: dict[str, Callable[[], Any]] = {
    "metropolis": lambda: Metropolis("single"),
    "metropolis-single": lambda: Metropolis("single"),
    "metropolis-all": lambda: Metropolis("all"),
    "emcee": lambda: EnsembleSampler(),  # default moves: DE 0.8 + DE-snooker 0.2
    "emcee-stretch": lambda: EnsembleSampler(moves="stretch"),
    "emcee-de": lambda: EnsembleSampler(moves="de"),
    "emcee-desnooker": lambda: EnsembleSampler(moves="desnooker"),
    "emcee-de+snooker": lambda: EnsembleSampler(moves=[("de", 0.8), ("desnooker", 0.2)]),
    "emcee-walk": lambda: EnsembleSampler(moves="walk"),
    "emcee-kde": lambda: EnsembleSampler(moves="kde"),
}

#: Samplers compared by default: Metropolis with one knot / all knots per move, three emcee moves.
DEFAULT_SAMPLERS: tuple[str, ...] = (
    "metropolis-single",
    "metropolis-all",
    "emcee-stretch",
    "emcee-de",
    "emcee-de+snooker",
)

_TRACE_KEYS = ("n_evaluations", "best_energy", "energy", "temperature", "acceptance")
_CALIBRATE_BELOW = 0.98
_CALIBRATE_PASSES = 3


def _resolve_samplers(samplers: Any) -> dict[str, Any]:
    if isinstance(samplers, str):
        samplers = (samplers,)
    if isinstance(samplers, Mapping):
        items = list(samplers.items())
    elif isinstance(samplers, Sequence):
        items = []
        for s in samplers:
            if isinstance(s, str):
                items.append((s, s))
            elif isinstance(s, tuple) and len(s) == 2 and isinstance(s[0], str):
                items.append(s)
            else:
                raise TypeError(
                    f"samplers entries must be names in {sorted(SAMPLERS)} or (label, sampler) "
                    f"pairs; got {s!r}"
                )
    else:
        raise TypeError(f"samplers must be a sequence or a mapping; got {samplers!r}")
    if not items:
        raise ValueError("samplers must not be empty")
    out: dict[str, Any] = {}
    for label, s in items:
        if label in out:
            raise ValueError(f"duplicate sampler label {label!r}")
        if isinstance(s, str):
            if s not in SAMPLERS:
                raise ValueError(f"unknown sampler {s!r}; choose from {sorted(SAMPLERS)}")
            s = SAMPLERS[s]()
        elif not callable(getattr(s, "states", None)):
            raise TypeError(f"sampler {label!r} has no .states method: {s!r}")
        out[label] = s
    return out


def _problem(shape: Any, metric: Any, bound: float, options: dict) -> FairingProblem:
    if isinstance(shape, FairingProblem):
        if options:
            raise TypeError(f"metric options given with a FairingProblem: {sorted(options)}")
        return shape
    if isinstance(shape, str):
        from .. import shapes

        shape = shapes.curve(shape) if shape in shapes.CURVES else shapes.surface(shape)
    return FairingProblem(shape, metric, bound=bound, **options)


def _schedule(t0: float, t_min: float, ticks: int) -> GeometricCooling:
    factor = math.exp(math.log(t_min / t0) / max(ticks, 1))
    return GeometricCooling(t0, factor, t_min)


def _every(sampler: Any, ndim: int, ticks: int, n_points: int) -> int:
    every = max(1, ticks // n_points)
    if isinstance(sampler, EnsembleSampler) and sampler.schedule_unit == "evaluation":
        every = max(1, every // sampler.walkers_for(ndim))
    return every


def _run(sampler, problem, schedule, seed, every, k, budget):
    """Consume states up to ``budget`` evaluations; -> (states, seconds)."""
    rng = np.random.default_rng(seed)
    states = []
    start = time.perf_counter()
    for st in sampler.states(problem, schedule, rng, every, k):
        if getattr(st, "progress", False):  # a time-driven extra state: not a trace point
            continue
        if st.n_evaluations > budget:
            break
        states.append(st)
    return states, time.perf_counter() - start


def compare_samplers(
    shape: Any,
    samplers: Any = DEFAULT_SAMPLERS,
    seeds: Any = (0, 1, 2),
    budget: int = 10_000,
    *,
    metric: Any = "curvature",
    bound: float = 0.5,
    t0: float | str = "auto",
    t_min: float | None = None,
    k: float = 1.0,
    best_known: float | None = None,
    tolerance: float = 0.005,
    improvement: float = 0.95,
    n_points: int = 200,
    **metric_options: Any,
):
    """Run each sampler with each seed at an equal energy-evaluation budget.

    Parameters
    ----------
    shape : NurbsCurve, NurbsSurface, str or FairingProblem
        The shape (a name of :mod:`knotlab.shapes`) or a ready problem.
    samplers : sequence or mapping, optional
        Names of :data:`SAMPLERS` (default :data:`DEFAULT_SAMPLERS`), ``(label, sampler)``
        pairs, or a mapping label -> sampler/name; a sampler is any object with
        ``.states(problem, schedule, rng, every, k)``.
    seeds : int or sequence of int, optional
        Seeds (an int ``n`` means ``range(n)``); each run gets ``np.random.default_rng(seed)``.
    budget : int, optional
        Energy evaluations per run.
    metric, bound, **metric_options
        The fairing problem (as :class:`~knotlab.fairing.problem.FairingProblem`).
    t0 : float or "auto", optional
        Initial temperature shared by all runs; ``"auto"``: ``auto_temperature`` at seed 0.
    t_min : float, optional
        Final temperature; default ``t0 * 1e-4`` (as
        :class:`~knotlab.fairing.anneal.GeometricCooling`).
    k : float, optional
        Boltzmann constant.
    best_known : float, optional
        Reference energy; the best of all runs is used if lower or if not given.
    tolerance : float, optional
        Relative gap for the "evaluations to within" column (default 0.5 %).
    improvement : float, optional
        Fraction of the available improvement ``initial_energy - best_known`` for the
        ``evaluations_to_95%_of_improvement`` column (default 0.95; the name follows it).
    n_points : int, optional
        About how many states (trace points) each run yields.

    Returns
    -------
    pandas.DataFrame
        One row per sampler and seed: ``sampler``, ``seed``, ``best_energy``,
        ``evaluations_to_within_0.5%_of_best_known`` (the name follows ``tolerance``),
        ``evaluations_to_95%_of_improvement``, ``n_evaluations``, ``seconds``,
        ``gap_percent`` (to the best known),
        ``initial_energy``, ``iterations``, ``acceptance`` (last state), ``t0``, ``budget``,
        ``best_known``. ``df.attrs["traces"]``: ``{label: [trace, ...]}`` in seed order, each
        trace a dict of equal-length arrays ``n_evaluations``, ``best_energy``, ``energy``,
        ``temperature``, ``acceptance``; ``df.attrs["within_column"]`` and
        ``df.attrs["improvement_column"]`` the two columns' names.
    """
    import pandas as pd

    budget = _checks.integer("budget", budget, low=10)
    n_points = _checks.integer("n_points", n_points, low=1)
    if isinstance(seeds, int | np.integer) and not isinstance(seeds, bool):
        seeds = range(int(seeds))
    seeds = [int(s) for s in seeds]
    if not seeds:
        raise ValueError("seeds must not be empty")
    tolerance = float(tolerance)
    if not (0 <= tolerance < 1):
        raise ValueError(f"tolerance must be in [0, 1); got {tolerance}")
    improvement = float(improvement)
    if not (0 < improvement <= 1):
        raise ValueError(f"improvement must be in (0, 1]; got {improvement}")
    named = _resolve_samplers(samplers)
    problem = _problem(shape, metric, bound, metric_options)
    if isinstance(t0, str):
        if t0 != "auto":
            raise ValueError(f"t0 must be 'auto' or a number > 0; got {t0!r}")
        t0 = auto_temperature(problem, 0, 0.8, k)
    t0 = float(t0)
    t_min = t0 * 1e-4 if t_min is None else float(t_min)
    e0 = problem.energy(problem.x0)

    rows, traces = [], {}
    for label, sampler in named.items():
        traces[label] = []
        for seed in seeds:
            smp, ticks, passes = sampler, budget, _CALIBRATE_PASSES
            if isinstance(sampler, EnsembleSampler):
                smp = copy.copy(sampler)
                smp.max_evaluations = budget
                if smp.schedule_unit == "evaluation":
                    passes = 0  # ticks are evaluations already
            for attempt in range(passes + 1):
                sched = _schedule(t0, t_min, ticks)
                every = _every(smp, problem.ndim, ticks, n_points)
                states, seconds = _run(smp, problem, sched, seed, every, k, budget)
                used = states[-1].n_evaluations if states else 0
                if attempt == passes or not 0 < used < _CALIBRATE_BELOW * budget:
                    break
                ticks = math.ceil(ticks * budget / used)
            if not states:
                raise ValueError(f"sampler {label!r} yielded no state within budget={budget}")
            last = states[-1]
            trace = {key: np.array([getattr(s, key) for s in states]) for key in _TRACE_KEYS}
            traces[label].append(trace)
            rows.append(
                {
                    "sampler": label,
                    "seed": seed,
                    "best_energy": float(last.best_energy),
                    "n_evaluations": int(last.n_evaluations),
                    "seconds": seconds,
                    "initial_energy": float(e0),
                    "iterations": int(last.iteration),
                    "acceptance": float(last.acceptance),
                    "t0": t0,
                    "budget": budget,
                }
            )
    df = pd.DataFrame(rows)
    ref = float(df["best_energy"].min())
    if best_known is not None:
        ref = min(ref, float(best_known))
    threshold = ref + tolerance * abs(ref)
    within = f"evaluations_to_within_{100 * tolerance:g}%_of_best_known"
    runs = [tr for label in named for tr in traces[label]]  # in the order of the rows
    df.insert(3, within, _evaluations_to(runs, threshold))
    # the 0.5 % criterion is loose where the start is already close (helix, circle): also time
    # the approach to the best known relative to the improvement available
    frac = f"evaluations_to_{100 * improvement:g}%_of_improvement"
    target = ref + (1.0 - improvement) * (e0 - ref)
    df.insert(4, frac, _evaluations_to(runs, target))
    df.insert(7, "gap_percent", 100.0 * (df["best_energy"] - ref) / abs(ref) if ref else 0.0)
    df["best_known"] = ref
    df.attrs["traces"] = traces
    df.attrs["within_column"] = within
    df.attrs["improvement_column"] = frac
    return df


def _evaluations_to(runs: Sequence[dict[str, np.ndarray]], level: float) -> list[float]:
    """Per trace, the evaluations at the first state whose best energy is ``<= level`` (NaN if
    none)."""
    out = []
    for tr in runs:
        hit = np.flatnonzero(tr["best_energy"] <= level)
        out.append(float(tr["n_evaluations"][hit[0]]) if hit.size else math.nan)
    return out


def summarize(df):
    """Per-sampler summary of a :func:`compare_samplers` table.

    Returns
    -------
    pandas.DataFrame
        Indexed by sampler (in the table's order): ``median``, ``q25``, ``q75``, ``min``,
        ``max`` of ``best_energy``; ``median_gap_percent``; ``reached`` (fraction of runs that
        came within the tolerance); ``median_evaluations_to_within`` (over the runs that did);
        ``median_evaluations_to_improvement``;
        ``median_seconds``; ``runs``; ``rank`` (1 = lowest median best energy).
    """
    import pandas as pd

    within = df.attrs.get("within_column") or next(
        c for c in df.columns if c.startswith("evaluations_to_within")
    )
    frac = df.attrs.get("improvement_column") or next(
        (c for c in df.columns if c.endswith("_of_improvement")), None
    )
    out = {}
    for label, g in df.groupby("sampler", sort=False):
        e = g["best_energy"]
        out[label] = {
            "median": e.median(),
            "q25": e.quantile(0.25),
            "q75": e.quantile(0.75),
            "min": e.min(),
            "max": e.max(),
            "median_gap_percent": g["gap_percent"].median(),
            "reached": float(g[within].notna().mean()),
            "median_evaluations_to_within": g[within].median(),
            "median_evaluations_to_improvement": g[frac].median() if frac else math.nan,
            "median_seconds": g["seconds"].median(),
            "runs": len(g),
        }
    s = pd.DataFrame.from_dict(out, orient="index")
    s.index.name = "sampler"
    s["rank"] = s["median"].rank(method="min").astype(int)
    return s


def traces_frame(traces: Mapping[str, Sequence[Mapping[str, np.ndarray]]], seeds=None):
    """The traces of :func:`compare_samplers` as one long table.

    Returns
    -------
    pandas.DataFrame
        Columns ``sampler``, ``run`` (index in seed order, or the seed if ``seeds`` is given)
        and the trace keys.
    """
    import pandas as pd

    parts = []
    for label, runs in traces.items():
        for j, tr in enumerate(runs):
            part = pd.DataFrame({key: np.asarray(v) for key, v in tr.items()})
            part.insert(0, "run", j if seeds is None else seeds[j])
            part.insert(0, "sampler", label)
            parts.append(part)
    return pd.concat(parts, ignore_index=True)


def trace_quantiles(
    traces: Mapping[str, Sequence[Mapping[str, np.ndarray]]],
    n_grid: int = 100,
    value: str = "best_energy",
    x: str = "n_evaluations",
):
    """Median and quartile curves of ``value`` against evaluations, per sampler.

    Each run's trace is read as a step function (the last state at or before each grid point);
    grid points before a run's first state are NaN for that run and are left out of the
    quantiles there.

    Parameters
    ----------
    traces : mapping label -> sequence of traces
        ``df.attrs["traces"]`` of :func:`compare_samplers`.
    n_grid : int
        Grid points, evenly spaced from 0 to the largest evaluation count.
    value, x : str
        Trace keys.

    Returns
    -------
    pandas.DataFrame
        Columns ``sampler``, ``n_evaluations`` (the grid), ``median``, ``q25``, ``q75``,
        ``n_runs`` (runs with a value at that point).
    """
    import pandas as pd

    n_grid = _checks.integer("n_grid", n_grid, low=2)
    top = max(float(np.max(tr[x])) for runs in traces.values() for tr in runs)
    grid = np.linspace(0.0, top, n_grid)
    parts = []
    for label, runs in traces.items():
        Y = np.full((len(runs), n_grid), np.nan)
        for j, tr in enumerate(runs):
            xs, ys = np.asarray(tr[x], float), np.asarray(tr[value], float)
            idx = np.searchsorted(xs, grid, side="right") - 1
            ok = idx >= 0
            Y[j, ok] = ys[idx[ok]]
        counts = np.sum(np.isfinite(Y), axis=0)
        with np.errstate(all="ignore"):
            q = np.full((3, n_grid), np.nan)
            cols = counts > 0
            q[:, cols] = np.nanquantile(Y[:, cols], [0.5, 0.25, 0.75], axis=0)
        parts.append(
            pd.DataFrame(
                {
                    "sampler": label,
                    "n_evaluations": grid,
                    "median": q[0],
                    "q25": q[1],
                    "q75": q[2],
                    "n_runs": counts,
                }
            )
        )
    return pd.concat(parts, ignore_index=True)
