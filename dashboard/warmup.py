"""``panel serve dashboard/app.py --setup dashboard/warmup.py``: imports and compiled kernels
are loaded before the server listens, so the first page comes quickly.

(Not ``--warm``: that builds a whole session at start-up, and Panel then serves that
process's pages with CDN resources, which fail offline.)
"""

import os
import sys
import threading

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import panel as pn

from dashboard.application import preload

preload()
done = threading.Event()
done.set()
pn.state.cache["knotlab-warm-up"] = done  # the sessions' background warm-up is not needed
