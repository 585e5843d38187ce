"""Models of the experiment tabs: Metropolis against emcee, and a sweep grid.

Both are :class:`dashboard.runner.Runner` models like the fairing and fit models: the same
worker thread, Stop, Reset and end of session. They import no Panel.
"""

from __future__ import annotations

import copy
import functools
import io
import os
import tempfile
from collections.abc import Callable, Iterator
from typing import Any

import param

from .runner import Runner, Stopped
from .uploads import check_size, shape_labels

__all__ = ["AXES", "CompareModel", "SweepModel", "interruptible"]

#: The values of each axis of the sweep grid.
AXES = {
    "cooling": [0.99, 0.995, 0.998, 0.999],
    "k": [0.25, 0.5, 1.0, 2.0, 4.0],
    "bound": [0.1, 0.2, 0.3, 0.4, 0.5],
}
VALUES = ["energy", "evaluations", "seconds", "iterations"]
COMPARED = ("metropolis", "emcee")


# ------------------------------------------------------------------------------------------
# comparison
# ------------------------------------------------------------------------------------------
@functools.cache
def _interruptible_class(base: type) -> type:
    class Interruptible(base):  # type: ignore[misc, valid-type]
        def states(self, *args: Any, **kwargs: Any) -> Iterator:
            for state in super().states(*args, **kwargs):
                if self._should_stop():
                    raise Stopped
                yield state

    Interruptible.__name__ = Interruptible.__qualname__ = f"Interruptible{base.__name__}"
    return Interruptible


def interruptible(sampler: Any, should_stop: Callable[[], bool]) -> Any:
    """A copy of a knotlab sampler whose ``states()`` raises :class:`Stopped` once
    ``should_stop()`` is true (checked at every state).

    The copy is an instance of a subclass of the sampler's class, so
    :func:`knotlab.experiments.compare.compare_samplers` treats it exactly as the original
    (it special-cases the ensemble sampler by type). This is how a comparison, one blocking
    call, stops within one state of a sampler.
    """
    out = copy.copy(sampler)
    out.__class__ = _interruptible_class(type(sampler))
    out._should_stop = should_stop
    return out


class CompareModel(Runner):
    """Metropolis against emcee on one problem (:func:`compare_samplers`), in the worker.

    One run yields one state, ``(table, seconds)``; Stop ends the comparison within one
    sampler state (it cannot resume: the status becomes "stopped").
    """

    resumable = False

    problem = param.Selector(default="Curve: wave", objects=["Curve: wave"])
    budget = param.Integer(default=4000, bounds=(500, 50_000),
                           doc="Energy evaluations per sampler and seed.")
    n_seeds = param.Integer(default=3, bounds=(1, 10), doc="Seeds per sampler.")

    def __init__(self, **params: Any) -> None:
        labels = shape_labels()
        problem = params.pop("problem", labels[0])
        super().__init__(**params)
        self.param.problem.objects = labels
        self.problem = problem

    def _clear(self) -> None:
        super()._clear()
        self.table: Any = None
        self.traces: Any = None

    def shape(self) -> Any:
        from knotlab import shapes

        kind, name = self.problem.split(": ", 1)
        return (shapes.curve if kind == "Curve" else shapes.surface)(name)

    def _build(self) -> Iterator:
        from knotlab.experiments.compare import SAMPLERS

        stop = self._stop_check()
        samplers = {name: interruptible(SAMPLERS[name](), stop) for name in COMPARED}
        return self._compare(self.shape(), samplers, list(range(int(self.n_seeds))),
                             int(self.budget))

    @staticmethod
    def _compare(shape: Any, samplers: dict, seeds: list, budget: int) -> Iterator:
        from knotlab.experiments.compare import compare_samplers

        yield compare_samplers(shape, samplers, seeds, budget)

    def _on_states(self, states: list) -> None:
        self.table = states[-1]
        self.traces = self.table.attrs.get("traces")

    def parameters(self) -> dict[str, Any]:
        return {"problem": self.problem, "budget": self.budget, "n_seeds": self.n_seeds}

    def csv(self) -> io.StringIO:
        buf = io.StringIO()
        if self.table is not None:
            self.table.to_csv(buf, index=False)
        buf.seek(0)
        return buf


# ------------------------------------------------------------------------------------------
# sweep
# ------------------------------------------------------------------------------------------
class SweepModel(Runner):
    """A grid of two fairing parameters times seeds: :func:`sweep_iter` in this process.

    Every state is one row (one fairing run); the table grows as they come, so the heat map
    fills in. Stop pauses between two rows. Or a results CSV of ``knotlab sweep --out``.
    """

    keep_states = True  # the rows

    problem = param.Selector(default="Curve: wave", objects=["Curve: wave"])
    x = param.Selector(default="cooling", objects=list(AXES))
    y = param.Selector(default="bound", objects=list(AXES))
    seeds = param.Integer(default=2, bounds=(1, 5))
    value = param.Selector(default="energy", objects=VALUES)
    uploaded_name = param.String(default="", doc="File name of an uploaded results CSV.")

    # the axes and the value choose what is drawn; a new grid starts at the next Run
    _display_params = (*Runner._display_params, "x", "y", "value", "uploaded_name")

    def __init__(self, **params: Any) -> None:
        labels = [lb for lb in shape_labels() if lb.startswith("Curve")]
        problem = params.pop("problem", labels[0])
        self.uploaded: Any = None
        super().__init__(**params)
        self.param.problem.objects = labels
        self.problem = problem
        self.axes = {k: list(v) for k, v in AXES.items()}  # the values of each grid axis
        self.param.watch(self._axes_changed, ["x", "y"])

    def _clear(self) -> None:
        super()._clear()
        self.rows: Any = None

    @property
    def table(self) -> Any:
        """The run's rows so far, else the uploaded results (None if neither)."""
        return self.rows if self.rows is not None else self.uploaded

    def grid(self) -> dict[str, Any]:
        if self.x == self.y:
            raise ValueError(f"choose two different parameters, got {self.x} twice")
        return {"shape": self.problem.split(": ", 1)[1], self.x: self.axes[self.x],
                self.y: self.axes[self.y]}

    @property
    def n_runs(self) -> int:
        """Runs in the grid of the current settings (cells times seeds)."""
        return len(self.axes[self.x]) * len(self.axes[self.y]) * int(self.seeds)

    def _build(self) -> Iterator:
        from knotlab.experiments.sweep import sweep_iter

        return sweep_iter(self.grid(), task="fair", seeds=int(self.seeds), workers=0)

    def _on_states(self, states: list) -> None:
        import pandas as pd

        self.rows = pd.DataFrame(self.states)

    def state_label(self) -> str:
        return f"runs {self.n_states}"

    def _axes_changed(self, *events: Any) -> None:
        self._stale = True  # the next Run sweeps the new grid; what is shown stays

    def load_csv(self, data: bytes, filename: str) -> None:
        """A sweep's results CSV (``knotlab sweep --out``); raises ValueError."""
        from knotlab.experiments.sweep import read_results

        check_size(data, filename)
        fd, path = tempfile.mkstemp(suffix=".csv")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            df = read_results(path)
        except ValueError as exc:
            raise ValueError(f"{filename}: {str(exc).replace(path, filename)}") from exc
        finally:
            os.unlink(path)
        axes = [c for c in AXES if c in df.columns and df[c].nunique() > 1]
        if len(axes) < 2:
            raise ValueError(f"{filename}: needs two varied parameters among {list(AXES)}")
        self.reset()
        self.uploaded = df
        self.uploaded_name = filename
        self.x, self.y = axes[0], axes[1]

    def pivot(self) -> Any:
        from knotlab.experiments.sweep import sweep_pivot

        table = self.table
        if table is None or len(table) == 0:
            return None
        return sweep_pivot(table, self.x, self.y, self.value)



