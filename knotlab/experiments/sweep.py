"""Parameter sweeps: a grid of ``fair``/``fit`` configurations times seeds -> one tidy table.

A sweep runs every configuration of a grid (the Cartesian product of the given parameter
values) once per seed and returns a :class:`pandas.DataFrame` with one row per run: the
parameters, the ``seed``, the result (``energy``/``initial_energy`` for fairing,
``rss``/``initial_rss`` for fitting), ``iterations``, ``evaluations``, ``seconds``, the final
free ``knots`` (JSON) and ``error`` (empty unless the run failed).

The runs go in-process (``workers=0``), to a local process pool (``workers=N``; ``spawn``
workers, so numba never runs in a forked child), to a Dask distributed cluster
(``scheduler="tcp://host:port"`` or ``client=``), or by default in-process until the remaining
runs look long enough to be worth starting a pool. Every task carries its own seed and is
submitted with ``pure=False``. A run that raises becomes a row with its error (a run whose
worker process died is returned with ``error="worker lost: ..."`` but not written, so a
rerun tries it again). With ``out=``
every row is appended to a CSV file as soon as it finishes (one ``write`` per row, flushed), so
an interrupted sweep keeps what it finished and a rerun skips the configurations already in the
file (the key is the parameters plus the seed). :func:`sweep_iter` is the same sweep as a
generator of rows as they finish (for live views); :func:`sweep` runs it to the end.

Examples
--------
>>> import knotlab as kl
>>> df = kl.sweep({"shape": "wave", "cooling": [0.95, 0.99]}, seeds=2)  # doctest: +SKIP
>>> kl.sweep_pivot(df, "cooling", "seed")  # doctest: +SKIP
"""

from __future__ import annotations

import csv
import inspect
import io
import itertools
import json
import math
import multiprocessing
import numbers
import os
import sys
import time
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import _checks

__all__ = ["RESULT_COLUMNS", "read_results", "run_one", "sweep", "sweep_iter", "sweep_pivot"]

#: Columns of the result part of a row, per task (the parameters and ``seed`` come first).
RESULT_COLUMNS: dict[str, tuple[str, ...]] = {
    "fair": ("energy", "initial_energy", "iterations", "evaluations", "seconds", "knots", "error"),
    "fit": ("rss", "initial_rss", "iterations", "evaluations", "seconds", "knots", "error"),
}

#: Data sets of ``task="fit"`` by name (anything else is a CSV path).
_DATA_SETS = ("titanium", "w_form", "w-form")
_NOT_PERSISTED = "_not_persisted"
_LOST = "worker lost:"
# ``workers=None`` starts a pool once the remaining runs would take longer than this in-process
# (starting spawn workers that import knotlab costs a few seconds)
_POOL_WORTH = 5.0
#: Seconds to reach a Dask scheduler given by address before the sweep fails (Dask's own
#: default is 30 s, too long to learn of a typo in the address).
CONNECT_TIMEOUT = 5.0
# result columns that hold numbers (or nothing) in a results file
_NUMERIC = {"energy", "initial_energy", "rss", "initial_rss", "iterations", "evaluations",
            "seconds"}


# --------------------------------------------------------------------------------------------
# one run
# --------------------------------------------------------------------------------------------


def _fit_data(name: str, options: dict, data_seed: Any):
    from .. import data

    if name == "titanium":
        x, y = data.titanium()
        return np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if name in ("w_form", "w-form"):  # _DATA_SETS
        kw = {k: options.pop(k) for k in ("n", "noise") if k in options}
        return data.w_form(rng=data_seed, **kw)
    return data.read_csv(name)


def _interior(shape) -> np.ndarray:
    """A shape's free knots: a curve's interior knots, a patch's u- then v-interior knots."""
    interior = shape.interior_knots
    if isinstance(interior, tuple):
        return np.concatenate([np.asarray(a, dtype=float) for a in interior])
    return np.asarray(interior, dtype=float)


def _summary(result: Any) -> dict[str, Any]:
    """The row fields of a ``FairingResult``, a ``FitResult`` or a mapping."""
    if isinstance(result, Mapping):
        return dict(result)
    trace = getattr(result, "trace", None) or {}
    out: dict[str, Any] = {}
    if hasattr(result, "rss"):  # FitResult
        out["rss"] = float(result.rss)
        rss = trace.get("rss")
        if rss is not None and len(rss):
            out["initial_rss"] = float(rss[0])
        it = trace.get("iteration")  # one entry per LM iterate, over all starts
        out["iterations"] = len(it) if it is not None else None
        out["evaluations"] = int(result.n_evaluations)
        curve = getattr(result, "curve", None)
        if curve is not None:
            out["knots"] = _interior(curve)
        return out
    out["energy"] = float(result.energy)
    out["initial_energy"] = float(result.initial_energy)
    out["iterations"] = int(result.n_iterations)
    out["evaluations"] = int(result.n_evaluations)
    shape = getattr(result, "shape", None)
    if shape is not None:
        out["knots"] = _interior(shape)
    return out


def _call(task: str | Callable, params: Mapping[str, Any], seed: int) -> Any:
    options = dict(params)
    if callable(task):
        return task(rng=seed, **options)
    if task == "fair":
        from ..fairing.fair import fair
        from ..shapes import named

        _, shape = named(options.pop("shape", "wave"), options.pop("kind", None),
                         rng=options.pop("shape_seed", None))
        return fair(shape, rng=seed, **options)
    if task == "fit":
        from ..fitting.curve import fit

        name = options.pop("data", "titanium")
        params_, points = _fit_data(name, options, options.pop("data_seed", 0))
        return fit(params_, points, rng=seed, **options)
    raise ValueError(f"task must be 'fair', 'fit' or a callable, got {task!r}")


def _checked(summary: dict[str, Any]) -> dict[str, Any]:
    """A task's row fields, refused (``TypeError``, so the run becomes a failed row) if a
    result column holds what a results file could not give back: a number column a
    non-number, ``knots`` anything but numbers."""
    for col in _NUMERIC.intersection(summary):
        v = summary[col]
        if v is not None and not (isinstance(v, numbers.Real) and not isinstance(v, bool)):
            raise TypeError(f"the task returned {col}={v!r}, not a number")
    knots = summary.get("knots")
    if knots is not None:
        try:
            arr = np.asarray(knots, dtype=float)
        except (TypeError, ValueError):
            raise TypeError(f"the task returned knots={knots!r}, not numbers") from None
        if arr.ndim > 2:
            raise TypeError(f"the task returned knots of shape {arr.shape}, not numbers")
    return summary


def _error_text(exc: BaseException) -> str:
    """``"Type: first line of the message"`` (just the type if there is no message)."""
    lines = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {lines[0]}" if lines else type(exc).__name__


def run_one(task: str | Callable, params: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """Run one configuration and return its row; an exception becomes the row's ``error``.

    Parameters
    ----------
    task : {"fair", "fit"} or callable
        ``"fair"``: ``kl.fair(kl.shapes.curve(shape) or surface(shape), rng=seed, **rest)``
        (``kind="curve"|"surface"`` picks between a curve and a patch of the same name, e.g.
        ``"gauss"``; default: a curve if there is one). ``"fit"``: ``kl.fit(t, points,
        rng=seed, **rest)`` on ``data="titanium"`` (default), ``"w_form"`` or a CSV path.
        A callable is called as ``task(rng=seed, **params)`` and returns a result object
        or a mapping of row fields.
    params : mapping
        The configuration (keyword arguments).
    seed : int
        The run's seed, passed as ``rng``.

    Returns
    -------
    dict
        The parameters, ``seed``, the result fields, ``seconds`` and ``error`` ("" on success).
    """
    row: dict[str, Any] = dict(params)
    row["seed"] = seed
    start = time.perf_counter()
    try:
        row.update(_checked(_summary(_call(task, params, seed))))
        row["error"] = ""
    except Exception as exc:  # a failed run is a row, not the end of the sweep
        row["error"] = _error_text(exc)
    row["seconds"] = time.perf_counter() - start
    if isinstance(row.get("knots"), np.ndarray | list | tuple):
        row["knots"] = json.dumps([float(v) for v in np.ravel(row["knots"])])
    return row


# --------------------------------------------------------------------------------------------
# grid, keys and files
# --------------------------------------------------------------------------------------------


def _as_values(name: str, values: Any) -> list[Any]:
    if isinstance(values, str) or not isinstance(values, Iterable):
        values = [values]
    values = [v.item() if isinstance(v, np.generic) else v for v in values]
    if not values:
        raise ValueError(f"grid[{name!r}] is empty")
    for v in values:  # a row of the results file is one line
        if isinstance(v, str) and ("\n" in v or "\r" in v):
            raise ValueError(f"grid[{name!r}] has a value with a line break: {v!r}")
    return values


def _check_data(name: Any) -> None:
    if not isinstance(name, str) or not (name in _DATA_SETS or Path(name).is_file()):
        raise ValueError(f"unknown data {name!r}; valid: {', '.join(_DATA_SETS)} or a CSV path")


def _given(check: Callable, cfg: Mapping[str, Any]) -> dict[str, Any]:
    names = inspect.signature(check).parameters
    return {k: v for k, v in cfg.items() if k in names}


# the settings a sweep adds to the task's own keywords (see _call), and those it takes from it
_OWN = {"fair": ({"shape", "kind", "shape_seed"}, {"shape", "rng"}),
        "fit": ({"data", "data_seed", "n", "noise"}, {"params", "points", "rng"})}


def _check_names(task: str, names: set[str]) -> None:
    """Refuse a setting that no run of ``task`` takes (a misspelling would fail every run)."""
    added, taken = _OWN[task]
    if task == "fair":
        from ..fairing.energy import OPTION_NAMES
        from ..fairing.fair import fair as function

        added, taken = added | set(OPTION_NAMES), taken | {"options"}  # fair's **options
    else:
        from ..fitting.curve import fit as function
    valid = sorted(added | (set(inspect.signature(function).parameters) - taken))
    unknown = sorted(names - set(valid))
    if unknown:
        raise ValueError(f"grid: unknown {task} setting(s) {', '.join(map(repr, unknown))}; "
                         f"valid: {', '.join(valid)}")


def _check_configs(task: Any, configs: list[dict[str, Any]]) -> None:
    """Refuse, before anything runs, what no run could take, through the task's own checks.

    ``"fair"``: the shape (``kl.shapes.curve``/``surface`` of its name and kind), its metric
    (:func:`knotlab.fairing.energy.check_metric`) and
    :func:`knotlab.fairing.fair.check_settings`, the checks :func:`knotlab.fair` makes
    first; ``"fit"``: the data set's name and :func:`knotlab.fitting.curve.check_settings`.
    A callable task checks its own arguments. Each distinct case is checked once.
    """
    if task in ("fair", "fit"):
        _check_names(task, {name for cfg in configs for name in cfg})
    if task == "fair":
        from ..fairing.energy import check_metric
        from ..fairing.fair import check_settings
        from ..shapes import named

        built: dict[str, Any] = {}

        def check(cfg: Mapping[str, Any]) -> None:
            spec = (cfg.get("shape", "wave"), cfg.get("kind"), cfg.get("shape_seed"))
            if repr(spec) not in built:
                built[repr(spec)] = named(spec[0], spec[1], rng=spec[2])[1]
            if "metric" in cfg:
                check_metric(cfg["metric"], built[repr(spec)])
            check_settings(**_given(check_settings, cfg))
    elif task == "fit":
        from ..fitting.curve import check_settings

        def check(cfg: Mapping[str, Any]) -> None:
            _check_data(cfg.get("data", "titanium"))
            check_settings(**_given(check_settings, cfg))
    else:
        return
    seen: set[str] = set()
    for cfg in configs:
        key = repr(sorted(cfg.items(), key=lambda kv: kv[0]))
        if key in seen:
            continue
        seen.add(key)
        try:
            check(cfg)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"grid: {exc} (in the configuration {cfg})") from None


def _grid(grid: Mapping[str, Any]) -> tuple[list[str], list[dict[str, Any]]]:
    if not isinstance(grid, Mapping):
        raise TypeError(f"grid must be a mapping of parameter -> values, got {type(grid).__name__}")
    names = list(grid)
    for name in names:
        if not isinstance(name, str) or not name.isidentifier():
            raise ValueError(f"grid parameter names must be identifiers, got {name!r}")
        if name in ("seed", "rng") or any(name in cols for cols in RESULT_COLUMNS.values()):
            raise ValueError(f"grid parameter {name!r} clashes with a result column; use seeds=")
    axes = [_as_values(n, grid[n]) for n in names]
    return names, [dict(zip(names, combo, strict=True)) for combo in itertools.product(*axes)]


def _seeds(seeds: Any) -> list[int]:
    if isinstance(seeds, numbers.Integral) and not isinstance(seeds, bool):
        if seeds < 1:
            raise ValueError(f"seeds must be >= 1 (a count) or a list of ints, got {seeds!r}")
        return list(range(int(seeds)))
    if isinstance(seeds, str) or not isinstance(seeds, Iterable):
        raise TypeError(f"seeds must be an int count or a list of ints, got {seeds!r}")
    out = list(seeds)
    bad = [s for s in out if not isinstance(s, numbers.Integral) or isinstance(s, bool) or s < 0]
    if bad or not out:
        raise ValueError(f"seeds must be non-negative ints, got {bad[0] if bad else out!r}")
    if len(set(out)) != len(out):
        raise ValueError(f"seeds must be distinct, got {out!r}")
    return [int(s) for s in out]


def _canon(v: Any) -> str:
    """A value's key form, equal for 1, 1.0, "1" and numpy scalars; "" for None/NaN."""
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, str):
        s = v.strip()
        if s in ("True", "False", ""):
            return s
        try:
            v = float(s)
        except ValueError:
            return s
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if math.isnan(f):
        return ""
    return repr(f)


def _key(params: Mapping[str, Any], names: Sequence[str], seed: Any) -> tuple[str, ...]:
    return (*(_canon(params.get(n)) for n in names), _canon(seed))


def _parse(v: Any) -> Any:
    if not isinstance(v, str):
        return v
    if v in ("True", "False"):
        return v == "True"
    for conv in (int, float):
        try:
            return conv(v)
        except ValueError:
            pass
    return v


def _complete_lines(path: Path) -> list[tuple[int, str]]:
    """The lines of ``path`` that end in a newline, as ``(line number, text)``.

    Every row of a results file is one line written by one ``write`` (no field holds a line
    break: grid values with one are refused, results are numbers, errors one line), so a last
    line without its newline is a write cut short (a kill, a full disk): it is not a run, and
    is left out here, before any parsing. The next sweep that appends to the file cuts it off
    first (:func:`_repair_tail`) and runs it again.
    """
    data = path.read_bytes()
    data = data[: data.rfind(b"\n") + 1]
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise ValueError(f"{str(path)!r} line {line}: not UTF-8 text; not a sweep results "
                         "file") from None
    return [(n, line.removesuffix("\r"))
            for n, line in enumerate(text.split("\n")[:-1], start=1)]


def _check_row(path: Path, n: int, header: list[str], fields: list[str]) -> None:
    """Refuse a row a sweep could not have written, naming its line."""
    where = f"{str(path)!r} line {n}"
    if len(fields) != len(header):
        raise ValueError(f"{where}: {len(fields)} fields, the header has {len(header)}; "
                         "not a row this sweep wrote (fix or remove the line)")
    row = dict(zip(header, fields, strict=True))
    seed = row["seed"].strip()
    if not seed.isdigit():
        raise ValueError(f"{where}: seed must be an integer >= 0, got {row['seed']!r} "
                         "(fix or remove the line)")
    for col in _NUMERIC.intersection(header):
        v = row[col].strip()
        if v:
            try:
                float(v)
            except ValueError:
                raise ValueError(f"{where}: {col} must be a number or empty, got "
                                 f"{row[col]!r} (fix or remove the line)") from None
    if row.get("knots", "").strip():
        try:
            knots = json.loads(row["knots"])
        except ValueError:
            knots = None
        if not isinstance(knots, list) or not all(
                isinstance(v, int | float) and not isinstance(v, bool) for v in knots):
            raise ValueError(f"{where}: knots must be a JSON list of numbers, got "
                             f"{row['knots'][:60]!r} (fix or remove the line)")


def _read_table(path: Path) -> tuple[list[str] | None, list[list[str]]]:
    """The header and the rows (strings) of a results file; ``(None, [])`` if it holds no
    complete line. Every complete row is checked (:func:`_check_row`)."""
    lines = _complete_lines(path)
    if not lines:
        return None, []
    reader = csv.reader([lines[0][1]], strict=True)
    header = next(reader, [])
    if "seed" not in header or "error" not in header:
        raise ValueError(f"{str(path)!r} is not a sweep results file (no seed/error columns)")
    rows = []
    for n, text in lines[1:]:
        try:
            fields = next(csv.reader([text], strict=True), [])
        except csv.Error as exc:
            raise ValueError(f"{str(path)!r} line {n}: {exc}; not a row this sweep wrote "
                             "(fix or remove the line)") from None
        _check_row(path, n, header, fields)
        rows.append(fields)
    return header, rows


def read_results(path: str | os.PathLike) -> Any:
    """Read a sweep's CSV file into a DataFrame (one row per configuration and seed).

    Values that look like numbers become numbers (so a ``t0`` column holds ``"auto"`` and
    floats); an empty ``error`` is ``""``. When the file holds several rows for one key (a
    failed run that was retried), the last one is kept. A last line cut short (no newline: a
    killed write) is not a row.

    Parameters
    ----------
    path : str or path-like
        The file a sweep wrote with ``out=``.

    Returns
    -------
    pandas.DataFrame

    Raises
    ------
    OSError
        No such file.
    ValueError
        Not a sweep's file, or a row no sweep could have written (a seed that is not an
        integer, a field count unlike the header's, a result that is not a number, ...):
        the message names the line.
    """
    path = Path(path)
    if not path.is_file():
        raise OSError(f"sweep results {str(path)!r} not found")
    header, rows = _read_table(path)
    if header is None:
        raise ValueError(f"{str(path)!r} holds no complete line; not a sweep results file")
    return _frame(header, rows)


def _frame(header: list[str], rows: list[list[str]]) -> Any:
    import pandas as pd

    df = pd.DataFrame(rows, columns=header, dtype=object)
    for col in df.columns:
        if col in ("error", "knots"):
            continue
        vals = [_parse(v) if v != "" else np.nan for v in df[col]]
        df[col] = pd.Series(vals, index=df.index, dtype=object).infer_objects()
    names = _param_names(df.columns)
    keys = [_key(r, names, r["seed"]) for r in df.to_dict("records")]
    keep = ~pd.Series(keys, index=df.index).duplicated(keep="last")
    return df[keep].reset_index(drop=True)


def _param_names(columns: Iterable[str]) -> list[str]:
    cols = list(columns)
    return cols[: cols.index("seed")] if "seed" in cols else []


def _repair_tail(path: Path) -> None:
    """Cut off a partial last line (a write cut short by a kill) so appends start clean."""
    with open(path, "rb+") as f:
        f.seek(0, os.SEEK_END)
        size = f.tell()
        if size == 0:
            return
        f.seek(size - 1)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        data = f.read()
        f.truncate(data.rfind(b"\n") + 1)


class _Writer:
    """Appends rows to a CSV file, one ``write`` and flush per row.

    The file is touched only when the first row comes: a sweep that fails before any run
    finishes (a scheduler out of reach) leaves no file, and an existing file is repaired
    (:func:`_repair_tail`) just before the first append.
    """

    def __init__(self, path: Path, columns: list[str]):
        self.path, self.columns = path, columns
        self.file: Any = None

    def _open(self) -> None:
        if self.path.exists():
            _repair_tail(self.path)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self.file = open(self.path, "a", newline="", encoding="utf-8")
        if new:
            self._write(self.columns)

    def _write(self, values: Sequence[Any]) -> None:
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerow(values)
        self.file.write(buf.getvalue())
        self.file.flush()
        os.fsync(self.file.fileno())

    def write(self, row: Mapping[str, Any]) -> None:
        if self.file is None:
            self._open()
        self._write(["" if row.get(c) is None else row.get(c) for c in self.columns])

    def close(self) -> None:
        if self.file is not None:
            self.file.close()


# --------------------------------------------------------------------------------------------
# progress
# --------------------------------------------------------------------------------------------


class _Progress:
    def __init__(self, total: int, done: int, enabled: bool):
        self.total, self.done, self.failed, self.bar = total, done, 0, None
        self.enabled = enabled
        if not enabled:
            return
        try:
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total, initial=done, unit="run", desc="sweep", file=sys.stderr)
        except ImportError:
            self._line()

    def _line(self) -> None:
        end = "\n" if self.done >= self.total else "\r"
        sys.stderr.write(f"sweep: {self.done}/{self.total} runs, {self.failed} failed{end}")
        sys.stderr.flush()

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += bool(row.get("error"))
        if not self.enabled:
            return
        if self.bar is not None:
            self.bar.update(1)
            self.bar.set_postfix(failed=self.failed, refresh=False)
        else:
            self._line()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


# --------------------------------------------------------------------------------------------
# runners
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Job:
    params: dict[str, Any]
    seed: int


def _run_local(task, jobs: list[_Job]) -> Iterator[dict[str, Any]]:
    for job in jobs:
        yield run_one(task, job.params, job.seed)


def _run_executor(task, jobs: list[_Job], executor: Executor) -> Iterator[dict[str, Any]]:
    futures = {executor.submit(run_one, task, j.params, j.seed): j for j in jobs}
    try:
        for fut in as_completed(futures):
            yield _result_or_row(fut, futures[fut])
    finally:
        for fut in futures:
            fut.cancel()


def _result_or_row(fut, job: _Job) -> dict[str, Any]:
    try:
        return fut.result()
    except Exception as exc:  # the worker died (BrokenProcessPool, KilledWorker, ...)
        row = dict(job.params)
        row.update(seed=job.seed, error=f"{_LOST} {_error_text(exc)}")
        row[_NOT_PERSISTED] = True  # not the run's fault: a rerun tries it again
        return row


def _run_dask(task, jobs: list[_Job], client) -> Iterator[dict[str, Any]]:
    from distributed import as_completed as dask_as_completed

    stamp = f"{os.getpid()}-{time.time_ns()}"
    futures = {client.submit(run_one, task, j.params, j.seed, pure=False,
                             key=f"knotlab-sweep-{stamp}-{i}"): j for i, j in enumerate(jobs)}
    try:
        for fut in dask_as_completed(list(futures)):
            yield _result_or_row(fut, futures[fut])
    finally:
        client.cancel(list(futures))


def _run_auto(task, jobs: list[_Job], pools: list) -> Iterator[dict[str, Any]]:
    """In-process while the sweep is cheap, then a process pool for the rest.

    The first runs go in this process (the very first pays for imports and compilation);
    once the second run's time projects the remaining runs past :data:`_POOL_WORTH` seconds,
    a pool of ``min(os.cpu_count(), remaining)`` workers takes over.
    """
    n_cpu = os.cpu_count() or 1
    for i, job in enumerate(jobs):
        row = run_one(task, job.params, job.seed)
        yield row
        rest = jobs[i + 1:]
        if i >= 1 and rest and n_cpu > 1 and (row.get("seconds") or 0) * len(rest) > _POOL_WORTH:
            pools.append(_pool(min(n_cpu, len(rest))))
            yield from _run_executor(task, rest, pools[-1])
            return


def _pool(workers: int) -> ProcessPoolExecutor:
    return ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_exit_with_parent)


def _exit_with_parent() -> None:
    """In a pool worker: end this process as soon as the process that started it is gone.

    A SIGKILLed sweep runs no cleanup, and its workers would otherwise live on (and with them
    multiprocessing's resource tracker, which waits for every holder of its pipe). A daemon
    thread waits on the parent's sentinel (``multiprocessing.parent_process()``, readable
    when the parent ends) and calls ``os._exit``.
    """
    import threading
    from multiprocessing.connection import wait

    parent = multiprocessing.parent_process()
    if parent is None:  # not a multiprocessing child (a test calling it directly)
        return

    def watch() -> None:
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, name="knotlab-exit-with-parent", daemon=True).start()


def _connect(scheduler: str) -> Any:
    """A Dask client of ``scheduler``; an ``OSError`` within :data:`CONNECT_TIMEOUT` seconds
    if it cannot be reached."""
    from distributed import Client

    try:
        return Client(scheduler, timeout=CONNECT_TIMEOUT)
    except OSError as exc:
        raise OSError(f"cannot reach the Dask scheduler {scheduler!r} within "
                      f"{CONNECT_TIMEOUT:g} s ({_error_text(exc)})") from None


# --------------------------------------------------------------------------------------------
# the sweep
# --------------------------------------------------------------------------------------------


def sweep(
    grid: Mapping[str, Any],
    *,
    task: str | Callable = "fair",
    seeds: int | Sequence[int] = 1,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    executor: Executor | None = None,
    progress: bool = False,
    retry_failed: bool = False,
) -> Any:
    """Run every configuration of ``grid`` once per seed; return one tidy row per run.

    Parameters
    ----------
    grid : mapping of str -> value or sequence of values
        Keyword arguments of the task; a scalar is one value, a list is an axis of the grid
        (the Cartesian product of all axes is run). For ``task="fair"``: ``shape`` (a name in
        ``kl.shapes.CURVES`` or ``SURFACES``), ``kind`` ("curve"/"surface", for names that are
        both), ``shape_seed``, and any keyword of :func:`knotlab.fair` (``cooling``, ``t0``,
        ``k``, ``t_min``, ``bound``, ``metric``, ``sampler``, ...). For ``task="fit"``:
        ``data`` ("titanium", "w_form" or a CSV path), ``data_seed``, ``n``/``noise`` (W-form)
        and any keyword of :func:`knotlab.fit` (``n_knots``, ``alpha``, ``eps``, ...).
    task : {"fair", "fit"} or callable, default "fair"
        What a run does; a callable ``f(rng=seed, **params)`` returns a result object or a
        mapping of row fields (it must be importable by name to run in worker processes).
    seeds : int or sequence of int, default 1
        A count ``n`` (seeds ``0..n-1``) or the seeds themselves; each run gets its own seed.
    out : str or path-like, optional
        A CSV file. Every row is appended as soon as its run finishes; rows already in the
        file (same parameters and seed) are skipped, so a rerun resumes an interrupted sweep.
    workers : int, optional
        Local worker processes; ``0`` runs in this process. The default starts in this
        process and moves the rest to a pool of ``min(os.cpu_count(), remaining)`` spawn
        workers once the remaining runs would take more than about 5 s here.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``"tcp://host:port"``); runs go there.
    client : distributed.Client, optional
        A connected Dask client to submit to (instead of ``scheduler``).
    executor : concurrent.futures.Executor, optional
        An executor of yours to submit to (kept open).
    progress : bool, default False
        Show a progress bar (tqdm if installed, else one status line) on stderr.
    retry_failed : bool, default False
        Rerun configurations whose row in ``out`` carries an error.

    Returns
    -------
    pandas.DataFrame
        One row per configuration and seed (including those found in ``out``): the grid's
        parameters, ``seed``, then :data:`RESULT_COLUMNS` of the task (``energy``,
        ``initial_energy`` for "fair" and callables, ``rss``, ``initial_rss`` for "fit";
        ``iterations``, ``evaluations``, ``seconds``, ``knots`` as JSON, ``error``).

    Raises
    ------
    ValueError
        A bad grid value (e.g. ``cooling="x"``), bad seeds, an ``out`` file of another sweep,
        or more than one of ``scheduler``/``client``/``executor``/``workers``.
    """
    import pandas as pd

    plan = _plan(grid, task, seeds, out, workers, scheduler, client, executor, retry_failed)
    new = list(_stream(plan, task, workers, scheduler, client, executor, progress))
    names, columns = plan.names, plan.columns
    order = {_key(j.params, names, j.seed): i for i, j in enumerate(plan.jobs)}
    if plan.out is not None:  # the file's values (as a rerun would see them), in grid order
        header, rows = _read_table(plan.out) if plan.out.exists() else (None, [])
        df = _frame(header or columns, rows)
        lost = [r for r in new if str(r.get("error", "")).startswith(_LOST)]
        if lost:
            df = pd.concat([df, pd.DataFrame(lost, columns=columns)], ignore_index=True)
        keys = [_key(r, names, r["seed"]) for r in df.to_dict("records")]
        pos = np.array([order.get(k, -1) for k in keys])
        keep = np.flatnonzero(pos >= 0)
        return df.iloc[keep[np.argsort(pos[keep], kind="stable")]].reset_index(drop=True)
    rows = [*plan.done, *new]
    rows.sort(key=lambda r: order[_key(r, names, r["seed"])])
    return pd.DataFrame(rows, columns=columns)


def sweep_iter(
    grid: Mapping[str, Any],
    *,
    task: str | Callable = "fair",
    seeds: int | Sequence[int] = 1,
    out: str | os.PathLike | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client: Any = None,
    executor: Executor | None = None,
    progress: bool = False,
    retry_failed: bool = False,
) -> Iterator[dict[str, Any]]:
    """The runs of :func:`sweep` as a generator: one row (a dict) per run, as it finishes.

    Same arguments as :func:`sweep`, checked when called. Rows already in ``out`` are not
    yielded (and not run); each new row is written to ``out`` before it is yielded. Stopping
    early (``close()`` or dropping the generator) cancels the runs not started yet. This is
    what a live view (the dashboard's sweep explorer) consumes.

    Yields
    ------
    dict
        The parameters, ``seed`` and :data:`RESULT_COLUMNS` of the task; a run whose worker
        died has ``error`` starting with ``"worker lost:"`` and is not written.
    """
    plan = _plan(grid, task, seeds, out, workers, scheduler, client, executor, retry_failed)
    return _stream(plan, task, workers, scheduler, client, executor, progress)


@dataclass
class _Plan:
    names: list[str]
    columns: list[str]
    jobs: list[_Job]
    pending: list[_Job]
    done: list[dict[str, Any]]  # rows found in ``out`` for this grid
    out: Path | None


def _plan(grid, task, seeds, out, workers, scheduler, client, executor, retry_failed) -> _Plan:
    if not (callable(task) or task in RESULT_COLUMNS):
        raise ValueError(f"task must be 'fair', 'fit' or a callable, got {task!r}")
    names, configs = _grid(grid)
    _check_configs(task, configs)
    seed_list = _seeds(seeds)
    given = [n for n, v in (("scheduler", scheduler), ("client", client),
                            ("executor", executor)) if v is not None]
    if len(given) > 1 or (given and workers is not None):
        raise ValueError(f"give at most one of workers/scheduler/client/executor, got {given}")
    if workers is not None:
        workers = _checks.integer("workers", workers, low=0)
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler):
        raise ValueError(f"scheduler must be an address like 'tcp://host:8786', got {scheduler!r}")

    result_cols = RESULT_COLUMNS["fit" if task == "fit" else "fair"]
    columns = [*names, "seed", *result_cols]
    jobs = [_Job(c, s) for c in configs for s in seed_list]
    wanted = {_key(j.params, names, j.seed) for j in jobs}
    done: dict[tuple[str, ...], dict[str, Any]] = {}
    if out is not None:
        out = _check_out(out)
        header, rows = _read_table(out) if out.exists() else (None, [])
        if header is not None:
            if header != columns:
                raise ValueError(f"out={str(out)!r} holds another sweep (columns "
                                 f"{header}, this sweep: {columns})")
            for r in _frame(header, rows).to_dict("records"):
                if retry_failed and r.get("error"):
                    continue
                done[_key(r, names, r["seed"])] = r
    pending = [j for j in jobs if _key(j.params, names, j.seed) not in done]
    return _Plan(names, columns, jobs, pending, [r for k, r in done.items() if k in wanted], out)


def _check_out(out: Any) -> Path:
    """``out`` as a Path, refused up front if no row could be appended to it (the file itself
    is created only when the first row comes)."""
    out = Path(out)
    if out.is_dir():
        raise OSError(f"out={str(out)!r} is a directory")
    if not out.parent.is_dir():
        raise OSError(f"out={str(out)!r}: directory {str(out.parent)!r} not found")
    if not os.access(out if out.exists() else out.parent, os.W_OK):
        raise OSError(f"out={str(out)!r} is not writable")
    return out


def _stream(plan: _Plan, task, workers, scheduler, client, executor,
            progress) -> Iterator[dict[str, Any]]:
    pending = plan.pending
    # reach the scheduler first: if it fails, nothing was drawn or written
    own_client = _connect(scheduler) if pending and scheduler is not None else None
    writer = _Writer(plan.out, plan.columns) if plan.out is not None else None
    bar = _Progress(len(plan.jobs), len(plan.jobs) - len(pending), progress)
    pools: list[ProcessPoolExecutor] = []
    try:
        if not pending:
            stream: Iterator[dict[str, Any]] = iter(())
        elif client is not None:
            stream = _run_dask(task, pending, client)
        elif own_client is not None:
            stream = _run_dask(task, pending, own_client)
        elif executor is not None:
            stream = _run_executor(task, pending, executor)
        elif workers is None:
            stream = _run_auto(task, pending, pools)
        elif workers == 0:
            stream = _run_local(task, pending)
        else:
            pools.append(_pool(workers))
            stream = _run_executor(task, pending, pools[0])
        try:
            for row in stream:
                if not row.pop(_NOT_PERSISTED, False) and writer is not None:
                    writer.write(row)
                bar.update(row)
                yield row
        finally:
            close = getattr(stream, "close", None)
            if close is not None:
                close()  # cancel what has not started (executor and Dask futures)
    finally:
        bar.close()
        if writer is not None:
            writer.close()
        for pool in pools:
            pool.shutdown(wait=True, cancel_futures=True)
        if own_client is not None:
            own_client.close()


# --------------------------------------------------------------------------------------------
# views of a result table
# --------------------------------------------------------------------------------------------


def _order(values: Iterable[Any]) -> list[Any]:
    """Numbers first in numeric order, then strings alphabetically."""
    def key(v):
        if isinstance(v, numbers.Real) and not isinstance(v, bool):
            return (0, float(v), "")
        return (1, 0.0, str(v))

    return sorted(set(values), key=key)


def sweep_pivot(df: Any, x: str, y: str, value: str = "energy", *, agg: str = "mean",
                **fixed: Any) -> Any:
    """The table of ``value`` over two parameters: rows ``y``, columns ``x``.

    Failed runs are left out; runs that share ``(x, y)`` (the seeds, and any parameter not
    fixed) are combined with ``agg``.

    Parameters
    ----------
    df : pandas.DataFrame
        A sweep's table (from :func:`sweep` or :func:`read_results`).
    x, y : str
        Column names (parameters, or ``"seed"``).
    value : str, default "energy"
        The column to tabulate ("energy", "rss", "seconds", "iterations", ...).
    agg : str, default "mean"
        A pandas aggregation ("mean", "median", "min", "max", "std", "count").
    **fixed
        Other parameters held at one value, e.g. ``k=1.0`` or ``t0="auto"``.

    Returns
    -------
    pandas.DataFrame
        Shape ``(n_y, n_x)``; index the ``y`` values, columns the ``x`` values (numbers in
        order, then strings); NaN where no successful run exists.
    """
    for name in (x, y, value, *fixed):
        if name not in df.columns:
            raise ValueError(f"{name!r} is not a column of the sweep table: {list(df.columns)}")
    if x == y:
        raise ValueError(f"x and y must differ, got x=y={x!r}")
    mask = np.ones(len(df), dtype=bool)
    if "error" in df.columns:
        mask &= ~df["error"].fillna("").astype(str).str.len().gt(0).to_numpy()
    for name, val in fixed.items():
        want = _canon(val)
        mask &= np.array([_canon(v) == want for v in df[name]], dtype=bool)
    sub = df[mask]
    xs, ys = _order(df[x]), _order(df[y])
    table = (sub.assign(**{value: sub[value].astype(float)})
             .groupby([y, x], sort=False)[value].agg(agg).unstack(x))
    return table.reindex(index=ys, columns=xs)
