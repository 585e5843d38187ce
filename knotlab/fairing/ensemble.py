"""emcee's affine-invariant ensemble behind the annealing interface.

:class:`EnsembleSampler` is the alternative to :class:`knotlab.fairing.anneal.Metropolis`: it
has the same
``states(problem, schedule, rng, every, k)`` generator, so ``kl.fair(shape, sampler="emcee")``
and the dashboard treat both alike.

Target and annealing
--------------------
At temperature ``T`` the walkers sample ``p(x) ~ exp(-E(x) / (k T))`` over the problem's knot box
``lower <= x <= upper`` (log-probability ``-inf`` outside it without an energy evaluation,
and ``-inf`` wherever the energy is not finite:
:meth:`~knotlab.fairing.problem.FairingProblem.energy_batch`
returns ``inf`` where knots would not be strictly increasing, which the box alone does not
prevent when ``bound > 0.5``). One :class:`emcee.EnsembleSampler` is
built per run; the temperature is held in a mutable attribute of the log-probability object and
lowered between short ``sample`` calls (a *stage* of ``stage_steps`` ensemble steps). At each
stage change the walkers' cached log-probabilities are rescaled from their stored energies (emcee
blobs), so a change of temperature costs no energy evaluation.

What an iteration is
--------------------
One *iteration* is one ensemble step: every walker proposes one move (emcee's red-blue split,
two half-ensembles in turn), so one iteration costs ``n_walkers`` energy evaluations.
``State.n_evaluations`` counts every proposal, ``n_walkers * (iterations + 1)`` (the ``+ 1`` is the
initial ensemble), including proposals outside the box whose energy is not computed. The cooling
schedule is indexed by energy evaluations by default (``schedule_unit="evaluation"``): after
``n`` evaluations the temperature is the one Metropolis has after ``n`` single-evaluation
iterations, so both samplers cool alike at an equal budget. A run ends where the schedule ends
(``schedule.n_iterations`` ticks, i.e. ``T < t_min``) or at ``max_evaluations``.
``schedule_unit="step"`` advances the schedule one tick per ensemble step instead
(``n_walkers`` times more evaluations for the same schedule). Metropolis counts only proposals
inside the feasible set as evaluations; counting every ensemble proposal is the conservative
choice for the comparison.

Reported values
---------------
``energy`` / ``free_knots`` in each yielded :class:`EnsembleState` are the lowest-energy walker of
the current ensemble; ``best_energy`` / ``best_free_knots`` the lowest energy of every point
evaluated so far (for Metropolis these coincide with the best accepted state, since a downhill
proposal is always accepted; an ensemble move may reject a downhill proposal, and its energy
still counts).
``acceptance`` is emcee's acceptance fraction over the steps since the previous regular state,
``autocorr_time`` the integrated autocorrelation time (in steps, maximum over the knots) of the
walkers over the same steps, computed as :func:`emcee.autocorr.integrated_time` does but without
its chain-length warning. Under annealing the chain is not stationary and a block of ``every``
steps is short, so read it as a mixing indicator; it is ``nan`` for blocks shorter than
10 steps or when the walkers do not move. ``every`` counts ensemble steps. Besides every
``every`` steps, a state is yielded whenever ``yield_seconds`` (default 0.2 s) of work passed
since the last one (``progress=True``, between two stages; one ensemble step is the smallest
piece of work, so on a huge shape the wait is one step); such states change nothing in the run.

Moves and cost
--------------
The default moves are :data:`DEFAULT_MOVES` (differential evolution with snooker updates); any
emcee move or mixture can be chosen. With ``vectorize=True`` each half-ensemble is one call of
the compiled ``energy_batch``; what remains is emcee's own Python bookkeeping, roughly 0.3-1 ms
per ensemble step, so at equal evaluations the ensemble takes more wall time than the compiled
Metropolis chunks (``bench/bench_compare.py`` prints the ratio).

Randomness: the initial ball is drawn from the Generator, and emcee's legacy
:class:`numpy.random.RandomState` is seeded from the same Generator, so the same seed gives the
same states bit for bit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any

import emcee
import numpy as np

from .. import _checks
from .anneal import State

__all__ = [
    "DEFAULT_MOVES",
    "MOVES",
    "EnsembleSampler",
    "EnsembleState",
    "integrated_time",
    "make_moves",
]

#: emcee moves selectable by name.
MOVES: dict[str, type] = {
    "stretch": emcee.moves.StretchMove,
    "walk": emcee.moves.WalkMove,
    "de": emcee.moves.DEMove,
    "desnooker": emcee.moves.DESnookerMove,
    "kde": emcee.moves.KDEMove,
}

#: Default moves: differential evolution with 20 % snooker updates (emcee's documented mixture
#: for multimodal targets). On the paper's curves it anneals better than the stretch move at an
#: equal budget (``bench/bench_compare.py``).
DEFAULT_MOVES: tuple[tuple[str, float], ...] = (("de", 0.8), ("desnooker", 0.2))

_MIN_AUTOCORR_STEPS = 10
_MAX_INIT_ROUNDS = 100
_SCHEDULE_UNITS = ("evaluation", "step")


@dataclass(frozen=True)
class EnsembleState(State):
    """A :class:`~knotlab.fairing.anneal.State` with the ensemble's extras.

    Attributes
    ----------
    autocorr_time : float
        Integrated autocorrelation time (steps) over the last block, max over knots; may be nan.
    mean_energy : float
        Mean energy of the current walkers.
    walkers : ndarray, shape (n_walkers, ndim)
        Current walker positions (free knots).
    walker_energies : ndarray, shape (n_walkers,)
        Their energies.
    """

    autocorr_time: float = math.nan
    mean_energy: float = math.nan
    walkers: np.ndarray = field(default_factory=lambda: np.empty((0, 0)), repr=False)
    walker_energies: np.ndarray = field(default_factory=lambda: np.empty(0), repr=False)


def make_moves(moves: Any = None) -> list[tuple[Any, float]]:
    """Normalise a move specification to emcee's ``[(move, weight), ...]``.

    Parameters
    ----------
    moves : None, str, emcee move, or sequence
        ``None`` (:data:`DEFAULT_MOVES`), a name from :data:`MOVES` (``"stretch"``, ``"walk"``,
        ``"de"``, ``"desnooker"``, ``"kde"``), an :class:`emcee.moves.Move` instance, or a
        sequence of these or of ``(move, weight)`` pairs, e.g.
        ``[("de", 0.8), ("desnooker", 0.2)]``.

    Returns
    -------
    list of (emcee.moves.Move, float)
        Fresh move objects for names; weights as given (emcee normalises them).
    """
    if moves is None:
        moves = DEFAULT_MOVES
    if isinstance(moves, str | emcee.moves.Move):
        return [(_one_move(moves), 1.0)]
    if not isinstance(moves, Sequence) or len(moves) == 0:
        raise TypeError(
            f"moves must be a move name, an emcee move or a non-empty sequence; got {moves!r}"
        )
    out = []
    for item in moves:
        if isinstance(item, tuple):
            if len(item) != 2:
                raise ValueError(f"moves entries must be (move, weight) pairs; got {item!r}")
            move, weight = item
        else:
            move, weight = item, 1.0
        try:
            weight = float(weight)
        except (TypeError, ValueError):
            raise TypeError(f"move weight must be a number; got {weight!r}") from None
        if not (math.isfinite(weight) and weight > 0):
            raise ValueError(f"move weight must be positive and finite; got {weight!r}")
        out.append((_one_move(move), weight))
    return out


def _one_move(move: Any) -> Any:
    if isinstance(move, emcee.moves.Move):
        return move
    if isinstance(move, str):
        key = move.lower().replace("_", "").replace("-", "")
        if key not in MOVES:
            raise ValueError(f"unknown move {move!r}; choose from {sorted(MOVES)}")
        return MOVES[key]()
    raise TypeError(f"a move must be a name in {sorted(MOVES)} or an emcee move; got {move!r}")


class _LogProb:
    """``-E(x)/(k T)`` on the box, ``-inf`` outside; returns ``(log_prob, energy)`` rows.

    Counts every row it is given and remembers the lowest energy seen.
    """

    def __init__(self, problem: Any, beta: float, vectorize: bool) -> None:
        self.problem = problem
        self.lower = np.asarray(problem.lower, dtype=float)
        self.upper = np.asarray(problem.upper, dtype=float)
        self.beta = beta
        self.vectorize = vectorize
        self.n_evaluations = 0
        self.best_energy = math.inf
        self.best_x = np.asarray(problem.x0, dtype=float).copy()

    def energies(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X, dtype=float)
        inside = np.all((X >= self.lower) & (X <= self.upper), axis=1)
        E = np.full(len(X), np.inf)
        if inside.any():
            Xi = X[inside]
            if self.vectorize:
                E[inside] = self.problem.energy_batch(Xi)
            else:
                E[inside] = [self.problem.energy(x) for x in Xi]
        if np.isnan(E).any():
            i = int(np.flatnonzero(np.isnan(E))[0])
            raise ValueError(f"the energy returned NaN at knots {X[i].tolist()}")
        E[~np.isfinite(E)] = np.inf
        self.n_evaluations += len(X)
        i = int(np.argmin(E))
        if E[i] < self.best_energy:
            self.best_energy = float(E[i])
            self.best_x = X[i].copy()
        return E

    def log_prob(self, E: np.ndarray) -> np.ndarray:
        return np.where(np.isfinite(E), -self.beta * E, -np.inf)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        if self.vectorize:
            E = self.energies(X)
            return np.column_stack([self.log_prob(E), E])
        E = self.energies(np.asarray(X, dtype=float)[None, :])
        return float(self.log_prob(E)[0]), float(E[0])


def integrated_time(chain: np.ndarray, c: float = 5.0) -> float:
    """Integrated autocorrelation time of an ensemble chain, max over parameters.

    Same estimator as :func:`emcee.autocorr.integrated_time` (walker-averaged autocorrelation,
    Sokal's automatic window with ``c``), but silent for short chains.

    Parameters
    ----------
    chain : ndarray, shape (n_steps, n_walkers, ndim)
    c : float
        Window constant.

    Returns
    -------
    float
        ``nan`` if ``n_steps < 10`` or no parameter varies along the chain.
    """
    chain = np.asarray(chain, dtype=float)
    n_steps, _, ndim = chain.shape
    if n_steps < _MIN_AUTOCORR_STEPS:
        return math.nan
    taus = []
    for d in range(ndim):
        x = chain[:, :, d]
        x = x - x.mean(axis=0)
        var = (x**2).mean(axis=0)
        ok = var > 0
        if not ok.any():
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            acfs = [emcee.autocorr.function_1d(x[:, j]) for j in np.flatnonzero(ok)]
        acfs = [a for a in acfs if np.all(np.isfinite(a))]
        if not acfs:
            continue
        f = np.mean(acfs, axis=0)
        tau = 2.0 * np.cumsum(f) - 1.0
        window = emcee.autocorr.auto_window(tau, c)
        taus.append(float(tau[window]))
    return max(taus) if taus else math.nan


def _temperature(schedule: Any, tick: int) -> float | None:
    """Temperature of ``schedule`` at tick ``tick``, or None once the schedule is over."""
    if tick >= schedule.n_iterations:
        return None
    return float(schedule.temperatures(tick, tick + 1)[0])


class EnsembleSampler:
    """Annealing with emcee's ensemble sampler.

    Parameters
    ----------
    n_walkers : int, optional
        Number of walkers, even, ``>= 2 * ndim``. Default: ``max(8, 2 * ndim)`` rounded up to an
        even number (``max(8, 4 * (ndim + 1))`` when a KDE move is used: the KDE of a
        half-ensemble needs more points than dimensions).
    moves : None, str, emcee move or sequence, optional
        See :func:`make_moves`; default :data:`DEFAULT_MOVES` (DE 0.8, DE-snooker 0.2).
    init_scale : float, optional
        Walkers start uniformly in ``x0 + init_scale * (box - x0)``, i.e. in a box around the
        default knots shrunk by this factor, ``0 < init_scale <= 1``.
    stage_steps : int, optional
        Ensemble steps per temperature stage (the temperature is lowered between stages).
    vectorize : bool, optional
        Evaluate each half-ensemble with one call of ``problem.energy_batch`` (compiled);
        ``False`` calls ``problem.energy`` per walker.
    schedule_unit : {"evaluation", "step"}, optional
        What one tick of the cooling schedule is; see the module notes.
    max_evaluations : int, optional
        Stop before exceeding this many energy evaluations.
    yield_seconds : float, optional
        Also yield a state whenever this much work passed since the last one (default 0.2 s).
    """

    def __init__(
        self,
        n_walkers: int | None = None,
        moves: Any = None,
        *,
        init_scale: float = 0.1,
        stage_steps: int = 1,
        vectorize: bool = True,
        schedule_unit: str = "evaluation",
        max_evaluations: int | None = None,
        yield_seconds: float = 0.2,
    ) -> None:
        if n_walkers is not None:
            n_walkers = _checks.positive_integer("n_walkers", n_walkers)
            if n_walkers < 2 or n_walkers % 2:
                raise ValueError(f"n_walkers must be an even number >= 2; got {n_walkers}")
        make_moves(moves)  # validate now, build fresh objects per run
        self.n_walkers = n_walkers
        self.moves = moves
        self.init_scale = _checks.number("init_scale", init_scale, low=0.0, high=1.0,
                                         low_open=True)
        self.stage_steps = _checks.positive_integer("stage_steps", stage_steps)
        self.vectorize = _checks.boolean("vectorize", vectorize)
        self.schedule_unit = _checks.choice("schedule_unit", schedule_unit, _SCHEDULE_UNITS)
        self.max_evaluations = (
            None if max_evaluations is None
            else _checks.positive_integer("max_evaluations", max_evaluations)
        )
        self.yield_seconds = _checks.number("yield_seconds", yield_seconds, low=0.0)

    def __repr__(self) -> str:
        return (
            f"EnsembleSampler(n_walkers={self.n_walkers!r}, moves={self.moves!r}, "
            f"init_scale={self.init_scale!r}, stage_steps={self.stage_steps!r})"
        )

    def walkers_for(self, ndim: int) -> int:
        """Number of walkers used for a problem with ``ndim`` free knots."""
        if self.n_walkers is not None:
            if self.n_walkers < 2 * ndim:
                raise ValueError(
                    f"n_walkers must be >= 2 * ndim = {2 * ndim} for this problem; "
                    f"got {self.n_walkers}"
                )
            return self.n_walkers
        uses_kde = any(isinstance(m, emcee.moves.KDEMove) for m, _ in make_moves(self.moves))
        n = max(8, 4 * (ndim + 1)) if uses_kde else max(8, 2 * ndim)
        return n + n % 2

    def initial_walkers(self, problem: Any, n_walkers: int, rng: np.random.Generator) -> np.ndarray:
        """Walkers uniform in the box around ``x0`` shrunk by ``init_scale``; (n_walkers, ndim).

        Infeasible draws (knots out of order, possible when boxes overlap) are redrawn.
        """
        x0 = np.asarray(problem.x0, dtype=float)
        lo = np.asarray(problem.lower, dtype=float)
        hi = np.asarray(problem.upper, dtype=float)
        X = np.empty((n_walkers, x0.size))
        todo = np.arange(n_walkers)
        for _ in range(_MAX_INIT_ROUNDS):
            u = rng.uniform(-1.0, 1.0, size=(todo.size, x0.size))
            X[todo] = x0 + self.init_scale * np.where(u >= 0, u * (hi - x0), u * (x0 - lo))
            todo = todo[[not problem.in_bounds(X[i]) for i in todo]]
            if todo.size == 0:
                return X
        raise ValueError(
            f"could not draw feasible initial walkers around x0={x0.tolist()} with "
            f"init_scale={self.init_scale}; lower it"
        )

    def states(
        self,
        problem: Any,
        schedule: Any,
        rng: Any = None,
        every: int = 100,
        k: float = 1.0,
    ) -> Iterator[EnsembleState]:
        """Anneal ``problem`` along ``schedule``; yield a state every ``every`` ensemble steps.

        Parameters
        ----------
        problem : FairingProblem
            Needs ``x0``, ``lower``, ``upper``, ``ndim``, ``energy_batch`` (or ``energy`` with
            ``vectorize=False``).
        schedule : GeometricCooling
            Any object with ``n_iterations`` and ``temperatures(start, stop)``; its ticks are
            evaluations or ensemble steps (``schedule_unit``).
        rng : numpy.random.Generator, int or None
        every : int
            Yield every this many ensemble steps (and once at the end).
        k : float
            Boltzmann constant: the target is ``exp(-E / (k T))``.

        Yields
        ------
        EnsembleState

        The arguments are checked here, before the first ``next``.
        """
        rng = np.random.default_rng(rng)
        every = _checks.positive_integer("every", every)
        k = _checks.positive("k", k)
        ndim = int(problem.ndim)
        if ndim < 1:
            raise ValueError(f"problem has no free knots (ndim={ndim})")
        n_walkers = self.walkers_for(ndim)
        if _temperature(schedule, 0) is None:
            raise ValueError(f"schedule has no iterations: {schedule!r}")
        return self._run(problem, schedule, rng, every, k, ndim, n_walkers)

    def _run(self, problem, schedule, rng, every, k, ndim, n_walkers) -> Iterator[EnsembleState]:
        tick_per_step = n_walkers if self.schedule_unit == "evaluation" else 1
        p0 = self.initial_walkers(problem, n_walkers, rng)
        seed = int(rng.integers(2**32, dtype=np.uint64))
        temperature = _temperature(schedule, 0)
        lp = _LogProb(problem, 1.0 / (k * temperature), self.vectorize)
        sampler = emcee.EnsembleSampler(
            n_walkers,
            ndim,
            lp,
            moves=make_moves(self.moves),
            vectorize=self.vectorize,
            blobs_dtype=float,
        )
        sampler.random_state = np.random.RandomState(seed).get_state()

        energies = lp.energies(p0)
        if not np.all(np.isfinite(energies)):
            raise ValueError("the initial walkers have non-finite energies; check the problem box")
        state = emcee.State(p0, log_prob=lp.log_prob(energies), blobs=energies)

        iteration = 0
        resumed = time.perf_counter()
        while True:
            n = min(self.stage_steps, every - iteration % every)
            if self.max_evaluations is not None:
                n = min(n, (self.max_evaluations - lp.n_evaluations) // n_walkers)
            if n <= 0:  # budget exhausted
                if sampler.iteration or iteration == 0:
                    yield self._state(sampler, state, lp, iteration, temperature)
                return
            # a State without random_state leaves emcee's generator where it is (emcee ignores
            # a None state), which saves two get_state/set_state copies per stage
            start = emcee.State(state.coords, log_prob=state.log_prob, blobs=state.blobs)
            state = sampler.run_mcmc(start, n, skip_initial_state_check=True)
            iteration += n
            temperature_next = _temperature(schedule, iteration * tick_per_step)
            if iteration % every == 0 or temperature_next is None:
                yield self._state(sampler, state, lp, iteration, temperature)
                sampler.reset()
                resumed = time.perf_counter()
            elif time.perf_counter() - resumed >= self.yield_seconds:
                yield self._state(sampler, state, lp, iteration, temperature, progress=True)
                resumed = time.perf_counter()
            if temperature_next is None:
                return
            if temperature_next != temperature:
                temperature = temperature_next
                lp.beta = 1.0 / (k * temperature)
                state = emcee.State(
                    state.coords, log_prob=lp.log_prob(state.blobs), blobs=state.blobs
                )

    @staticmethod
    def _state(sampler: Any, state: Any, lp: _LogProb, iteration: int, temperature: float,
               progress: bool = False):
        E = np.asarray(state.blobs, dtype=float).copy()
        coords = np.asarray(state.coords, dtype=float).copy()
        i = int(np.argmin(E))
        steps = sampler.iteration
        if steps:
            acceptance = float(np.sum(sampler.backend.accepted)) / (steps * len(E))
            tau = integrated_time(sampler.get_chain())
        else:
            acceptance, tau = math.nan, math.nan
        return EnsembleState(
            iteration=iteration,
            temperature=temperature,
            energy=float(E[i]),
            best_energy=lp.best_energy,
            acceptance=acceptance,
            free_knots=coords[i].copy(),
            best_free_knots=lp.best_x.copy(),
            n_evaluations=lp.n_evaluations,
            progress=progress,
            autocorr_time=tau,
            mean_energy=float(np.mean(E)),
            walkers=coords,
            walker_energies=E,
        )
