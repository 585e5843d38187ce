"""Free-knot fitting: least-squares NURBS and B-splines whose knots are unknowns.

* :mod:`.curve` -- :func:`fit` / :func:`fit_states` (a :class:`~.curve.FitRun`) /
  :func:`fixed_knot_fit` for curves;
* :mod:`.surface` -- :func:`fit_surface` / :func:`fit_surface_states` (a
  :class:`~.surface.SurfaceFitRun`) for surfaces, gridded or scattered (:mod:`._surface_core`,
  :mod:`._surface_kernels` behind it);
* :mod:`._search` -- the global free-knot search (multi-start, coarse to fine, the final
  choice of a NURBS on its true residual);
* :mod:`._core` -- checked data, Levenberg-Marquardt runs in chunks of bounded work, the
  fixed-knot fit, the polish and the joint refinement;
* :mod:`._lm` -- the one Levenberg-Marquardt engine and the one builder of the penalised
  normal equations (compiled, reverse communication: any least-squares problem plugs in);
* :mod:`._kernels` -- the curve's compiled solves, Jacobians and LM pumps;
* :mod:`.fitpack` -- FITPACK's knots (curves) and least-squares surfaces, the baselines of
  the benchmarks and the report;
* :mod:`.params` -- parameters of an ordered point cloud (uniform, chord, centripetal);
* :mod:`.posterior` -- the emcee posterior of a fit's knots.
"""
