"""Model objects of the dashboard: parameters in, knotlab generators out.

Each model is a :class:`param.Parameterized` that turns its parameters into a call of the
knotlab API (``fair_states``, ``fit_states``, ``compare_samplers``) and keeps what the views
draw. No numerics live here: every number comes from knotlab. The models import no Panel,
so the tests drive them without a browser or a server.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from typing import Any

import numpy as np
import param

import knotlab as kl
from knotlab.data import surface_rows

from .experiments import CompareModel
from .runner import Runner
from .uploads import (
    is_cad_upload,
    parse_cad_upload,
    parse_shape_upload,
    read_csv_upload,
    shape_labels,
)

__all__ = [
    "COOLING_BOUNDS",
    "FairingModel",
    "FitModel",
    "SurfaceFitModel",
    "report_state",
]

COOLING_BOUNDS = (0.9, 0.99999)

METRIC_LABELS = {
    "curvature": "Curvature integral",
    "length": "Length",
    "approx_length": "Approximate length",
    "approx_curvature": "Approximate curvature",
    "elastic": "Elastic energy",
}
OWN_SHAPE = "Own shape (upload)"


def vector_text(values: Any, fmt: str, edge: int = 12) -> str:
    """``[v0, v1, ...]`` for the readout; a long vector shows its ends and how many there are
    (a 20 000-point upload would otherwise send 190 kB of text at every update)."""
    v = [fmt.format(x) for x in np.asarray(values, dtype=float).ravel()]
    if len(v) > 2 * edge + 1:
        v = [*v[:edge], f"… ({len(v) - 2 * edge} more) …", *v[-edge:]]
    return "[" + ", ".join(v) + "]"


# ------------------------------------------------------------------------------------------
# fairing
# ------------------------------------------------------------------------------------------
class FairingModel(Runner):
    """Fairing by knot-vector optimisation (the first paper), streamed state by state."""

    TRACE_KEYS = ("iteration", "temperature", "energy", "best_energy", "acceptance",
                  "n_evaluations")
    _display_params = (*Runner._display_params, "t0_used", "own_shape_file")

    problem = param.Selector(default="Curve: wave", objects=["Curve: wave"],
                             doc="The paper's curves and patches, or your own.")
    metric = param.Selector(default="curvature", objects=list(METRIC_LABELS),
                            doc="The energy the knots minimise.")
    sampler = param.Selector(default="metropolis", objects=["metropolis", "emcee"],
                             doc="Metropolis annealing or the emcee ensemble.")
    cooling = param.Number(default=0.999, bounds=COOLING_BOUNDS,
                           doc="Geometric cooling factor: T <- rate * T each iteration.")
    t0_auto = param.Boolean(default=True, doc="Pick T0 for 80 % initial acceptance.")
    t0 = param.Number(default=100.0, bounds=(1e-6, None), doc="Initial temperature (manual).")
    t0_used = param.Number(default=None, allow_None=True, doc="The T0 of the current run.")
    k = param.Number(default=1.0, bounds=(1e-3, 1e3), doc="Boltzmann constant k.")
    t_min_ratio = param.Number(default=1e-4, bounds=(1e-9, 0.5),
                               doc="Final temperature as a fraction of T0 (Tmin = ratio * T0).")
    bound = param.Number(default=0.5, bounds=(0.05, 0.5),
                         doc="How far a knot may move from its default position.")
    sweeps = param.Integer(default=1, bounds=(1, 20), doc="Proposal sweeps per iteration.")
    move = param.Selector(default="single", objects=["single", "all"],
                          doc="Move one knot per proposal, or all at once.")
    seed = param.Integer(default=0, bounds=(0, None), doc="Random seed (same seed, same run).")
    every = param.Integer(default=20, bounds=(1, None),
                          doc="Iterations per streamed state (small: quick Stop, smooth plots).")
    own_shape_file = param.Parameter(default=None, doc="The file name of the uploaded shape.")
    own_object = param.Selector(default=None, objects=[], allow_None=True, check_on_set=False,
                                doc="The curve or surface of an uploaded CAD file to fair "
                                    "(a label of cad_choices).")
    delay = param.Number(default=0.01, bounds=(0.0, 1.0),
                         doc="Seconds between two streamed states (animation pace).")

    def __init__(self, **params: Any) -> None:
        labels = shape_labels()
        problem = params.pop("problem", labels[0])
        super().__init__(**params)
        self.param.problem.objects = [*labels, OWN_SHAPE]
        self.problem = problem
        self._own_shape: Any = None
        self._cad: Any = None  # the uploaded .3dm / geomdl JSON (a knotlab.io.CadModel)
        self._cad_choices: dict[str, int] = {}
        self._shape: Any = None
        self._fproblem: Any = None
        self._initial_energy: float | None = None
        self._preview_t0: float | None = None
        self._download_problem: str | None = None

    # -- the problem ----------------------------------------------------------------------
    def load_own_shape(self, data: bytes, filename: str) -> None:
        """Validate an uploaded shape and select it; raises ValueError with a message.

        A ``.3dm`` or geomdl JSON is read whole (:func:`~dashboard.uploads.parse_cad_upload`):
        its curves and surfaces become the pick list :attr:`own_object` (the first one
        picked); a CSV or the dashboard's own shape JSON is the shape itself.
        """
        if is_cad_upload(data, filename):
            cad, choices = parse_cad_upload(data, filename)
            shape = None
        else:
            shape = parse_shape_upload(data, filename)
            cad, choices = None, {}
        with param.parameterized.discard_events(self):  # one reset below, not one per change
            self._own_shape, self._cad, self._cad_choices = shape, cad, choices
            self.param.own_object.objects = list(choices)
            self.own_object = next(iter(choices), None)
            self.own_shape_file = filename
        if self.problem == OWN_SHAPE:
            self.reset()
        else:
            self.problem = OWN_SHAPE

    @property
    def cad_objects(self) -> dict[str, int]:
        """The pick list of the uploaded CAD file: ``{label: object index}`` (empty: none)."""
        return dict(self._cad_choices)

    @property
    def cad_summary(self) -> str:
        """What the uploaded CAD file holds, as text ("" for no CAD file)."""
        if self._cad is None:
            return ""
        kinds = [o.kind for o in self._cad.objects]
        return (f"{self.own_shape_file}: {len(kinds)} object(s), {kinds.count('curve')} "
                f"curve(s), {kinds.count('surface')} surface(s), {len(self._cad_choices)} "
                f"to fair; the others are kept in the download")

    @property
    def is_patch(self) -> bool:
        return isinstance(self.shape, kl.NurbsSurface)

    @property
    def shape(self) -> kl.NurbsCurve | kl.NurbsSurface:
        """The original (unfaired) shape of the selected problem."""
        if self._shape is None:
            from knotlab import shapes

            if self.problem == OWN_SHAPE:
                self._shape = self._picked_shape()
            else:
                kind, name = self.problem.split(": ", 1)
                make = shapes.curve if kind == "Curve" else shapes.surface
                self._shape = make(name)
        return self._shape

    def _picked_shape(self) -> kl.NurbsCurve | kl.NurbsSurface:
        if self._cad is not None:
            if self.own_object not in self._cad_choices:
                raise ValueError(f"{self.own_shape_file}: pick a curve or surface of the file")
            return self._cad.objects[self._cad_choices[self.own_object]].shape
        if self._own_shape is None:
            raise ValueError("upload a .3dm, .json or .csv shape first")
        return self._own_shape

    @property
    def shape_name(self) -> str:
        """How titles name the selected shape: the library name, or an upload's object name
        (else its file name)."""
        if self.problem != OWN_SHAPE:
            return self.problem.split(": ", 1)[-1]
        name = self.shape.meta.get("name") if self._cad is not None else ""
        return str(name or self.own_shape_file or "own shape")

    # -- the download -----------------------------------------------------------------------
    @property
    def download_name(self) -> str:
        """The file name of :meth:`faired_file`: ``<file or shape>-faired.3dm``."""
        if self.problem == OWN_SHAPE and self.own_shape_file:
            stem = os.path.splitext(os.path.basename(str(self.own_shape_file)))[0]
        else:
            stem = self.problem.split(": ", 1)[-1]
        return f"{stem or 'shape'}-faired.3dm"

    def faired_file(self) -> bytes:
        """A ``.3dm`` holding :attr:`best_shape` (the fairest state so far, or the original).

        From an uploaded ``.3dm``: the uploaded file with the picked object replaced
        (:meth:`knotlab.io.CadModel.to_bytes`: every other object, and the object's name,
        layer and attributes, kept). Otherwise a new file holding the shape alone, named after
        it (a scalar function as its graph ``(t, f(t))``).

        Raises
        ------
        ValueError
            The shape cannot go into a .3dm (:attr:`download_problem` says so beforehand).
        """
        return self._file_of(self.best_shape)

    def _file_of(self, shape: kl.NurbsCurve | kl.NurbsSurface) -> bytes:
        from knotlab import io as kio

        if self._cad is not None and self.problem == OWN_SHAPE and self._cad.format == "3dm":
            return self._cad.to_bytes({self._cad_choices[self.own_object]: shape})
        if not shape.meta.get("name"):
            shape = shape.with_meta(name=self.download_name[: -len("-faired.3dm")])
        if isinstance(shape, kl.NurbsCurve) and shape.dim == 1:
            shape = kio.graph_curve(shape)
        return kio.dumps([shape], "3dm")

    @property
    def download_problem(self) -> str:
        """Why :meth:`faired_file` cannot write the selected shape ("" when it can; fairing
        changes only knots, so the original shape tells; cached until the problem changes)."""
        if self._download_problem is None:
            try:
                self._file_of(self.shape)
                self._download_problem = ""
            except (ValueError, TypeError, ImportError) as exc:
                self._download_problem = str(exc)
        return self._download_problem

    @property
    def fairing_problem(self) -> Any:
        if self._fproblem is None:
            from knotlab.fairing.problem import FairingProblem

            self._fproblem = FairingProblem(self.shape, metric=self.metric, bound=self.bound)
        return self._fproblem

    @property
    def initial_energy(self) -> float:
        if self._initial_energy is None:
            self._initial_energy = float(self.fairing_problem.energy(self.fairing_problem.x0))
        return self._initial_energy

    def shape_at(self, knots: np.ndarray) -> kl.NurbsCurve | kl.NurbsSurface:
        """The shape with the free knots ``knots`` (from a state)."""
        return self.fairing_problem.shape_at(np.asarray(knots))

    @property
    def current_shape(self) -> Any:
        return self.shape if self.latest is None else self.shape_at(self.latest.free_knots)

    @property
    def best_shape(self) -> Any:
        return self.shape if self.latest is None else self.shape_at(self.latest.best_free_knots)

    def _on_reset(self) -> None:
        self._shape = None
        self._download_problem = None
        self._fproblem = None
        self._initial_energy = None
        self._preview_t0 = None
        self.t0_used = None

    # -- the run --------------------------------------------------------------------------
    def auto_t0(self, rng: Any = None) -> float:
        """The T0 that ``t0="auto"`` picks (80 % acceptance of uphill moves from the start).

        With ``rng=None`` a fresh Generator from :attr:`seed` is used, so the value shown
        before Run is the one the run uses.
        """
        from knotlab.fairing.anneal import auto_temperature

        rng = np.random.default_rng(self.seed) if rng is None else rng
        return float(auto_temperature(self.fairing_problem, rng, 0.8, float(self.k),
                                      move=self.move))

    @property
    def preview_t0(self) -> float:
        """T0 the next run will use (auto or manual); cached until the problem changes."""
        if not self.t0_auto:
            return float(self.t0)
        if self._preview_t0 is None:
            self._preview_t0 = self.auto_t0()
        return self._preview_t0

    def _build(self) -> Iterator:
        from knotlab.fairing.fair import fair_states

        # Resolving t0="auto" here, on the same Generator and with the same arguments as
        # fair_states would, gives the very run of kl.fair(shape, t0="auto", rng=seed) while
        # the page can show the T0 it uses (and set Tmin relative to it).
        rng = np.random.default_rng(int(self.seed))
        t0 = self.auto_t0(rng) if self.t0_auto else float(self.t0)
        self.t0_used = t0
        return fair_states(
            self.shape, metric=self.metric, sampler=self.sampler,
            cooling=float(self.cooling), t0=t0, k=float(self.k),
            t_min=t0 * float(self.t_min_ratio), bound=float(self.bound), rng=rng,
            every=int(self.every), **self._metropolis_settings(),
        )

    def _metropolis_settings(self) -> dict[str, Any]:
        """``move`` and ``sweeps`` go to Metropolis only (the view disables them for emcee)."""
        if self.sampler != "metropolis":
            return {}
        return {"move": self.move, "sweeps": int(self.sweeps)}

    def _record(self, state: Any) -> dict[str, float]:
        return {k: float(getattr(state, k)) for k in self.TRACE_KEYS}

    # -- what the views print -------------------------------------------------------------
    @property
    def metric_label(self) -> str:
        return METRIC_LABELS.get(self.metric, self.metric)

    def knot_vector_text(self, shape: Any) -> str:
        def fmt(t: np.ndarray) -> str:
            return vector_text(t, "{:.2f}")

        if isinstance(shape, kl.NurbsSurface):
            return f"u: {fmt(shape.knots_u)}  v: {fmt(shape.knots_v)}"
        return fmt(shape.knots)

    def readout(self) -> dict[str, str]:
        """The paper's line: knot vector, the energy now, the original energy (strings)."""
        s = self.latest
        energy = self.initial_energy if s is None else float(s.energy)
        best = self.initial_energy if s is None else float(s.best_energy)
        return {
            "knots": self.knot_vector_text(self.current_shape),
            "energy": f"{energy:.2f}",
            "best": f"{best:.2f}",
            "original": f"{self.initial_energy:.2f}",
            "iteration": "0" if s is None else f"{s.iteration:d}",
            "temperature": "–" if s is None else f"{s.temperature:.4g}",
            "acceptance": ("–" if s is None or not np.isfinite(s.acceptance)
                           else f"{100 * s.acceptance:.0f} %"),
            "evaluations": "0" if s is None else f"{s.n_evaluations:d}",
        }

    def state_label(self) -> str:
        return "" if self.latest is None else f"iteration {self.latest.iteration:d}"

    def parameters(self) -> dict[str, Any]:
        return {p: getattr(self, p) for p in (
            "problem", "metric", "sampler", "cooling", "t0_auto", "t0", "t0_used", "k",
            "t_min_ratio", "bound", "sweeps", "move", "seed")}


# ------------------------------------------------------------------------------------------
# free-knot fit
# ------------------------------------------------------------------------------------------
class FitSettings(Runner):
    """What the curve and the surface fit models share: the model and the search settings,
    and the name of an uploaded data file."""

    _display_params = (*Runner._display_params, "upload_name")

    degree = param.Integer(default=3, bounds=(1, 5), doc="Polynomial degree (in u and v).")
    rational = param.Boolean(default=True, doc="NURBS (True) or B-spline (False).")
    alpha = param.Number(default=1e9, bounds=(1e-4, 1e12), doc="Order penalty α.")
    eps = param.Number(default=1e-3, bounds=(1e-6, 0.1),
                       doc="Minimum knot gap ε (fraction of the domain, in each direction).")
    seed = param.Integer(default=0, bounds=(0, None), doc="Random seed (data and starts).")
    upload_name = param.String(default="", doc="Name of the uploaded CSV file.")

    def _clear(self) -> None:
        super()._clear()
        self.chosen: Any = None  # the state the run's result is built from so far

    def _observe(self, run: Any, state: Any) -> Any:
        return run.chosen()

    def _observed(self, state: Any, chosen: Any) -> None:
        self.chosen = chosen

    def _record(self, state: Any) -> dict[str, float]:
        return {k: float(getattr(state, k)) for k in self.TRACE_KEYS}

    def _search_text(self) -> dict[str, str]:
        """The readout's fields of the search: best rss, start, iteration, evaluations."""
        s = self.latest
        return {
            "best": "–" if s is None else f"{s.best_rss:.6g}",
            "start": "–" if s is None else f"{s.start + 1:d}",
            "iteration": "0" if s is None else f"{s.iteration:d}",
            "evaluations": "0" if s is None else f"{s.n_evaluations:d}",
        }


def _select_upload(model: Runner, filename: str) -> None:
    """A fit model's new upload: named, and selected (its data set is ``"upload"``; a new
    problem either way)."""
    model.upload_name = filename
    if model.dataset == "upload":
        model.reset()
    else:
        model.dataset = "upload"


class FitModel(FitSettings):
    """Free-knot NURBS approximation (the second paper), streamed iteration by iteration."""

    TRACE_KEYS = ("iteration", "rss", "best_rss", "start", "n_evaluations")

    dataset = param.Selector(default="titanium",
                             objects=["titanium", "W-form", "synthetic", "upload"],
                             doc="The data to approximate.")
    noise = param.Number(default=0.1, bounds=(0.0, 1.0), doc="Noise of the synthetic data.")
    n_points = param.Integer(default=75, bounds=(10, 2000), doc="Samples of the synthetic data.")
    auto_knots = param.Boolean(default=False, doc="Choose the number of knots by BIC.")
    n_knots = param.Integer(default=5, bounds=(1, 30), doc="Number of interior (free) knots.")
    strategy = param.Selector(default="multistart", objects=["multistart", "equidistant"],
                              doc="Multi-start search, or the paper's single equidistant start.")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._upload: tuple[np.ndarray, np.ndarray] | None = None
        self._data: tuple[np.ndarray, np.ndarray] | None = None
        self.chosen_n_knots: int | None = None

    def load_csv(self, data: bytes, filename: str) -> None:
        """Validate an uploaded CSV with knotlab.data.read_csv; raises ValueError."""
        t, points = read_csv_upload(data, filename, "header row, first column t")
        self._upload = (np.asarray(t), np.asarray(points))
        _select_upload(self, filename)

    @property
    def data(self) -> tuple[np.ndarray, np.ndarray]:
        """``(t, points)`` of the selected data set."""
        if self._data is None:
            from knotlab import data as kd

            if self.dataset == "titanium":
                self._data = kd.titanium()
            elif self.dataset == "W-form":
                self._data = kd.w_form(rng=self.seed)
            elif self.dataset == "synthetic":
                self._data = kd.w_form(n=self.n_points, noise=self.noise, rng=self.seed)
            else:
                if self._upload is None:
                    raise ValueError("upload a CSV file first (header row, first column t)")
                self._data = self._upload
        return self._data

    def _on_reset(self) -> None:
        self._data = None
        self.chosen_n_knots = None

    def _build(self) -> Iterator:
        from knotlab.fitting.curve import fit_states

        t, points = self.data
        n_knots: int | str = "auto" if self.auto_knots else int(self.n_knots)
        return fit_states(t, points, n_knots=n_knots, degree=int(self.degree),
                          rational=bool(self.rational), alpha=float(self.alpha),
                          eps=float(self.eps), rng=int(self.seed), strategy=self.strategy)

    def _record(self, state: Any) -> dict[str, float]:
        self.chosen_n_knots = len(state.free_knots) if self.auto_knots else None
        return super()._record(state)

    def readout(self) -> dict[str, str]:
        s = self.latest
        return {**self._search_text(), "rss": "–" if s is None else f"{s.rss:.6g}",
                "knots": "–" if s is None else vector_text(s.free_knots, "{:.3g}")}

    def state_label(self) -> str:
        return "" if self.latest is None else f"rss {self.readout()['rss']}"

    def parameters(self) -> dict[str, Any]:
        return {p: getattr(self, p) for p in (
            "dataset", "noise", "n_points", "auto_knots", "n_knots", "degree", "rational",
            "alpha", "eps", "strategy", "seed")}


# ------------------------------------------------------------------------------------------
# free-knot surface fit
# ------------------------------------------------------------------------------------------
SURFACE_DATASETS = ("Franke (grid)", "Franke (scattered)", "upload")


class SurfaceFitModel(FitSettings):
    """The free-knot surface fit (:func:`knotlab.fit_surface_states`), streamed state by
    state: Franke's function on a grid or scattered, or an uploaded ``u, v, z`` CSV."""

    TRACE_KEYS = ("iteration", "rss", "best_rss", "start", "n_evaluations")

    dataset = param.Selector(default=SURFACE_DATASETS[0], objects=list(SURFACE_DATASETS),
                             doc="The data to approximate.")
    n_grid = param.Integer(default=25, bounds=(5, 100), doc="Grid points per axis (grid).")
    n_scattered = param.Integer(default=500, bounds=(30, 5000),
                                doc="Number of scattered points.")
    noise = param.Number(default=0.01, bounds=(0.0, 0.2), doc="Noise of Franke's samples.")
    n_knots_u = param.Integer(default=4, bounds=(1, 15), doc="Interior (free) knots in u.")
    n_knots_v = param.Integer(default=4, bounds=(1, 15), doc="Interior (free) knots in v.")
    delay = param.Number(default=0.01, bounds=(0.0, 1.0),
                         doc="Seconds between two streamed states (animation pace).")

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        self._upload: tuple[np.ndarray, np.ndarray, np.ndarray, bool] | None = None
        self._data: tuple[np.ndarray, np.ndarray, np.ndarray, bool] | None = None
        self._shown: tuple[tuple[int, int], tuple[Any, float]] | None = None

    def load_csv(self, data: bytes, filename: str) -> None:
        """An uploaded CSV with columns ``u, v, z`` (or ``x, y, z``): gridded when its rows
        hold every (u, v) pair of a grid exactly once, scattered otherwise; raises ValueError."""
        u, rest = read_csv_upload(data, filename, "header row, then columns u, v, z")
        if rest.shape[1] != 2:
            raise ValueError(f"{filename}: expected 3 columns u, v, z, got {1 + rest.shape[1]}")
        self._upload = surface_rows(u, rest[:, 0], rest[:, 1:])
        _select_upload(self, filename)

    @property
    def data(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """``(u, v, z, grid)`` of the selected data set (``knotlab.fit_surface``'s layout)."""
        if self._data is None:
            from knotlab import data as kd

            if self.dataset == "upload":
                if self._upload is None:
                    raise ValueError("upload a CSV file first (header row, columns u, v, z)")
                self._data = self._upload
            else:
                grid = self.dataset == "Franke (grid)"
                n = self.n_grid if grid else self.n_scattered
                self._data = (*kd.franke(int(n), grid=grid, noise=float(self.noise),
                                         rng=int(self.seed)), grid)
        return self._data

    @property
    def n_points(self) -> int:
        u, v, _, grid = self.data
        return int(u.size * v.size) if grid else int(u.size)

    def _on_reset(self) -> None:
        self._data = None

    def _build(self) -> Iterator:
        from knotlab.fitting.surface import fit_surface_states

        u, v, z, grid = self.data
        return fit_surface_states(u, v, z, n_knots=(int(self.n_knots_u), int(self.n_knots_v)),
                                  degree=int(self.degree), rational=bool(self.rational),
                                  alpha=float(self.alpha), eps=float(self.eps),
                                  rng=int(self.seed), grid=grid)

    def shown(self) -> tuple[Any, float | None]:
        """``(surface, rss)`` the tab draws: while the run streams, the state its result is
        built from so far (``run.chosen()``, else the latest); once it is paused or over (no
        state in flight), the run's own ``run.result()``. ``(None, None)`` before the first
        state."""
        if self.latest is None:
            return None, None
        if self.running or not self.wait(0):  # never wait here for the state in flight
            state = self.chosen if self.chosen is not None else self.latest
            return state.surface, float(state.rss)
        key = (self._run_id, self.n_states)
        if self._shown is None or self._shown[0] != key:
            res = self.result()
            self._shown = (key, (res.surface, float(res.rss)) if res is not None
                           else (self.latest.surface, float(self.latest.rss)))
        return self._shown[1]

    def readout(self) -> dict[str, str]:
        surface, rss = self.shown()

        def knots(a: Any) -> str:
            return vector_text(a, "{:.3g}")

        if surface is None:
            ku = kv = "–"
        else:
            nu, nv = surface.shape
            ku = knots(surface.knots_u[surface.degree_u + 1:nu])
            kv = knots(surface.knots_v[surface.degree_v + 1:nv])
        return {**self._search_text(), "rss": "–" if rss is None else f"{rss:.6g}",
                "knots_u": ku, "knots_v": kv}

    def state_label(self) -> str:
        s = self.latest
        return "" if s is None else f"rss {s.rss:.6g}"

    def parameters(self) -> dict[str, Any]:
        return {p: getattr(self, p) for p in (
            "dataset", "n_grid", "n_scattered", "noise", "n_knots_u", "n_knots_v", "degree",
            "rational", "alpha", "eps", "seed")}


def report_state(fairing: FairingModel, fit: FitModel, compare: CompareModel) -> dict[str, Any]:
    """The ``state=`` mapping of :func:`knotlab.report.build.build_report` for the current runs."""
    params: dict[str, Any] = {}
    for prefix, model in (("fairing", fairing), ("fit", fit), ("compare", compare)):
        params.update({f"{prefix}.{k}": v for k, v in model.parameters().items()})
    state: dict[str, Any] = {"title": "Dashboard state", "parameters": params}
    res = fairing.result()
    if res is not None:
        state["fairing"] = res
        state["shape"] = fairing.shape
    fres = fit.result()
    if fres is not None:
        state["fit"] = fres
        state["data"] = fit.data
    if compare.table is not None:
        state["compare"] = compare.table
    return state
