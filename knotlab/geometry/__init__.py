"""Geometry: knot vectors, the one basis evaluator, NURBS curves and surfaces.

* :mod:`.nurbs` -- :class:`NurbsCurve`, :class:`NurbsSurface`, knot-vector checks, the sparse
  design matrix (the only geometry code);
* :mod:`._kernels` -- the compiled basis evaluator and point kernels every other layer uses.
"""
