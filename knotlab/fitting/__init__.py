"""Free-knot fitting: least-squares NURBS and B-splines whose knots are unknowns.

* :mod:`.curve` -- :func:`fit` / :func:`fit_states` / :func:`fixed_knot_fit` for curves;
* :mod:`.surface` -- :func:`fit_surface` / :func:`fit_surface_states` for surfaces (gridded or
  scattered data; :mod:`._surface_core`, :mod:`._surface_kernels` behind it);
* :mod:`._core`, :mod:`._kernels` -- the variable-projection problem and its compiled loops;
* :mod:`.params` -- parameters of an ordered point cloud (uniform, chord, centripetal);
* :mod:`.posterior` -- the emcee posterior of a fit's knots.
"""
