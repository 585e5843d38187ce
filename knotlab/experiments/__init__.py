"""Experiments over the library: sampler comparisons and parameter sweeps.

* :mod:`.compare` -- Metropolis against emcee at an equal evaluation budget;
* :mod:`.sweep` -- parameter grids times seeds, in this process, a process pool or on Dask;
* :mod:`.tables` -- the fairing paper's Tables 1 and 2 (``knotlab fair --table``, the report);
* :mod:`.fits` -- free-knot fits against FITPACK's knot placement (the report's Table 3).
"""
