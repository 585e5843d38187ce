"""knotlab dashboard: ``panel serve dashboard/app.py`` (or ``make run``).

Panel runs this script once per browser session; everything lives in
:mod:`dashboard.application`.
"""

import os
import sys

import panel as pn

if __package__ in (None, ""):  # run as a script by `panel serve dashboard/app.py`
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from dashboard.application import create_app

if pn.state.served:
    pn.extension("filedropper", "plotly", notifications=False)
    create_app().servable()
