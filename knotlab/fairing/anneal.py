"""Metropolis simulated annealing over the free knots (sections 4-5 of the fairing paper).

* :class:`State` -- what the samplers yield.
* :class:`GeometricCooling` -- the schedule ``T_i = t0 * factor**i`` while ``T_i >= t_min``.
* :func:`auto_temperature` -- ``t0`` for a target initial acceptance of uphill moves.
* :class:`Metropolis` -- the sampler; ``states(problem, schedule, rng, every, k)`` is a generator.

One *iteration* is one temperature step with ``sweeps`` Metropolis steps (1 by default: with slow
cooling that is enough, as the paper says; its "5-10 times the number of knots" is
``sweeps=5 * n``; ``sweeps="auto"`` is ``ceil(n / AUTO_SWEEP_KNOTS)``, one step per 16 free
knots, so each knot is moved about as often as on the paper's shapes). Only ``k * T`` enters
the acceptance ``exp(-dE / (k T))``, so ``k`` and the
temperature scale are interchangeable; ``k`` is kept for the paper's notation.

Cost
----
A single-knot move is evaluated incrementally: only the part of the curve or patch that the
knot's ``2 * degree`` spans cover is recomputed (:mod:`knotlab.fairing._metric`), so an iteration
costs about the same on a 7-point and on a 400-point curve. The running energy is
resynchronised with the stored contributions every :data:`RESYNC` proposals.

Reproducibility and responsiveness
----------------------------------
The uniforms for each compiled call are drawn from the ``numpy`` Generator in Python
(``rng.random((n * sweeps, n_columns))`` for ``n`` iterations) and handed to the compiled
chunk; nothing uses numba's global RNG. The Generator gives the same numbers whether a block of
rows is drawn at once or in pieces, and a chunk carries its whole state, so a run does not depend
on how it is cut into calls: calls are sized by time (about :data:`CHUNK_SECONDS` each), and a
state is yielded every ``every`` iterations **and** whenever ``yield_seconds`` (default 0.2 s) of
work passed since the last one (those extra states have ``progress=True``), whatever the size
of the shape. The same seed gives the same states at every ``every`` iterations and the same
result, bit for bit, on a fast or a loaded machine. A callable energy runs the same algorithm in
a Python loop on the same draws.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _checks
from ._kernels import Chunk, anneal_all, anneal_single, full_energy
from .energy import call_user
from .problem import FairingProblem

__all__ = ["MAX_ITERATIONS", "GeometricCooling", "Metropolis", "State", "auto_temperature"]

MOVES = ("single", "all")
#: Default maximum length of a cooling schedule (iterations); see :class:`GeometricCooling`.
MAX_ITERATIONS = 10_000_000
#: Proposals between two resynchronisations of the running energy (counted over the run).
RESYNC = 1024
#: Target wall time of one compiled call (the calls are sized by time, the result is not).
CHUNK_SECONDS = 0.05
#: ``sweeps="auto"``: one Metropolis step per this many free knots and temperature.
AUTO_SWEEP_KNOTS = 16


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
        Fraction of proposals accepted since the previous regular state (every ``every``
        iterations); NaN if none were made.
    free_knots : ndarray, shape (n,)
        Current free knots.
    best_free_knots : ndarray, shape (n,)
        Free knots of ``best_energy``.
    n_evaluations : int
        Energy evaluations so far (including the initial one).
    progress : bool
        True for an extra state yielded because ``yield_seconds`` of work passed (its
        iteration is not a multiple of ``every``); such states are not trace points.
    """

    iteration: int
    temperature: float
    energy: float
    best_energy: float
    acceptance: float
    free_knots: np.ndarray
    best_free_knots: np.ndarray
    n_evaluations: int
    progress: bool = False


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
    max_iterations : int, optional
        Refuse a schedule longer than this (default :data:`MAX_ITERATIONS`, ten million), so
        that a cooling factor such as ``0.9999999999999999`` (8e16 iterations) is an error
        rather than a run that never ends.

    Attributes
    ----------
    n_iterations : int
        Number of temperature steps.
    """

    def __init__(self, t0: float, factor: float = 0.999, t_min: float | None = None,
                 max_iterations: int = MAX_ITERATIONS) -> None:
        t0 = _checks.positive("t0", t0)
        factor = _checks.unit_interval("cooling factor", factor)
        max_iterations = _checks.positive_integer("max_iterations", max_iterations)
        span = f"from t0={t0:g} to t_min={t_min:g}" if t_min is not None else ""
        if t_min is None:
            t_min = t0 * 1e-4
            span = "from t0 to its default t_min = t0 * 1e-4"
            if t_min == 0.0:
                raise ValueError(f"t0={t0!r} is too small: the default t_min = t0 * 1e-4 "
                                 "underflows to 0; pass a larger t0")
        else:
            t_min = _checks.number("t_min", t_min)
        if not 0.0 < t_min < t0:
            raise ValueError(f"t_min must satisfy 0 < t_min < t0={t0!r}, got t_min={t_min!r}")
        planned = (math.log(t_min) - math.log(t0)) / math.log(factor) + 1.0
        if math.floor(planned) > max_iterations:  # the length is at most floor(planned)
            raise ValueError(
                f"the schedule {span} at cooling {factor!r} has "
                f"{planned:.3g} iterations, more than max_iterations={max_iterations} (the "
                f"default is {MAX_ITERATIONS}); cool faster, raise t_min or max_iterations"
            )
        self.t0, self.factor, self.t_min = t0, factor, t_min
        self.max_iterations = max_iterations
        n = max(1, math.floor(planned))
        while n > 1 and self._t(n - 1) < t_min:
            n -= 1
        while self._t(n) >= t_min:
            n += 1
        self.n_iterations = n

    def _t(self, i: int) -> float:
        return float(self._at(np.array([float(i)]))[0])

    def _at(self, i: np.ndarray) -> np.ndarray:
        """``t0 * factor**i``; where ``factor**i`` would underflow (``t_min / t0`` below about
        1e-300), ``exp(log t0 + i log factor)`` instead."""
        out = self.t0 * np.power(self.factor, i)
        log_f = math.log(self.factor)
        deep = i * log_f < -700.0
        if deep.any():
            out[deep] = np.exp(math.log(self.t0) + i[deep] * log_f)
        return out

    def temperatures(self, start: int, stop: int) -> np.ndarray:
        """Temperatures of iterations ``start <= i < stop`` (clipped to ``n_iterations``)."""
        stop = min(stop, self.n_iterations)
        return self._at(np.arange(start, max(start, stop), dtype=float))

    def __repr__(self) -> str:
        return (f"GeometricCooling(t0={self.t0!r}, factor={self.factor!r}, "
                f"t_min={self.t_min!r}, n_iterations={self.n_iterations})")


def _steps(problem: FairingProblem, step: float | None) -> np.ndarray:
    """Per free knot the half-width of a move: ``step`` (default ``bound / 2``) times the mean
    of its neighbouring spans (``problem.spans``, 1 on unit-spaced knots)."""
    s = 0.5 * problem.bound if step is None else step
    return np.ascontiguousarray(s * np.asarray(problem.spans, dtype=float))


def _start(problem: FairingProblem) -> tuple[Any, float]:
    """The private record with its caches filled (None for Python energies) and the energy of
    ``x0``; a ``ValueError`` if that energy is not finite."""
    if problem.compiled:
        M = problem.record()
        e = float(full_energy(M))
    else:
        M = None
        e = problem.energy(problem.x0)
    if not math.isfinite(e):
        raise ValueError(f"the energy at the starting knots {problem.x0.tolist()} is {e}; it "
                         "must be finite there (inf marks rejected knots)")
    return M, e


def _single_deltas(problem: FairingProblem, M: Any, e0: float, idx: np.ndarray,
                   vs: np.ndarray) -> np.ndarray:
    """Energy changes of the single-knot moves ``x0[idx[r]] -> vs[r]`` (``inf`` where
    infeasible), by full evaluations of the record ``M`` of ``x0`` (no kernel beyond
    :func:`full_energy` is compiled for them)."""
    x0 = problem.x0
    vector, index = problem.knot_slot(M)
    out = np.empty(idx.shape[0])
    for r, (j, v) in enumerate(zip(idx.tolist(), vs.tolist(), strict=True)):
        x = x0.copy()
        x[j] = v
        if not problem.in_bounds(x):
            out[r] = math.inf
            continue
        vector(j)[index(j)] = v
        out[r] = float(full_energy(M)) - e0
        vector(j)[index(j)] = x0[j]
    return out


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

    Raises
    ------
    ValueError
        If the energy at ``x0`` is not finite, or NaN for a proposal.
    """
    rng = np.random.default_rng(rng)
    target = _checks.unit_interval("target", target)
    k = _checks.positive("k", k)
    move = _checks.choice("move", move, MOVES)
    n_samples = _checks.positive_integer("n_samples", n_samples)
    steps = _steps(problem, step)
    n = problem.ndim
    x0 = np.array(problem.x0)
    M, e0 = _start(problem)
    if move == "single":
        idx = rng.integers(0, n, n_samples)
        vs = x0[idx] + steps[idx] * (2.0 * rng.random(n_samples) - 1.0)
        if M is not None:  # full evaluations on one record, one knot moved and put back
            de = _single_deltas(problem, M, e0, idx, vs)
        else:
            X = np.repeat(x0[None, :], n_samples, axis=0)
            X[np.arange(n_samples), idx] = vs
            de = problem.energy_batch(X) - e0
    else:
        X = x0 + steps * (2.0 * rng.random((n_samples, n)) - 1.0)
        de = problem.energy_batch(X) - e0
    if np.isnan(de).any():
        raise ValueError("the energy returned NaN while choosing t0")
    up = de[np.isfinite(de) & (de > 0)]
    if up.size == 0:
        return 1.0 / k

    def gap(log_t: float) -> float:
        return float(np.mean(np.exp(-up / (k * math.exp(log_t))))) - target

    # the mean acceptance rises with t: bisection in log t (no scipy.optimize import, 0.4 s)
    lo, hi = math.log(up.min() * 1e-6 + 1e-300), math.log(up.max() * 1e6)
    while hi - lo > 1e-12 * max(1.0, abs(lo), abs(hi)):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        lo, hi = (mid, hi) if gap(mid) < 0.0 else (lo, mid)
    return float(math.exp(0.5 * (lo + hi)))


class Metropolis:
    """Metropolis sampling with a cooling schedule: the paper's simulated annealing.

    Parameters
    ----------
    move : {"single", "all"}, optional
        ``"single"`` (default, the paper's): each step perturbs one knot chosen uniformly at
        random (evaluated incrementally); ``"all"``: each step perturbs every knot (of the
        active block) at once (a full evaluation).
    sweeps : int or "auto", optional
        Metropolis steps per temperature (default 1, the paper's); ``"auto"``:
        ``ceil(n_free_knots / 16)`` (1 for the paper's shapes; 6 for 100 free knots, where it
        reaches the result of a 10x longer one-step schedule in about half its time,
        ``bench/bench_fair.py``).
    step : float, optional
        A perturbation of knot ``i`` is uniform in ``[-step * s_i, step * s_i]`` with ``s_i``
        the mean of its two neighbouring knot spans (``FairingProblem.spans``, 1 on unit-spaced
        knots, where ``step`` is in knot units as in the paper); default ``bound / 2``.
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
    yield_seconds : float, optional
        Besides every ``every`` iterations, yield a state whenever this much work passed since
        the previous one (default 0.2 s), so a consumer can stop a run on any shape quickly;
        0 yields after every compiled call. The results do not depend on it.
    """

    def __init__(self, move: str = "single", sweeps: int = 1, step: float | None = None,
                 blocks: Any = None, block_iterations: int = 50, compiled: bool = True,
                 yield_seconds: float = 0.2) -> None:
        self.move = _checks.choice("move", move, MOVES)
        self.sweeps = sweeps if isinstance(sweeps, str) and sweeps == "auto" else \
            _checks.positive_integer("sweeps", sweeps)
        self.step = None if step is None else _checks.positive("step", step)
        self.blocks = blocks
        self.block_iterations = _checks.positive_integer("block_iterations", block_iterations)
        self.compiled = _checks.boolean("compiled", compiled)
        self.yield_seconds = _checks.number("yield_seconds", yield_seconds, low=0.0)

    def __repr__(self) -> str:
        return (f"Metropolis(move={self.move!r}, sweeps={self.sweeps!r}, step={self.step!r}, "
                f"blocks={self.blocks!r})")

    def sweeps_for(self, problem: FairingProblem) -> int:
        """Metropolis steps per temperature on ``problem`` (``"auto"`` resolved)."""
        if self.sweeps == "auto":
            return max(1, math.ceil(problem.ndim / AUTO_SWEEP_KNOTS))
        return self.sweeps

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
            w = _checks.positive_integer("blocks (window width)", b)
            groups = [range(i, min(i + w, n)) for i in range(0, n, w)]
        else:
            groups = [list(g) for g in b]
            flat = [i for g in groups for i in g]
            if any(not isinstance(i, int | np.integer) or isinstance(i, bool) for i in flat):
                raise TypeError(f"blocks must hold integer indices, got {b!r}")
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
        iterations, once at the end, and whenever ``yield_seconds`` of work passed.

        The arguments are checked here, before the first ``next``.

        Parameters
        ----------
        problem : FairingProblem
        schedule : GeometricCooling
            Any object with ``n_iterations`` and ``temperatures(start, stop)``.
        rng : numpy.random.Generator, int or None
        every : int, optional
            Iterations per regular state (a trace point), default 100.
        k : float, optional
            Boltzmann constant; only ``k * T`` matters.

        Raises
        ------
        ValueError
            If the energy is not finite at the start, or NaN for a proposal (at ``next``).
        """
        rng = np.random.default_rng(rng)
        every = _checks.positive_integer("every", every)
        k = _checks.positive("k", k)
        blocks = self._blocks(problem)
        x = np.array(problem.x0, dtype=float)
        if not problem.in_bounds(x):
            raise ValueError(
                "the starting knots must be strictly increasing inside the domain, "
                f"got {x.tolist()}"
            )
        M, e = _start(problem)
        return self._run(problem, schedule, rng, every, k, blocks, M, x, e)

    def _run(self, problem, schedule, rng, every, k, blocks, M, x, e) -> Iterator[State]:
        members, offsets = blocks
        steps = _steps(problem, self.step)
        sweeps = self.sweeps_for(problem)
        best_x = x.copy()
        best_e = e
        n_eval = 1
        move_all = self.move == "all"
        ncol = (problem.ndim + 1) if move_all else 3
        compiled = M is not None and self.compiled
        args = problem.kernel_args()
        total = schedule.n_iterations
        target = min(CHUNK_SECONDS, self.yield_seconds / 4)
        chunk = 1
        done = 0
        n_acc = n_prop = 0
        resumed = time.perf_counter()
        log_j, log_v = np.empty(problem.ndim, dtype=np.int64), np.empty(problem.ndim)
        while done < total:
            stop = min(total, (done // every + 1) * every)
            n = min(chunk, stop - done)
            temps = np.ascontiguousarray(schedule.temperatures(done, done + n), dtype=float)
            n = temps.shape[0]
            draws = rng.random((n * sweeps, ncol))
            t = time.perf_counter()
            if compiled and move_all:
                r = anneal_all(M, x, e, best_x, best_e, *args, temps, k, draws, sweeps,
                               steps, members, offsets, done, self.block_iterations)
            elif compiled:
                r = anneal_single(M, x, e, best_x, best_e, *args, temps, k, draws, sweeps,
                                  steps, members, offsets, done, self.block_iterations, RESYNC,
                                  log_j, log_v)
            else:
                r = _python_chunk(problem, x, e, best_x, best_e, temps, k, draws, sweeps,
                                  move_all, steps, members, offsets, done,
                                  self.block_iterations)
            elapsed = time.perf_counter() - t
            if r.status:
                raise ValueError("the energy returned NaN during annealing")
            e, best_e = float(r.energy), float(r.best_energy)
            n_acc += int(r.n_accepted)
            n_prop += int(r.n_proposed)
            n_eval += int(r.n_evaluations)
            done += n
            rate = elapsed / n
            chunk = max(1, min(2 * chunk, int(target / rate) if rate > 0 else 2 * chunk))
            regular = done == stop
            if regular or time.perf_counter() - resumed >= self.yield_seconds:
                yield State(
                    iteration=done,
                    temperature=float(temps[-1]),
                    energy=e,
                    best_energy=best_e,
                    acceptance=n_acc / n_prop if n_prop else math.nan,
                    free_knots=x.copy(),
                    best_free_knots=best_x.copy(),
                    n_evaluations=n_eval,
                    progress=not regular,
                )
                if regular:
                    n_acc = n_prop = 0
                resumed = time.perf_counter()


def _python_chunk(problem, x, e, best_x, best_e, temps, kb, draws, sweeps, move_all, steps,
                  members, offsets, it0, block_iterations):
    """The reference implementation of the compiled chunks in Python, on the same draws.

    The energy is a full evaluation (``problem.energy``, or the user's metric on
    :meth:`~knotlab.fairing.problem.FairingProblem.shape_at`).
    """
    n_blocks = offsets.shape[0] - 1
    acc_col = draws.shape[1] - 1
    n_acc = n_prop = n_eval = 0
    row = 0
    for it in range(temps.shape[0]):
        kt = kb * temps[it]
        blk = ((it0 + it) // block_iterations) % n_blocks
        lo, hi = offsets[blk], offsets[blk + 1]
        for _ in range(sweeps):
            d = draws[row]
            row += 1
            n_prop += 1
            xn = x.copy()
            if move_all:
                for q in range(lo, hi):
                    j = members[q]
                    xn[j] = x[j] + steps[j] * (2.0 * d[j] - 1.0)
            else:
                j = members[lo + min(int(d[0] * (hi - lo)), hi - lo - 1)]
                xn[j] = x[j] + steps[j] * (2.0 * d[1] - 1.0)
            if not problem.in_bounds(xn):
                continue
            if problem.compiled:
                en = problem.energy(xn)
            else:
                en = call_user(problem.metric, problem.shape_at(xn))
            n_eval += 1
            if math.isnan(en):
                return Chunk(e, best_e, n_acc, n_prop, n_eval, 1)
            de = en - e
            if de <= 0.0 or d[acc_col] < math.exp(-de / kt):
                x[:] = xn
                e = en
                n_acc += 1
                if en < best_e:
                    best_e = en
                    best_x[:] = xn
    return Chunk(e, best_e, n_acc, n_prop, n_eval, 0)
