"""knotlab: fast, exact knot-vector optimisation for NURBS curves and surfaces."""

from . import data, shapes
from .energy import energy
from .fairing import FairingResult, fair, fair_states
from .fit import FitResult, FitState, fit, fit_states, fixed_knot_fit
from .nurbs import NurbsCurve, NurbsSurface, default_knots, design_matrix, validate_knots
from .sweep import sweep, sweep_iter, sweep_pivot  # eager: no pandas until a sweep runs

__version__ = "0.1.0"

# emcee (and with it scipy.stats) and pandas load only when these are first used, so that
# ``import knotlab`` stays fast for scripts, workers and the dashboard's first page.
_LAZY = {
    "compare_samplers": ("compare", "compare_samplers"),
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
    "fixed_knot_fit",
    "shapes",
    "sweep",
    "sweep_iter",
    "sweep_pivot",
    "validate_knots",
]
