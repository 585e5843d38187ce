"""Fairing by knot-vector annealing: :func:`fair` and its run object :func:`fair_states`.

``fair_states(shape, ...)`` checks every input and returns a :class:`FairingRun`: an iterator of
:class:`~knotlab.fairing.anneal.State` that also builds the :class:`FairingResult` of the states
consumed so far (:meth:`FairingRun.result`). :func:`fair` is exactly ``run = fair_states(...)``,
exhaust it, ``run.result()``, so the function, the generator and the dashboard (which stops a
run by not asking for the next state, then calls ``run.result()``) can never disagree.

The paper's Tables 1 and 2 are :mod:`knotlab.experiments.tables`.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _checks
from ..geometry.nurbs import NurbsCurve, NurbsSurface
from .anneal import MAX_ITERATIONS, GeometricCooling, Metropolis, State, auto_temperature
from .problem import FairingProblem

__all__ = ["SAMPLERS", "TRACE_LENGTH", "FairingResult", "FairingRun", "check_settings", "fair",
           "fair_states"]

SAMPLERS = ("metropolis", "emcee")

#: Most rows a :attr:`FairingResult.trace` holds, whatever the run's length (see
#: :class:`FairingRun`).
TRACE_LENGTH = 2048

_TRACE_FIELDS = ("iteration", "temperature", "energy", "best_energy", "acceptance",
                 "n_evaluations")
#: Optional scalar fields of a sampler's states copied into ``FairingResult.trace`` when present
#: (:class:`knotlab.fairing.ensemble.EnsembleState`).
_EXTRA_TRACE = ("autocorr_time", "mean_energy")


@dataclass(frozen=True)
class FairingResult:
    """The outcome of :func:`fair` (or of the states of a :class:`FairingRun` consumed so far).

    Attributes
    ----------
    shape : NurbsCurve or NurbsSurface
        The shape with the best knots found.
    energy : float
        Its energy (the best seen; equal to ``kl.energy(shape)`` to 1e-9 relative: the samplers
        keep a running sum, resynchronised with a full sum every 1024 proposals).
    initial_energy : float
        The energy of the starting knots.
    n_iterations : int
        Temperature steps done.
    n_evaluations : int
        Energy evaluations.
    trace : dict of ndarray
        Equal-length arrays ``iteration``, ``temperature``, ``energy``, ``best_energy``,
        ``acceptance``, ``n_evaluations`` (and the sampler's extras): one row per regular state
        (every ``every`` iterations) and the last state; on long runs every second row is
        dropped whenever the trace would exceed :data:`TRACE_LENGTH` rows.
    free_knots : ndarray, shape (n,)
        The best free knots.
    initial_free_knots : ndarray, shape (n,)
    t0 : float
        The initial temperature used (``t0="auto"`` resolved).
    initial_acceptance : float
        Acceptance over the first ``every`` iterations (the ``t0="auto"`` target is about 0.8
        for uphill moves; this counts all proposals).
    seconds : float
        Wall time spent computing: the setup and producing the states consumed.
    problem : FairingProblem
    """

    shape: NurbsCurve | NurbsSurface
    energy: float
    initial_energy: float
    n_iterations: int
    n_evaluations: int
    trace: dict[str, np.ndarray]
    free_knots: np.ndarray
    initial_free_knots: np.ndarray
    t0: float
    initial_acceptance: float
    seconds: float
    problem: FairingProblem = field(repr=False)

    @property
    def improvement(self) -> float:
        """Relative decrease ``1 - energy / initial_energy``."""
        return 1.0 - self.energy / self.initial_energy if self.initial_energy else 0.0


def _row(state: Any, extras: tuple[str, ...]) -> tuple:
    return (*(getattr(state, f) for f in _TRACE_FIELDS),
            *(float(getattr(state, f, math.nan)) for f in extras))


class FairingRun(Iterator[State]):
    """An annealing run: an iterator of states that can build its result at any point.

    Made by :func:`fair_states` (every input is checked there). Iterate it (``next(run)``,
    ``for state in run``) to advance the run; stop whenever you like (``run.close()`` frees the
    sampler). A run yields a state at least every ``every`` iterations and, with the built-in
    samplers, whenever 0.2 s of work passed, so a consumer can stop any run promptly.

    Attributes
    ----------
    problem : FairingProblem
    schedule : GeometricCooling
    sampler : object
    t0 : float
        The initial temperature (``t0="auto"`` resolved).
    initial_energy : float
    first, latest : State or None
        The first and the latest state consumed.
    """

    def __init__(self, problem: FairingProblem, sampler: Any, schedule: Any, rng: Any,
                 every: int, k: float, started: float) -> None:
        self.problem = problem
        self.schedule = schedule
        self.sampler = sampler
        self.t0 = float(schedule.t0)
        self.initial_energy = float(problem.energy(problem.x0))
        self._states = sampler.states(problem, schedule, rng, every, k)
        self.first: State | None = None
        self.latest: State | None = None
        self._first_regular: State | None = None
        self._rows: list[tuple[int, tuple]] = []  # (count of regular states, trace row)
        self._count = 0
        self._stride = 1
        self._extras: tuple[str, ...] | None = None
        self._lock = threading.Lock()
        self._seconds = time.perf_counter() - started

    def __iter__(self) -> FairingRun:
        return self

    def __next__(self) -> State:
        start = time.perf_counter()
        try:
            s = next(self._states)
        finally:
            self._seconds += time.perf_counter() - start
        with self._lock:
            if self.first is None:
                self.first = s
                self._extras = tuple(f for f in _EXTRA_TRACE if hasattr(s, f))
            self.latest = s
            if not getattr(s, "progress", False):
                self._record(s)
        return s

    def _record(self, s: State) -> None:
        """Keep every ``stride``-th regular state; halve the rows when they exceed the limit."""
        if self._first_regular is None:
            self._first_regular = s
        self._count += 1
        if self._count % self._stride:
            return
        self._rows.append((self._count, _row(s, self._extras)))
        if len(self._rows) > TRACE_LENGTH:
            self._stride *= 2
            self._rows = [r for r in self._rows if r[0] % self._stride == 0]

    def close(self) -> None:
        """Stop the run (the states consumed so far still give :meth:`result`)."""
        close = getattr(self._states, "close", None)
        if close is not None:
            close()

    def result(self) -> FairingResult:
        """The :class:`FairingResult` of the states consumed so far (cheap; any time after the
        first state): the best knots and energy of the latest state, the trace of the regular
        states and the latest one.

        Raises
        ------
        ValueError
            If no state has been consumed yet.
        """
        with self._lock:
            last = self.latest
            if last is None:
                raise ValueError("the run has yielded no state yet; call next(run) first")
            rows = [r for _, r in self._rows]
            extras = self._extras
            first = self._first_regular or self.first
            seconds = self._seconds
        if not rows or rows[-1][0] != last.iteration:
            rows.append(_row(last, extras))
        columns = list(zip(*rows, strict=True))
        trace = {name: np.array(col, dtype=np.int64 if name in ("iteration", "n_evaluations")
                                else float)
                 for name, col in zip((*_TRACE_FIELDS, *extras), columns, strict=True)}
        best = np.array(last.best_free_knots, dtype=float)
        p = self.problem
        return FairingResult(
            shape=p.shape_at(best),
            energy=float(last.best_energy),
            initial_energy=self.initial_energy,
            n_iterations=int(last.iteration),
            n_evaluations=int(last.n_evaluations),
            trace=trace,
            free_knots=best,
            initial_free_knots=np.array(p.x0),
            t0=self.t0,
            initial_acceptance=float(first.acceptance),
            seconds=seconds,
            problem=p,
        )


def _sampler(sampler: Any, move: Any, sweeps: Any, step: Any, blocks: Any) -> Any:
    metropolis = isinstance(sampler, str) and sampler == "metropolis"
    if not metropolis and not (isinstance(sweeps, int | np.integer) and not isinstance(sweeps, bool)
                               and sweeps == 1):
        raise ValueError(f"sweeps={sweeps!r} applies to sampler='metropolis' only (Metropolis "
                         f"steps per temperature), got sampler={sampler!r}; an ensemble's "
                         "budget is its walkers times its iterations")
    if isinstance(sampler, str):
        if sampler == "metropolis":
            return Metropolis(move=move, sweeps=sweeps, step=step, blocks=blocks)
        if sampler == "emcee":
            from .ensemble import EnsembleSampler

            return EnsembleSampler()
    elif callable(getattr(sampler, "states", None)):
        return sampler
    raise ValueError(f"unknown sampler {sampler!r}; valid samplers: {', '.join(SAMPLERS)} "
                     "or an object with a .states(problem, schedule, rng, every, k) method")


def check_settings(*, cooling: Any = 0.999, t0: Any = "auto", k: Any = 1.0, t_min: Any = None,
                   bound: Any = 0.5, every: Any = 100, sampler: Any = "metropolis",
                   move: Any = "single", sweeps: Any = 1, step: Any = None,
                   blocks: Any = None, max_iterations: Any = MAX_ITERATIONS) -> Any:
    """Check the settings of :func:`fair` that need no shape; return the sampler object.

    The one check of these settings: :func:`fair_states` calls it first, and a sweep calls it
    for every configuration before it runs any. The schedule's length is checked against
    ``max_iterations`` here whenever it does not depend on the shape (a numeric ``t0``, or
    ``t_min=None``), otherwise once ``t0="auto"`` is resolved.

    Raises
    ------
    TypeError, ValueError
        Naming the setting and its bad value (TypeError for a wrong type).
    """
    cooling = _checks.unit_interval("cooling", cooling)
    _checks.positive("k", k)
    _checks.positive("bound", bound)
    _checks.positive_integer("every", every)
    max_iterations = _checks.positive_integer("max_iterations", max_iterations)
    smp = _sampler(sampler, move, sweeps, step, blocks)
    if t_min is not None:
        _checks.positive("t_min", t_min)
    if isinstance(t0, str):
        if t0 != "auto":
            raise ValueError(f"t0 must be 'auto' or a number > 0, got {t0!r}")
        if t_min is None:  # the length depends on t_min / t0 only: 1e-4
            GeometricCooling(1.0, cooling, None, max_iterations)
    else:
        GeometricCooling(t0, cooling, t_min, max_iterations)
    return smp


def fair_states(
    shape: NurbsCurve | NurbsSurface,
    *,
    metric: str | Callable = "curvature",
    sampler: Any = "metropolis",
    cooling: float = 0.999,
    t0: float | str = "auto",
    k: float = 1.0,
    t_min: float | None = None,
    bound: float = 0.5,
    rng: Any = None,
    every: int = 100,
    move: str = "single",
    sweeps: int | str = 1,
    step: float | None = None,
    blocks: Any = None,
    max_iterations: int = MAX_ITERATIONS,
    **options: Any,
) -> FairingRun:
    """The annealing run of :func:`fair`: a :class:`FairingRun` (an iterator of
    :class:`~knotlab.fairing.anneal.State` with ``.result()``).

    Every input is checked when this is called (not at the first ``next``), and ``t0="auto"``
    is resolved here. See :func:`fair` for the parameters.
    """
    started = time.perf_counter()
    smp = check_settings(cooling=cooling, t0=t0, k=k, t_min=t_min, bound=bound, every=every,
                         sampler=sampler, move=move, sweeps=sweeps, step=step, blocks=blocks,
                         max_iterations=max_iterations)
    rng = np.random.default_rng(rng)
    problem = FairingProblem(shape, metric, bound=bound, **options)
    if isinstance(t0, str):
        t0v = auto_temperature(problem, rng, 0.8, k, move=move, step=step)
        if t_min is not None and t_min >= t0v:
            raise ValueError(
                f"t_min={t_min!r} must be below t0; t0='auto' chose t0={t0v!r} for this shape")
    else:
        t0v = t0
    schedule = GeometricCooling(t0v, cooling, t_min, max_iterations)
    return FairingRun(problem, smp, schedule, rng, every, k, started)


def fair(
    shape: NurbsCurve | NurbsSurface,
    *,
    metric: str | Callable = "curvature",
    sampler: Any = "metropolis",
    cooling: float = 0.999,
    t0: float | str = "auto",
    k: float = 1.0,
    t_min: float | None = None,
    bound: float = 0.5,
    rng: Any = None,
    every: int = 100,
    move: str = "single",
    sweeps: int | str = 1,
    step: float | None = None,
    blocks: Any = None,
    max_iterations: int = MAX_ITERATIONS,
    **options: Any,
) -> FairingResult:
    """Fair a curve or patch by annealing its interior knots.

    Parameters
    ----------
    shape : NurbsCurve or NurbsSurface
        Control points and weights stay fixed; the interior knots move, starting from the
        shape's own. Mapping the knots ``t -> a t + b`` maps the result the same way.
    metric : str or callable, optional
        See :mod:`knotlab.fairing.energy` (default ``"curvature"``), or ``f(shape) -> float``.
    sampler : {"metropolis", "emcee"} or object, optional
        ``"emcee"`` uses :class:`knotlab.fairing.ensemble.EnsembleSampler`; any object with
        ``.states(problem, schedule, rng, every, k)`` works.
    cooling : float, optional
        Geometric cooling factor in ``(0, 1)``, default 0.999.
    t0 : "auto" or float, optional
        Initial temperature; ``"auto"`` (default) targets 80 % acceptance of uphill moves
        (:func:`~knotlab.fairing.anneal.auto_temperature`).
    k : float, optional
        Boltzmann constant (only ``k * T`` matters), default 1.
    t_min : float, optional
        Final temperature; default ``t0 * 1e-4``.
    bound : float, optional
        Each knot stays within ``bound`` times its neighbouring knot spans of its start
        (default 0.5: on unit-spaced knots the paper's ``+-0.5``); knots never reorder.
    rng : numpy.random.Generator, int or None
    every : int, optional
        Iterations per trace entry (a regular state), default 100.
    move, sweeps, step, blocks
        :class:`~knotlab.fairing.anneal.Metropolis` options (``sampler="metropolis"`` only;
        ``move``/``step`` also shape ``t0="auto"``). ``sweeps`` other than 1 with another
        sampler is a ValueError. ``step`` is in units of the neighbouring spans, like
        ``bound``.
    max_iterations : int, optional
        The longest schedule accepted (default :data:`~knotlab.fairing.anneal.MAX_ITERATIONS`,
        ten million iterations).
    **options
        Metric options (``dt``, ``tessellation``, ``point``, ...; ``dt`` and ``tessellation``
        count in mean knot spans).

    Returns
    -------
    FairingResult
        ``fair_states(...)`` run to its end, then ``.result()``.

    Raises
    ------
    ValueError
        Unknown metric or sampler (listing the valid names), ``sweeps != 1`` with a sampler
        other than ``"metropolis"``, cooling outside (0, 1), ``t0 <= 0``, ``t_min >= t0``,
        ``bound <= 0``, a schedule longer than ``max_iterations``, a non-finite energy at the
        start, a NaN energy.
    TypeError
        A setting of the wrong type (``sweeps="x"``, ``cooling="0.9"``).
    """
    run = fair_states(shape, metric=metric, sampler=sampler, cooling=cooling, t0=t0, k=k,
                      t_min=t_min, bound=bound, rng=rng, every=every, move=move, sweeps=sweeps,
                      step=step, blocks=blocks, max_iterations=max_iterations, **options)
    for _ in run:
        pass
    return run.result()
