"""Suite-wide settings: an internal error of the ``knotlab`` command fails the test that hits it.

The command prints one line ("internal error, please report") and exits 1 for a user; with
``KNOTLAB_RAISE_INTERNAL_ERRORS`` set it re-raises after that line, so an in-process test sees
the exception and a subprocess writes a traceback (which the CLI tests refuse). Set here, at
import, so every subprocess a test starts inherits it.
"""

import os

from knotlab.cli._common import RAISE_INTERNAL_ERRORS

os.environ[RAISE_INTERNAL_ERRORS] = "1"
