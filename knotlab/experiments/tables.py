"""The fairing paper's Tables 1 and 2, recomputed: the one implementation behind
``knotlab fair --table`` and the report's Tables 1 and 2.

Each row is exactly ``kl.fair(shape, rng=seed, **settings)``:

* ``shape`` is ``kl.shapes.curve(name)`` (Table 1: :data:`knotlab.shapes.CURVES`) or
  ``kl.shapes.surface(name)`` (Table 2: :data:`knotlab.shapes.SURFACES`), the fixed shapes;
* ``seed`` is the same for every row, :data:`SEED` (0) unless given;
* ``settings`` are :data:`SETTINGS` (none: :func:`knotlab.fair`'s defaults, i.e. the curvature
  integral, Metropolis, cooling 0.999 from ``t0="auto"`` down to ``t0 * 1e-4``: 9206
  iterations) updated by the caller's.

So ``knotlab fair --table`` prints for wave the energy of ``knotlab fair --shape wave`` and of
``kl.fair(kl.shapes.curve("wave"), rng=0)``, bit for bit. "Iterations" is the length of the
schedule, not the iteration at which the best was found. The seconds are timed after a warm-up
run (no compilation or cache loading in them).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["KINDS", "PAPER", "SEED", "SETTINGS", "TableRow", "fairing_table",
           "fairing_tables", "format_table"]

#: The row seed of both tables (``rng=SEED`` for every shape).
SEED = 0

#: The tables' settings beyond ``rng``: none, i.e. :func:`knotlab.fair`'s defaults.
SETTINGS: dict[str, Any] = {}

#: The tables: kind -> (number, title).
KINDS: dict[str, tuple[int, str]] = {
    "curve": (1, "curvature integral of curves (degrees)"),
    "surface": (2, "curvature integral of patches (degrees)"),
}

#: The fairing paper's Tables 1 and 2: kind -> name -> (original, improved, iteration steps).
PAPER: dict[str, dict[str, tuple[float, float, int]]] = {
    "curve": {"wave": (408.83, 352.42, 12000), "helix": (841.33, 833.90, 10000),
              "gauss": (280.46, 267.50, 11000), "circle": (344.26, 333.96, 13000)},
    "surface": {"gauss": (7109.1, 6867.1, 6000), "rugby": (9480.9, 9205.0, 7000),
                "terrain": (13564.3, 12799.9, 5200), "cloth": (5464.0, 5433.7, 3200)},
}


@dataclass(frozen=True)
class TableRow:
    """One row of Table 1 or 2: ``result = kl.fair(shape, rng=seed, **settings)``.

    Attributes
    ----------
    kind : {"curve", "surface"}
    name : str
        The shape's name in :mod:`knotlab.shapes`.
    shape : NurbsCurve or NurbsSurface
        The shape before fairing.
    seed : int
    settings : dict
        The keyword arguments of :func:`knotlab.fair` besides ``rng``.
    result : FairingResult
    """

    kind: str
    name: str
    shape: Any = field(repr=False)
    seed: int
    settings: dict[str, Any]
    result: Any = field(repr=False)

    @property
    def change(self) -> float:
        """``100 * (energy / initial_energy - 1)``, percent (negative: fairer)."""
        r = self.result
        return 100.0 * (r.energy / r.initial_energy - 1.0) if r.initial_energy else math.nan

    @property
    def paper(self) -> tuple[float, float, int | None]:
        """The paper's (original, improved, iteration steps); NaNs where it has no row."""
        return PAPER[self.kind].get(self.name, (math.nan, math.nan, None))

    def as_dict(self) -> dict[str, Any]:
        """The row in the CLI's JSON vocabulary (``initial_energy``, ``energy``,
        ``iterations``, ``evaluations``, ``knots`` = the best free knots, ``seconds``)."""
        r = self.result
        return {"kind": self.kind, "name": self.name, "seed": self.seed,
                "initial_energy": float(r.initial_energy), "energy": float(r.energy),
                "iterations": int(r.n_iterations), "evaluations": int(r.n_evaluations),
                "knots": [float(v) for v in np.ravel(r.free_knots)],
                "seconds": float(r.seconds)}


def _names(kind: str, names: Sequence[str] | None) -> tuple[str, ...]:
    from .. import shapes
    from .._checks import choice

    choice("kind", kind, tuple(KINDS))
    known = shapes.CURVES if kind == "curve" else shapes.SURFACES
    if names is None:
        return known
    if isinstance(names, str):
        names = (names,)
    for n in names:
        choice(f"a {kind} name", n, known)
    return tuple(names)


def _warm_up(kind: str) -> None:
    """One short run that loads (or compiles) the kernels, so that the rows' seconds time the
    runs only; its result is not used."""
    from .. import shapes
    from ..fairing.fair import fair

    warm = shapes.curve("gauss") if kind == "curve" else shapes.surface("question-mark")
    fair(warm, cooling=0.5, rng=0)


def fairing_table(kind: str, *, seed: int = SEED, settings: Mapping[str, Any] | None = None,
                  names: Sequence[str] | None = None) -> list[TableRow]:
    """Table 1 (``kind="curve"``) or Table 2 (``"surface"``): every shape faired.

    Parameters
    ----------
    kind : {"curve", "surface"}
    seed : int, optional
        ``rng`` of every row (default :data:`SEED`).
    settings : mapping, optional
        Keyword arguments of :func:`knotlab.fair` (``cooling``, ``t0``, ...) over
        :data:`SETTINGS`; the report's quick preset passes a faster ``cooling``.
    names : sequence of str, optional
        A subset of the shapes (default all, in :mod:`knotlab.shapes` order).

    Returns
    -------
    list of TableRow
        One per shape; ``row.result`` is ``kl.fair(row.shape, rng=seed, **row.settings)``.

    Raises
    ------
    TypeError, ValueError
        A bad ``kind``, name, seed or setting (the checks of :func:`knotlab.fair`).
    """
    from .. import shapes
    from .._checks import integer
    from ..fairing.fair import fair

    seed = integer("seed", seed, low=0)
    chosen = _names(kind, names)
    if settings is not None and not isinstance(settings, Mapping):
        raise TypeError(f"settings must be a mapping of fair() keywords, got {settings!r}")
    opts = {**SETTINGS, **(settings or {})}
    if "rng" in opts:
        raise ValueError("settings must not hold rng; the table's seed is seed=")
    _warm_up(kind)
    make = shapes.curve if kind == "curve" else shapes.surface
    rows = []
    for name in chosen:
        shape = make(name)
        rows.append(TableRow(kind, name, shape, seed, dict(opts),
                             fair(shape, rng=seed, **opts)))
    return rows


def fairing_tables(*, seed: int = SEED, settings: Mapping[str, Any] | None = None,
                   surface_settings: Mapping[str, Any] | None = None) -> list[TableRow]:
    """Tables 1 and 2 (curves, then patches).

    ``settings`` apply to both tables, ``surface_settings`` (if given) replace them for the
    patches. See :func:`fairing_table`.
    """
    patch = settings if surface_settings is None else surface_settings
    return [*fairing_table("curve", seed=seed, settings=settings),
            *fairing_table("surface", seed=seed, settings=patch)]


def format_table(rows: Sequence[TableRow]) -> str:
    """Rows of :func:`fairing_table` as plain-text tables (one per kind present).

    Columns: name, original and improved energy (2 decimals, as the report prints them), the
    change in percent, iterations and seconds.
    """
    lines = []
    for kind, (number, title) in KINDS.items():
        sel = [r for r in rows if r.kind == kind]
        if not sel:
            continue
        lines.append(f"Table {number}: {title}, seed {sel[0].seed}")
        lines.append(f"{'Name':<14}{'Original':>10}{'Improved':>10}{'Change':>8}"
                     f"{'Iterations':>12}{'Seconds':>9}")
        for r in sel:
            res = r.result
            lines.append(f"{r.name:<14}{res.initial_energy:>10.2f}{res.energy:>10.2f}"
                         f"{r.change:>7.1f}%{res.n_iterations:>12d}{res.seconds:>9.2f}")
        lines.append("")
    return "\n".join(lines)
