"""Fairing by knot-vector annealing: :func:`fair` and its generator :func:`fair_states`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..geometry.nurbs import NurbsCurve, NurbsSurface
from .anneal import GeometricCooling, Metropolis, State, _check_k, _number, auto_temperature
from .problem import FairingProblem, check_bound

__all__ = ["SAMPLERS", "FairingResult", "fair", "fair_states"]

SAMPLERS = ("metropolis", "emcee")

#: Optional scalar fields of a sampler's states copied into ``FairingResult.trace`` when present
#: (:class:`knotlab.fairing.ensemble.EnsembleState`).
_EXTRA_TRACE = ("autocorr_time", "mean_energy")


@dataclass(frozen=True)
class FairingResult:
    """The outcome of :func:`fair`.

    Attributes
    ----------
    shape : NurbsCurve or NurbsSurface
        The shape with the best knots found.
    energy : float
        Its energy (the best seen).
    initial_energy : float
        The energy of the starting knots.
    n_iterations : int
        Temperature steps done.
    n_evaluations : int
        Energy evaluations.
    trace : dict of ndarray
        Equal-length arrays, one entry per yielded state: ``iteration``, ``temperature``,
        ``energy``, ``best_energy``, ``acceptance``, ``n_evaluations``.
    knots : ndarray, shape (n,)
        The best free knots.
    initial_knots : ndarray, shape (n,)
    t0 : float
        The initial temperature used (``t0="auto"`` resolved).
    initial_acceptance : float
        Acceptance of the first chunk of iterations (the ``t0="auto"`` target is about 0.8 for
        uphill moves; this counts all proposals).
    seconds : float
        Wall time.
    problem : FairingProblem
    """

    shape: NurbsCurve | NurbsSurface
    energy: float
    initial_energy: float
    n_iterations: int
    n_evaluations: int
    trace: dict[str, np.ndarray]
    knots: np.ndarray
    initial_knots: np.ndarray
    t0: float
    initial_acceptance: float
    seconds: float
    problem: FairingProblem = field(repr=False)

    @property
    def improvement(self) -> float:
        """Relative decrease ``1 - energy / initial_energy``."""
        return 1.0 - self.energy / self.initial_energy if self.initial_energy else 0.0


def _sampler(sampler: Any, move: str, sweeps: int, step: float | None, blocks: Any) -> Any:
    metropolis = isinstance(sampler, str) and sampler == "metropolis"
    if not metropolis and not (isinstance(sweeps, int | np.integer) and sweeps == 1):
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
                   blocks: Any = None) -> Any:
    """Check the settings of :func:`fair` that need no shape; return the sampler object.

    :func:`fair` calls it first; a sweep calls it for every configuration before it runs any.

    Raises
    ------
    TypeError, ValueError
        Naming the setting and its bad value.
    """
    _number("cooling", cooling)
    _number("k", k)
    if not 0.0 < cooling < 1.0:
        raise ValueError(f"cooling must lie in (0, 1), got {cooling!r}")
    _check_k(k)
    check_bound(bound)
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise ValueError(f"every must be an integer >= 1, got {every!r}")
    smp = _sampler(sampler, move, sweeps, step, blocks)
    if isinstance(t0, str):
        if t0 != "auto":
            raise ValueError(f"t0 must be 'auto' or a number > 0, got {t0!r}")
        if t_min is not None and (not isinstance(t_min, int | float | np.integer | np.floating)
                                  or t_min <= 0):
            raise ValueError(f"t_min must be a number > 0, got {t_min!r}")
    else:
        GeometricCooling(t0, cooling, t_min)
    return smp


def _setup(shape, metric, sampler, cooling, t0, k, t_min, bound, rng, every, move, sweeps, step,
           blocks, options):
    rng = np.random.default_rng(rng)
    smp = check_settings(cooling=cooling, t0=t0, k=k, t_min=t_min, bound=bound, every=every,
                         sampler=sampler, move=move, sweeps=sweeps, step=step, blocks=blocks)
    problem = FairingProblem(shape, metric, bound=bound, **options)
    if isinstance(t0, str):
        t0v = auto_temperature(problem, rng, 0.8, k, move=move, step=step)
        if t_min is not None and t_min >= t0v:
            raise ValueError(
                f"t_min={t_min!r} must be below t0; t0='auto' chose t0={t0v!r} for this shape")
    else:
        t0v = t0
    schedule = GeometricCooling(t0v, cooling, t_min)
    return rng, problem, smp, schedule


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
    sweeps: int = 1,
    step: float | None = None,
    blocks: Any = None,
    **options: Any,
) -> Iterator[State]:
    """The annealing run of :func:`fair` as a generator of :class:`~knotlab.fairing.anneal.State`.

    The inputs are checked when this is called (not at the first ``next``). See :func:`fair`
    for the parameters.
    """
    rng, problem, smp, schedule = _setup(shape, metric, sampler, cooling, t0, k, t_min, bound,
                                         rng, every, move, sweeps, step, blocks, options)
    return smp.states(problem, schedule, rng, every, k)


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
    sweeps: int = 1,
    step: float | None = None,
    blocks: Any = None,
    **options: Any,
) -> FairingResult:
    """Fair a curve or patch by annealing its interior knots.

    Parameters
    ----------
    shape : NurbsCurve or NurbsSurface
        Control points and weights stay fixed; the interior knots move.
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
        Each knot stays within ``bound`` of its start (default 0.5); knots never reorder.
    rng : numpy.random.Generator, int or None
    every : int, optional
        Iterations per trace entry (and per compiled chunk), default 100.
    move, sweeps, step, blocks
        :class:`~knotlab.fairing.anneal.Metropolis` options (``sampler="metropolis"`` only;
        ``move``/``step`` also shape ``t0="auto"``). ``sweeps`` other than 1 with another
        sampler is a ValueError.
    **options
        Metric options (``dt``, ``tessellation``, ``point``, ...).

    Returns
    -------
    FairingResult

    Raises
    ------
    ValueError
        Unknown metric or sampler (listing the valid names), ``sweeps != 1`` with a sampler
        other than ``"metropolis"``, cooling outside (0, 1),
        ``t0 <= 0``, ``t_min >= t0``, ``bound <= 0``, a NaN energy.
    """
    start = time.perf_counter()
    rng, problem, smp, schedule = _setup(shape, metric, sampler, cooling, t0, k, t_min, bound,
                                         rng, every, move, sweeps, step, blocks, options)
    e0 = problem.energy(problem.x0)
    rows: list[State] = list(smp.states(problem, schedule, rng, every, k))
    if not rows:
        raise ValueError("the sampler yielded no states")
    last = rows[-1]
    best_x = np.array(last.best_knots)
    trace = {
        "iteration": np.array([s.iteration for s in rows], dtype=np.int64),
        "temperature": np.array([s.temperature for s in rows]),
        "energy": np.array([s.energy for s in rows]),
        "best_energy": np.array([s.best_energy for s in rows]),
        "acceptance": np.array([s.acceptance for s in rows]),
        "n_evaluations": np.array([s.n_evaluations for s in rows], dtype=np.int64),
    }
    for name in _EXTRA_TRACE:  # sampler-specific scalars (emcee: autocorrelation time, ...)
        if all(hasattr(s, name) for s in rows):
            trace[name] = np.array([getattr(s, name) for s in rows], dtype=float)
    return FairingResult(
        shape=problem.shape_at(best_x),
        energy=float(last.best_energy),
        initial_energy=float(e0),
        n_iterations=int(last.iteration),
        n_evaluations=int(last.n_evaluations),
        trace=trace,
        knots=best_x,
        initial_knots=np.array(problem.x0),
        t0=float(schedule.t0),
        initial_acceptance=float(rows[0].acceptance),
        seconds=time.perf_counter() - start,
        problem=problem,
    )
