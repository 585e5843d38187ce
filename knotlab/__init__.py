"""knotlab: fast, exact knot-vector optimisation for NURBS curves and surfaces.

The package is layered, each layer using only the ones above it:

* :mod:`knotlab.geometry` -- knot vectors, the basis evaluator, NURBS curves and surfaces;
* :mod:`knotlab.fairing` -- fairness energies and the annealing / ensemble samplers;
* :mod:`knotlab.fitting` -- least-squares fits with free knots;
* :mod:`knotlab.experiments` -- sampler comparisons and parameter sweeps;
* :mod:`knotlab.report` -- static HTML reports; :mod:`knotlab.cli` -- the ``knotlab`` command.

:mod:`knotlab.shapes` (the papers' test shapes) and :mod:`knotlab.data` (data sets) are inputs
for every layer.
"""

from . import data, io, shapes
from .experiments.sweep import sweep, sweep_iter, sweep_pivot  # eager: no pandas until a sweep runs
from .fairing.energy import energy
from .fairing.fair import FairingResult, fair, fair_states
from .fitting.curve import FitResult, FitState, fit, fit_states, fixed_knot_fit
from .fitting.surface import SurfaceFitResult, SurfaceFitState, fit_surface, fit_surface_states
from .geometry.nurbs import NurbsCurve, NurbsSurface, default_knots, design_matrix, validate_knots

__version__ = "0.1.0"

# emcee (and with it scipy.stats) and pandas load only when these are first used, so that
# ``import knotlab`` stays fast for scripts, workers and the dashboard's first page.
_LAZY = {
    "compare_samplers": ("experiments.compare", "compare_samplers"),
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        module, attr = _LAZY[name]
        value = getattr(importlib.import_module(f".{module}", __name__), attr)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'knotlab' has no attribute {name!r}")

__all__ = [
    "FairingResult",
    "FitResult",
    "FitState",
    "NurbsCurve",
    "NurbsSurface",
    "SurfaceFitResult",
    "SurfaceFitState",
    "__version__",
    "compare_samplers",
    "data",
    "default_knots",
    "design_matrix",
    "energy",
    "fair",
    "fair_states",
    "fit",
    "fit_states",
    "fit_surface",
    "fit_surface_states",
    "fixed_knot_fit",
    "io",
    "shapes",
    "sweep",
    "sweep_iter",
    "sweep_pivot",
    "validate_knots",
]
