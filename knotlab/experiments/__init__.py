"""Experiments over the library: sampler comparisons and parameter sweeps.

* :mod:`.compare` -- Metropolis against emcee at an equal evaluation budget;
* :mod:`.sweep` -- parameter grids times seeds, in this process, a process pool or on Dask.
"""
