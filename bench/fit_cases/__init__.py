"""The free-knot benchmark set of issue 13: data, settings and best-known residuals.

Each :class:`Case` is one free-knot least-squares problem: a data set (a CSV file in
``data/``, or knotlab's bundled titanium data), a degree, a number of interior knots and
B-spline or NURBS. Its *best known* residual sum of squares is the best that any method found
in the long search of ``bench/find_best_known.py``, run once; the record, with the interior
knots that reach it, the method, the command and the date, is ``best_known/<name>.json``.
The recorded rss is ``kl.fixed_knot_fit`` on the recorded knots (``tests/test_fit_cases.py``
checks that it still is), with knot gaps of at least ``1e-3`` of the domain (``kl.fit``'s
default ``eps``), so the default call can reach it.

Where the data come from is in ``data/README.md``. Use::

    from fit_cases import CASES            # from a script in bench/
    from bench.fit_cases import CASES      # from the tests (repository root on sys.path)
    for case in CASES:
        t, y = case.load()
        rec = case.best_known()            # BestKnown or None
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import knotlab as kl
from knotlab.fitting import _search

__all__ = [
    "CASES",
    "BestKnown",
    "Case",
    "case",
    "doppler",
    "heavisine",
    "humps",
]

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
RECORDS = HERE / "best_known"
#: minimum knot gap (fraction of the domain) of every recorded knot vector: kl.fit's default
EPS = 1e-3


def feasible(t: np.ndarray, knots: np.ndarray) -> bool:
    """Whether interior ``knots`` lie in ``kl.fit``'s default feasible set for parameters
    ``t``: every gap, the ends of ``[t.min(), t.max()]`` included, at least :data:`EPS` of the
    domain, to ``kl.fit``'s own rounding tolerance (the library's check, so a fit's knots,
    whose gaps can be ``EPS`` less a few ulps, count as feasible)."""
    theta = (np.sort(np.asarray(knots, dtype=float)) - t.min()) / np.ptp(t)
    return _search.separated(theta, EPS)


# --------------------------------------------------------------------------------------------
# generated data (the stored CSV files are the data; these recipes made them, bit for bit)
# --------------------------------------------------------------------------------------------
def humps(x: np.ndarray) -> np.ndarray:
    """MATLAB's ``humps``: ``1/((x-0.3)^2+0.01) + 1/((x-0.9)^2+0.04) - 6``, shape of ``x``."""
    return 1.0 / ((x - 0.3) ** 2 + 0.01) + 1.0 / ((x - 0.9) ** 2 + 0.04) - 6.0


def _dj_noisy(f: np.ndarray, seed: int) -> np.ndarray:
    # Donoho & Johnstone (1994): the signal scaled to standard deviation 7, plus N(0, 1) noise
    # (signal-to-noise ratio 7); noise from numpy's default_rng(seed) (PCG64), standard_normal
    f7 = f * (7.0 / np.std(f))
    return f7 + np.random.default_rng(seed).standard_normal(f.shape[0])


def heavisine(n: int = 128, seed: int = 13) -> tuple[np.ndarray, np.ndarray]:
    """Donoho-Johnstone HeaviSine at ``t_i = i/n`` (i = 1..n), SNR 7, noise seed ``seed``.

    ``f(t) = 4 sin(4 pi t) - sign(t - 0.3) - sign(0.72 - t)`` (WaveLab's ``MakeSignal``).

    Returns
    -------
    t, y : ndarray, shape (n,)
    """
    t = np.arange(1, n + 1) / n
    f = 4.0 * np.sin(4.0 * np.pi * t) - np.sign(t - 0.3) - np.sign(0.72 - t)
    return t, _dj_noisy(f, seed)


def doppler(n: int = 256, seed: int = 13) -> tuple[np.ndarray, np.ndarray]:
    """Donoho-Johnstone Doppler at ``t_i = i/n`` (i = 1..n), SNR 7, noise seed ``seed``.

    ``f(t) = sqrt(t (1 - t)) sin(2 pi 1.05 / (t + 0.05))`` (WaveLab's ``MakeSignal``).

    Returns
    -------
    t, y : ndarray, shape (n,)
    """
    t = np.arange(1, n + 1) / n
    f = np.sqrt(t * (1.0 - t)) * np.sin(2.0 * np.pi * 1.05 / (t + 0.05))
    return t, _dj_noisy(f, seed)


def humps65() -> tuple[np.ndarray, np.ndarray]:
    """65 equally spaced samples of :func:`humps` on [0, 1], no noise."""
    x = np.linspace(0.0, 1.0, 65)
    return x, humps(x)


#: CSV file -> the recipe that wrote it (tests compare the two)
GENERATED: dict[str, Callable[[], tuple[np.ndarray, np.ndarray]]] = {
    "humps65.csv": humps65,
    "heavisine128.csv": heavisine,
    "doppler256.csv": doppler,
}


def write_generated() -> None:
    """(Re)write the generated CSV files of :data:`GENERATED` (``repr`` floats: exact)."""
    for name, make in GENERATED.items():
        t, y = make()
        _write_csv(DATA / name, ["t", "y"], np.column_stack([t, y]))


def _write_csv(path: Path, header: list[str], rows: np.ndarray) -> None:
    tmp = path.with_suffix(".tmp")
    with open(tmp, "w", encoding="utf-8") as fh:
        fh.write(",".join(header) + "\n")
        for r in rows:
            fh.write(",".join(repr(float(v)) for v in r) + "\n")
    tmp.replace(path)


def _csv(name: str) -> Callable[[], tuple[np.ndarray, np.ndarray]]:
    def load() -> tuple[np.ndarray, np.ndarray]:
        t, p = kl.data.read_csv(DATA / name)
        return t, (p[:, 0] if p.shape[1] == 1 else p)

    load.__name__ = f"load_{name.removesuffix('.csv')}"
    return load


# --------------------------------------------------------------------------------------------
# the cases
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class BestKnown:
    """The record of ``best_known/<name>.json`` (see ``bench/find_best_known.py``).

    Attributes
    ----------
    rss : float
        ``kl.fixed_knot_fit`` residual sum of squares on :attr:`interior_knots`.
    interior_knots : ndarray, shape (n_knots,)
    method : str
        Which search found it.
    command : str
        The command line of the run that found it.
    date : str
        ISO date and time of that run.
    record : dict
        The whole JSON record: the latest run's default-call and FITPACK figures, and
        ``runs``, every run's command, date, seconds, best rss and per-method figures.
    """

    rss: float
    interior_knots: np.ndarray
    method: str
    command: str
    date: str
    record: dict


@dataclass(frozen=True)
class Case:
    """One free-knot problem of the benchmark set.

    Attributes
    ----------
    name : str
    load : callable
        ``load() -> (t (m,), points (m,) or (m, dim))``.
    degree : int
    n_knots : int
        Number of free interior knots.
    rational : bool
        NURBS (``True``) or B-spline.
    source : str
        Where the data (and the setting) come from.
    """

    name: str
    load: Callable[[], tuple[np.ndarray, np.ndarray]]
    degree: int
    n_knots: int
    rational: bool
    source: str

    @property
    def record_path(self) -> Path:
        return RECORDS / f"{self.name}.json"

    def best_known(self) -> BestKnown | None:
        """The recorded best-known fit, or ``None`` if the search has not run for this case."""
        if not self.record_path.exists():
            return None
        rec = json.loads(self.record_path.read_text(encoding="utf-8"))
        best = rec["best"]
        return BestKnown(float(best["rss"]), np.array(best["interior_knots"], dtype=float),
                         best["method"], best["command"], best["date"], rec)


_TITANIUM = ("de Boor's titanium heat data (pppack titand.f), 49 points, via kl.data.titanium()")

CASES: tuple[Case, ...] = (
    Case("titanium_d3_k5", kl.data.titanium, 3, 5, False,
         _TITANIUM + "; de Boor & Rice (1968), Jupp (1978), Schwetlick & Schuetze (1995): "
         "cubic, 5 free knots"),
    Case("titanium_d4_k11", kl.data.titanium, 4, 11, False,
         _TITANIUM + "; issue 13 (best known 0.001159)"),
    Case("titanium_d4_k13", kl.data.titanium, 4, 13, False,
         _TITANIUM + "; issue 13 (best known 0.000679)"),
    Case("titanium_nurbs_d3_k5", kl.data.titanium, 3, 5, True,
         _TITANIUM + "; issue 13: NURBS, 5 knots (best known <= 0.0011036)"),
    Case("mcycle_d3_k12", _csv("mcycle.csv"), 3, 12, False,
         "motorcycle impact (Silverman 1985; R MASS::mcycle), 133 points, 94 distinct times"),
    Case("humps65_d2_k19", _csv("humps65.csv"), 2, 19, False,
         "MATLAB's humps function, 65 equally spaced points on [0, 1], no noise"),
    Case("heavisine128_d1_k10", _csv("heavisine128.csv"), 1, 10, False,
         "Donoho-Johnstone HeaviSine (1994), 128 points, SNR 7, noise default_rng(13)"),
    Case("doppler256_d3_k20", _csv("doppler256.csv"), 3, 20, False,
         "Donoho-Johnstone Doppler (1994), 256 points, SNR 7, noise default_rng(13)"),
    Case("wform_nurbs_d3_k4", _csv("wform75.csv"), 3, 4, True,
         "the NURBS paper's W-form: 75 planar points, noise amplitude 0.1 "
         "(kl.data.w_form(rng=1))"),
    Case("ethanol_nurbs_d2_k4", _csv("ethanol.csv"), 2, 4, True,
         "ethanol engine NOx against equivalence ratio E (Brinkman 1981; Cleveland 1993; "
         "R lattice::ethanol), 88 points, sorted by E"),
)


def case(name: str) -> Case:
    """The case called ``name``; ``KeyError`` lists the names."""
    for c in CASES:
        if c.name == name:
            return c
    raise KeyError(f"no case {name!r}; cases: {', '.join(c.name for c in CASES)}")
