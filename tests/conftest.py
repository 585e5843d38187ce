"""Suite-wide settings: an internal error of the ``knotlab`` command fails the test that hits it.

The command prints one line ("internal error, please report") and exits 1 for a user; with
``KNOTLAB_RAISE_INTERNAL_ERRORS`` set it re-raises after that line, so an in-process test sees
the exception and a subprocess writes a traceback (which the CLI tests refuse). Set here, at
import, so every subprocess a test starts inherits it.

Hypothesis draws the same examples in every run (``derandomize``): a suite that passed passes
again, on any machine, so CI cannot fail at random on a case no change brought. To search for
new failing cases, run with ``HYPOTHESIS_PROFILE=explore`` (random examples; a failure is
then a bug to fix and to pin with ``@example``).
"""

import os

import pytest
from hypothesis import settings

from knotlab.cli._common import RAISE_INTERNAL_ERRORS

os.environ[RAISE_INTERNAL_ERRORS] = "1"

settings.register_profile("deterministic", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "deterministic"))


@pytest.fixture(scope="session")
def compiled_kernels() -> None:
    """The dashboard's warm-up (:func:`dashboard.application.preload`) run once: a test that
    waits on a run's state in flight with a time bound must not count numba compiling the
    kernels of a clean clone (a first scattered NURBS surface state: a minute at load 6)."""
    from dashboard.application import preload

    preload()
