"""Fairing: an energy over the free knots of a fixed curve or patch, and its samplers.

* :mod:`.energy` -- the fairness metrics (:func:`energy`), compiled in :mod:`._kernels`;
* :mod:`.problem` -- :class:`FairingProblem`, the energy as a function of the free knots;
* :mod:`.anneal` -- Metropolis simulated annealing and the cooling schedule;
* :mod:`.ensemble` -- the emcee ensemble sampler behind the same interface;
* :mod:`.fair` -- :func:`fair` / :func:`fair_states`, the public entry points.
"""
