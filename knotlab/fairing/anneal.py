"""Metropolis simulated annealing over the free knots (sections 4-5 of the fairing paper).

* :class:`State` -- what the generators yield.
* :class:`GeometricCooling` -- the schedule ``T_i = t0 * factor**i`` while ``T_i >= t_min``.
* :func:`auto_temperature` -- ``t0`` for a target initial acceptance of uphill moves.
* :class:`Metropolis` -- the sampler; ``states(problem, schedule, rng, every, k)`` is a generator.

One *iteration* is one temperature step with ``sweeps`` Metropolis steps (1 by default: with slow
cooling that is enough, as the paper says; its "5-10 times the number of knots" is
``sweeps=5 * n``). Only ``k * T`` enters the acceptance ``exp(-dE / (k T))``, so ``k`` and the
temperature scale are interchangeable; ``k`` is kept for the paper's notation.

Reproducibility
---------------
The uniforms for each chunk of ``every`` iterations are drawn from the ``numpy`` Generator in
Python (``rng.random((every * sweeps, n_columns))``) and handed to one compiled call that runs
the chunk; nothing uses numba's global RNG. The same seed gives the same states bit for bit, and
a callable energy runs the same algorithm in a Python loop on the same draws.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from . import _kernels as FK
from .energy import call_user
from .problem import FairingProblem, private_copy

__all__ = ["GeometricCooling", "Metropolis", "State", "auto_temperature"]

MOVES = ("single", "all")


@dataclass(frozen=True)
class State:
    """One snapshot of an annealing run.

    Attributes
    ----------
    iteration : int
        Iterations (temperature steps) done so far.
    temperature : float
        Temperature of the last iteration done.
    energy : float
        Energy of the current knots.
    best_energy : float
        Lowest energy seen so far.
    acceptance : float
        Fraction of proposals accepted since the previous state (NaN if none were made).
    knots : ndarray, shape (n,)
        Current free knots.
    best_knots : ndarray, shape (n,)
        Free knots of ``best_energy``.
    n_evaluations : int
        Energy evaluations so far (including the initial one).
    """

    iteration: int
    temperature: float
    energy: float
    best_energy: float
    acceptance: float
    knots: np.ndarray
    best_knots: np.ndarray
    n_evaluations: int


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a number, got {value!r}")
    return float(value)


class GeometricCooling:
    """Geometric cooling ``T_i = t0 * factor**i``, ``i = 0, 1, ...`` while ``T_i >= t_min``.

    Parameters
    ----------
    t0 : float
        Initial temperature, ``> 0``.
    factor : float, optional
        Cooling factor in ``(0, 1)``, default 0.999 (the paper's).
    t_min : float, optional
        Stop once ``T < t_min``; ``0 < t_min < t0``. Default ``t0 * 1e-4`` (about 9200
        iterations at 0.999, the paper's order of magnitude).

    Attributes
    ----------
    n_iterations : int
        Number of temperature steps.
    """

    def __init__(self, t0: float, factor: float = 0.999, t_min: float | None = None) -> None:
        t0 = _number("t0", t0)
        if not np.isfinite(t0) or t0 <= 0:
            raise ValueError(f"t0 must be finite and > 0, got {t0!r}")
        factor = _number("cooling factor", factor)
        if not 0.0 < factor < 1.0:
            raise ValueError(f"cooling factor must lie in (0, 1), got {factor!r}")
        t_min = t0 * 1e-4 if t_min is None else _number("t_min", t_min)
        if not 0.0 < t_min < t0:
            raise ValueError(f"t_min must satisfy 0 < t_min < t0={t0!r}, got t_min={t_min!r}")
        self.t0, self.factor, self.t_min = t0, factor, t_min
        n = math.floor(math.log(t_min / t0) / math.log(factor)) + 1
        while n > 1 and self._t(n - 1) < t_min:
            n -= 1
        while self._t(n) >= t_min:
            n += 1
        self.n_iterations = n

    def _t(self, i: int) -> float:
        return float(self.t0 * self.factor ** float(i))

    def temperatures(self, start: int, stop: int) -> np.ndarray:
        """Temperatures of iterations ``start <= i < stop`` (clipped to ``n_iterations``)."""
        stop = min(stop, self.n_iterations)
        return self.t0 * np.power(self.factor, np.arange(start, max(start, stop), dtype=float))

    def __repr__(self) -> str:
        return (f"GeometricCooling(t0={self.t0!r}, factor={self.factor!r}, "
                f"t_min={self.t_min!r}, n_iterations={self.n_iterations})")


def _default_step(problem: FairingProblem, step: float | None) -> float:
    return 0.5 * problem.bound if step is None else step


def auto_temperature(problem: FairingProblem, rng: Any = None, target: float = 0.8,
                     k: float = 1.0, *, n_samples: int = 100, move: str = "single",
                     step: float | None = None) -> float:
    """Initial temperature at which uphill moves from ``x0`` are accepted with rate ``target``.

    ``n_samples`` proposals are drawn around ``problem.x0`` with the given ``move``; ``t0``
    solves ``mean(exp(-dE_i / (k t0))) = target`` over the uphill differences ``dE_i > 0``
    (Ben-Ameur's rule; the paper asks for "about 80 %").

    Returns
    -------
    float
        ``t0``; if no proposal goes uphill, ``1.0 / k``.
    """
    rng = np.random.default_rng(rng)
    target = _number("target", target)
    if not 0.0 < target < 1.0:
        raise ValueError(f"target must lie in (0, 1), got {target!r}")
    k = _check_k(k)
    if move not in MOVES:
        raise ValueError(f"unknown move {move!r}; valid moves: {', '.join(MOVES)}")
    step = _default_step(problem, step)
    n = problem.ndim
    x0 = np.array(problem.x0)
    X = np.repeat(x0[None, :], n_samples, axis=0)
    if move == "single":
        idx = rng.integers(0, n, n_samples)
        X[np.arange(n_samples), idx] += step * (2.0 * rng.random(n_samples) - 1.0)
    else:
        X += step * (2.0 * rng.random((n_samples, n)) - 1.0)
    e0 = problem.energy(x0)
    de = problem.energy_batch(X) - e0
    if np.isnan(de).any():
        raise ValueError("the energy returned NaN while choosing t0")
    up = de[np.isfinite(de) & (de > 0)]
    if up.size == 0:
        return 1.0 / k

    def gap(log_t: float) -> float:
        return float(np.mean(np.exp(-up / (k * math.exp(log_t))))) - target

    lo, hi = math.log(up.min() * 1e-6 + 1e-300), math.log(up.max() * 1e6)
    return float(math.exp(brentq(gap, lo, hi, xtol=1e-10)))


def _check_k(k: Any) -> float:
    k = _number("k", k)
    if not np.isfinite(k) or k <= 0:
        raise ValueError(f"k must be finite and > 0, got {k!r}")
    return k


class Metropolis:
    """Metropolis sampling with a cooling schedule: the paper's simulated annealing.

    Parameters
    ----------
    move : {"single", "all"}, optional
        ``"single"`` (default, the paper's): each step perturbs one knot chosen uniformly at
        random; ``"all"``: each step perturbs every knot (of the active block) at once.
    sweeps : int, optional
        Metropolis steps per temperature (default 1).
    step : float, optional
        A perturbation is uniform in ``[-step, step]`` (knot units); default ``bound / 2``.
        Proposals outside the feasible set are rejected without an energy evaluation.
    blocks : None, "uv", int or sequence of index sequences, optional
        Subspace annealing (the paper's future work): only one block of knots moves at a
        time, the blocks taking turns every ``block_iterations`` iterations while the
        temperature follows the schedule. ``"uv"``: u-knots, then v-knots (patches); an int
        ``w``: windows of ``w`` consecutive knots; or explicit index blocks. Default: one
        block with all knots.
    block_iterations : int, optional
        Iterations per turn of a block (default 50).
    compiled : bool, optional
        False runs the reference Python loop on the same draws even for a built-in metric
        (slow; for tests). A callable metric always runs in Python.
    """

    def __init__(self, move: str = "single", sweeps: int = 1, step: float | None = None,
                 blocks: Any = None, block_iterations: int = 50, compiled: bool = True) -> None:
        if move not in MOVES:
            raise ValueError(f"unknown move {move!r}; valid moves: {', '.join(MOVES)}")
        if isinstance(sweeps, bool) or not isinstance(sweeps, int | np.integer) or sweeps < 1:
            raise ValueError(f"sweeps must be an integer >= 1, got {sweeps!r}")
        if step is not None:
            step = _number("step", step)
            if not np.isfinite(step) or step <= 0:
                raise ValueError(f"step must be finite and > 0, got {step!r}")
        if (isinstance(block_iterations, bool) or not isinstance(block_iterations, int | np.integer)
                or block_iterations < 1):
            raise ValueError(f"block_iterations must be an integer >= 1, got {block_iterations!r}")
        self.move = move
        self.sweeps = int(sweeps)
        self.step = step
        self.blocks = blocks
        self.block_iterations = int(block_iterations)
        self.compiled = bool(compiled)

    def __repr__(self) -> str:
        return (f"Metropolis(move={self.move!r}, sweeps={self.sweeps}, step={self.step!r}, "
                f"blocks={self.blocks!r})")

    # ------------------------------------------------------------------------------------
    def _blocks(self, problem: FairingProblem) -> tuple[np.ndarray, np.ndarray]:
        n = problem.ndim
        b = self.blocks
        if b is None:
            groups: Sequence[Sequence[int]] = [range(n)]
        elif isinstance(b, str):
            if b != "uv":
                raise ValueError(f"blocks must be None, 'uv', an int or index blocks, got {b!r}")
            nu = problem.n_free_u
            groups = [range(nu), range(nu, n)] if 0 < nu < n else [range(n)]
        elif isinstance(b, int | np.integer) and not isinstance(b, bool):
            if b < 1:
                raise ValueError(f"blocks (window width) must be >= 1, got {b!r}")
            groups = [range(i, min(i + int(b), n)) for i in range(0, n, int(b))]
        else:
            groups = [list(g) for g in b]
            flat = [int(i) for g in groups for i in g]
            if (not groups or any(len(g) == 0 for g in groups)
                    or any(not 0 <= i < n for i in flat)):
                raise ValueError(
                    f"blocks must be non-empty lists of indices in [0, {n}), got {b!r}")
        members = np.array([int(i) for g in groups for i in g], dtype=np.int64)
        offsets = np.cumsum([0] + [len(g) for g in groups]).astype(np.int64)
        return members, offsets

    def states(self, problem: FairingProblem, schedule: GeometricCooling, rng: Any = None,
               every: int = 100, k: float = 1.0) -> Iterator[State]:
        """Anneal ``problem`` along ``schedule``; yield a :class:`State` every ``every``
        iterations and once at the end.

        Parameters
        ----------
        problem : FairingProblem
        schedule : GeometricCooling
            Any object with ``n_iterations`` and ``temperatures(start, stop)``.
        rng : numpy.random.Generator, int or None
        every : int, optional
            Iterations per yielded state (and per compiled chunk), default 100.
        k : float, optional
            Boltzmann constant; only ``k * T`` matters.

        Raises
        ------
        ValueError
            If the energy is NaN at the start or for a proposal.
        """
        rng = np.random.default_rng(rng)
        if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every!r}")
        k = _check_k(k)
        step = _default_step(problem, self.step)
        members, offsets = self._blocks(problem)
        n = problem.ndim
        x = np.array(problem.x0, dtype=float)
        if not problem.in_bounds(x):
            raise ValueError(
                "the starting knots must be strictly increasing inside the domain, "
                f"got {x.tolist()}"
            )
        e = problem.energy(x)
        if math.isnan(e):
            raise ValueError(f"the energy is NaN at the starting knots {x.tolist()}")
        best_x = x.copy()
        best_e = e
        n_eval = 1
        move_all = self.move == "all"
        ncol = (n + 1) if move_all else 3
        P = private_copy(problem._P)
        total = schedule.n_iterations
        done = 0
        while done < total:
            temps = np.ascontiguousarray(schedule.temperatures(done, done + every), dtype=float)
            draws = rng.random((temps.shape[0] * self.sweeps, ncol))
            if problem.compiled and self.compiled:
                e, best_e, n_acc, n_prop, ne, status = FK.anneal_chunk(
                    P, x, e, best_x, best_e, problem.lower, problem.upper, temps, k, draws,
                    self.sweeps, move_all, step, members, offsets, done, self.block_iterations)
                if status:
                    raise ValueError("the energy returned NaN during annealing")
            else:
                e, best_e, n_acc, n_prop, ne = _python_chunk(
                    problem, P, x, e, best_x, best_e, temps, k, draws, self.sweeps, move_all,
                    step, members, offsets, done, self.block_iterations)
            n_eval += int(ne)
            done += temps.shape[0]
            yield State(
                iteration=done,
                temperature=float(temps[-1]),
                energy=float(e),
                best_energy=float(best_e),
                acceptance=float(n_acc / n_prop) if n_prop else float("nan"),
                knots=x.copy(),
                best_knots=best_x.copy(),
                n_evaluations=n_eval,
            )


def _python_chunk(problem, P, x, e, best_x, best_e, temps, kb, draws, sweeps, move_all, step,
                  members, offsets, it0, block_iterations):
    """The reference implementation of :func:`knotlab.fairing._kernels.anneal_chunk` in Python.

    Same draws, same decisions; the energy is ``problem.metric`` on :meth:`shape_at`.
    """
    n = x.shape[0]
    xn = np.empty(n)
    n_blocks = offsets.shape[0] - 1
    acc_col = draws.shape[1] - 1
    n_acc = n_prop = n_eval = 0
    row = 0
    for it in range(temps.shape[0]):
        kt = kb * temps[it]
        blk = ((it0 + it) // block_iterations) % n_blocks
        for _ in range(sweeps):
            d = draws[row]
            row += 1
            n_prop += 1
            FK.propose.py_func(x, xn, d, move_all, step, members, offsets, blk)
            if not FK.feasible(P, xn, problem.lower, problem.upper):
                continue
            if problem.compiled:
                en = problem.energy(xn)
            else:
                en = call_user(problem.metric, problem.shape_at(xn))
            n_eval += 1
            if math.isnan(en):  # as anneal_chunk (a user metric's NaN raised in call_user)
                raise ValueError("the energy returned NaN during annealing")
            de = en - e
            if de <= 0.0 or d[acc_col] < math.exp(-de / kt):
                x[:] = xn
                e = en
                n_acc += 1
                if en < best_e:
                    best_e = en
                    best_x[:] = xn
    return e, best_e, n_acc, n_prop, n_eval
