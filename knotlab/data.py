"""Data sets and CSV input for the fit: de Boor's titanium data, the paper's W-form, Franke's
test surface, CSV files."""

from __future__ import annotations

import csv
import math
from importlib import resources
from os import PathLike
from typing import Any

import numpy as np

from . import _checks

__all__ = ["franke", "franke_function", "read_csv", "titanium", "w_form"]


def titanium() -> tuple[np.ndarray, np.ndarray]:
    """De Boor's titanium heat data (49 points, bundled copy of ``titanium.csv``).

    Returns
    -------
    x : ndarray, shape (49,)
        Temperatures 595, 605, ..., 1075.
    y : ndarray, shape (49,)
        The measured property (0.644 at x = 695, de Boor's value).
    """
    src = resources.files("knotlab").joinpath("datasets/titanium.csv")
    with resources.as_file(src) as path:
        t, p = read_csv(path)
    return t, p[:, 0]


def w_form(n: int = 75, noise: float = 0.1, rng: Any = None) -> tuple[np.ndarray, np.ndarray]:
    """Samples of a planar W-shaped curve with uniform noise (the paper's first test).

    The curve is ``(x, y) = (4u - 2, cos(pi (4u - 2)))`` for ``u`` in ``[0, 1]``: three
    maxima and two minima, a "W". Every coordinate gets independent uniform noise in
    ``[-noise, noise]`` (noise *amplitude*, as in the paper).

    Parameters
    ----------
    n : int
        Number of samples, ``>= 2``; parameters ``u = linspace(0, 1, n)``.
    noise : float
        Noise amplitude, finite and ``>= 0``.
    rng : numpy.random.Generator, int or None

    Returns
    -------
    t : ndarray, shape (n,)
    points : ndarray, shape (n, 2)

    Raises
    ------
    TypeError
        ``n`` not an integer, ``noise`` not a number.
    ValueError
        ``n < 2``, ``noise`` negative or not finite.
    """
    n = _checks.integer("n", n, low=2)
    noise = _checks.number("noise", noise, low=0.0)
    gen = np.random.default_rng(rng)
    t = np.linspace(0.0, 1.0, int(n))
    x = 4.0 * t - 2.0
    pts = np.column_stack([x, np.cos(np.pi * x)])
    pts = pts + gen.uniform(-noise, noise, size=pts.shape)
    return t, pts


def franke_function(x: Any, y: Any) -> np.ndarray:
    """Franke's (1979) test function on the unit square: two Gaussian peaks, a ridge and a
    dip (the standard test of scattered-data surface fitting)."""
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    return (0.75 * np.exp(-((9 * x - 2) ** 2 + (9 * y - 2) ** 2) / 4)
            + 0.75 * np.exp(-((9 * x + 1) ** 2) / 49 - (9 * y + 1) / 10)
            + 0.5 * np.exp(-((9 * x - 7) ** 2 + (9 * y - 3) ** 2) / 4)
            - 0.2 * np.exp(-((9 * x - 4) ** 2) - (9 * y - 7) ** 2))


def franke(n: int = 33, *, grid: bool = True, noise: float = 0.01, rng: Any = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Samples of :func:`franke_function` with Gaussian noise, on a grid or scattered.

    Parameters
    ----------
    n : int
        Grid points per axis (``grid=True``) or number of scattered points, ``>= 2``.
    grid : bool
        An ``n x n`` grid on ``[0, 1]^2``, or ``n`` points uniform in the square.
    noise : float
        Standard deviation of the noise, ``>= 0``.
    rng : numpy.random.Generator, int or None

    Returns
    -------
    u, v : ndarray
        Grid: the axes ``(n,)``; scattered: the points' parameters ``(n,)``.
    z : ndarray
        Grid: ``(n, n)`` (``z[i, j]`` at ``(u[i], v[j])``); scattered: ``(n,)``.
    """
    n = _checks.integer("n", n, low=2)
    grid = _checks.boolean("grid", grid)
    noise = _checks.number("noise", noise, low=0.0)
    gen = np.random.default_rng(rng)
    if grid:
        u = v = np.linspace(0.0, 1.0, n)
        z = franke_function(*np.meshgrid(u, v, indexing="ij"))
    else:
        u, v = gen.uniform(0.0, 1.0, n), gen.uniform(0.0, 1.0, n)
        z = franke_function(u, v)
    return u, v, z + gen.normal(0.0, noise, z.shape)


def surface_rows(u: np.ndarray, v: np.ndarray, z: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Rows of surface data in :func:`knotlab.fit_surface`'s layout.

    Parameters
    ----------
    u, v : ndarray, shape (m,)
        The rows' parameters.
    z : ndarray, shape (m, dim)
        The rows' values.

    Returns
    -------
    u, v, z, grid
        A grid ``(axis u (mu,), axis v (mv,), z (mu, mv[, dim]), True)`` if the rows hold every
        pair of their distinct u and v values exactly once (in any order), else the rows as
        scattered points ``(u, v, z (m[, dim]), False)``; ``z`` drops its last axis if ``dim`` is 1.
    """
    du, dv = np.unique(u), np.unique(v)
    if du.size * dv.size == u.size and du.size >= 2 and dv.size >= 2:
        i, j = np.searchsorted(du, u), np.searchsorted(dv, v)
        if np.unique(i * dv.size + j).size == u.size:
            grid = np.empty((du.size, dv.size, z.shape[1]))
            grid[i, j] = z
            return du, dv, grid[..., 0] if z.shape[1] == 1 else grid, True
    return u, v, z[:, 0] if z.shape[1] == 1 else z, False


def read_csv(path: str | PathLike) -> tuple[np.ndarray, np.ndarray]:
    """Data from a CSV file: a header row, then rows ``t, x1[, x2, ...]``.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    t : ndarray, shape (m,)
        The first column.
    points : ndarray, shape (m, dim)
        The other columns (``dim >= 1``).

    Raises
    ------
    OSError
        If the file cannot be read (missing, a directory, ...).
    ValueError
        Empty file, no data rows, fewer than two columns, a row with a different number of
        fields, or a field that is not a finite number; the message names the row (line of the
        file) and the column.
    """
    with open(path, newline="", encoding="utf-8") as fh:
        try:
            rows = list(csv.reader(fh))
        except (csv.Error, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not a readable CSV file: {exc}") from None
    rows_n = [(i + 1, r) for i, r in enumerate(rows) if any(f.strip() for f in r)]
    if not rows_n:
        raise ValueError(f"{path}: empty file; expected a header row and data rows")
    (hline, header), body = rows_n[0], rows_n[1:]
    names = [h.strip() for h in header]
    if len(names) < 2:
        raise ValueError(
            f"{path}: line {hline}: the header must name at least 2 columns (t and one "
            f"coordinate), got {len(names)}"
        )
    if not body:
        raise ValueError(f"{path}: no data rows after the header (line {hline})")
    out = np.empty((len(body), len(names)))
    for k, (line, row) in enumerate(body):
        if len(row) != len(names):
            raise ValueError(
                f"{path}: line {line}: expected {len(names)} fields like the header, got "
                f"{len(row)}"
            )
        for j, field in enumerate(row):
            try:
                v = float(field)
            except ValueError:
                raise ValueError(
                    f"{path}: line {line}, column {j + 1} ({names[j]!r}): not a number: "
                    f"{field.strip()!r}"
                ) from None
            if not math.isfinite(v):
                raise ValueError(
                    f"{path}: line {line}, column {j + 1} ({names[j]!r}): not finite: "
                    f"{field.strip()!r}"
                )
            out[k, j] = v
    return out[:, 0].copy(), out[:, 1:].copy()
