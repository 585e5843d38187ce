"""knotlab: fast, exact knot-vector optimisation for NURBS curves and surfaces."""

from .nurbs import NurbsCurve, NurbsSurface, default_knots, design_matrix, validate_knots
from .sweep import sweep, sweep_pivot

__version__ = "0.1.0"

__all__ = [
    "NurbsCurve",
    "NurbsSurface",
    "__version__",
    "default_knots",
    "design_matrix",
    "sweep",
    "sweep_pivot",
    "validate_knots",
]
