"""Static HTML reports that open offline (Bokeh imported lazily).

* :mod:`.build` -- :func:`build_report` and its sections;
* :mod:`.html` -- HTML tables, the document, inline BokehJS and the atomic file write;
* :mod:`.figures` -- the Bokeh figures.
"""

from .build import ReportError, build_report

__all__ = ["ReportError", "build_report"]
