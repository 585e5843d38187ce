"""knotlab: fast, exact knot-vector optimisation for NURBS curves and surfaces."""

from . import data, shapes
from .compare import compare_samplers
from .energy import energy
from .fairing import FairingResult, fair, fair_states
from .fit import FitResult, FitState, fit, fit_states, fixed_knot_fit
from .nurbs import NurbsCurve, NurbsSurface, default_knots, design_matrix, validate_knots
from .sweep import sweep, sweep_pivot

__version__ = "0.1.0"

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
    "sweep_pivot",
    "validate_knots",
]
