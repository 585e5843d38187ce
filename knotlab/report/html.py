"""Writing self-contained HTML: escaped tables, a document of fragments and Bokeh figures,
inline BokehJS, and the atomic file write (Bokeh is imported only inside the functions).

The report (:mod:`.build`) and ``knotlab fit --plot`` write through :func:`atomic_writer`
(its one home is :mod:`knotlab._files`, re-exported here):
the file is checked first (before anything is computed), written beside its target and
renamed into place, so a reader never sees half a file and a failure leaves nothing behind.
"""

from __future__ import annotations

import html
import math
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from .._files import NEW_FILE_MODE, atomic_writer, write_atomic

__all__ = ["NEW_FILE_MODE", "Doc", "atomic_writer", "esc", "fmt", "render", "table",
           "write_atomic"]


def esc(x: Any) -> str:
    """``str(x)`` escaped for HTML text and attribute values."""
    return html.escape(str(x), quote=True)


def fmt(v: Any, digits: int = 2) -> str:
    """A table cell's text: integers as integers, floats with ``digits`` decimals (or
    ``digits + 2`` significant digits when very large or small), NaN as a dash."""
    if v is None:
        return ""
    if isinstance(v, bool | np.bool_):
        return str(bool(v))
    if isinstance(v, int | np.integer):
        return f"{int(v):d}"
    if isinstance(v, float | np.floating):
        f = float(v)
        if math.isnan(f):
            return "–"
        if f != 0 and (abs(f) >= 1e6 or abs(f) < 10 ** (-digits)):
            return f"{f:.{digits + 2}g}"
        return f"{f:.{digits}f}"
    return str(v)


def table(columns: Sequence[str], rows: Sequence[Sequence[Any]], caption: str, *,
          table_id: str = "", digits: int = 2) -> str:
    """An HTML ``<table class="data">``; numbers right-aligned, text left (class ``t``)."""
    head = "".join(f"<th>{esc(c)}</th>" for c in columns)

    def cell(v: Any) -> str:
        num = isinstance(v, int | float | np.number) and not isinstance(v, bool)
        return f"<td>{esc(fmt(v, digits))}</td>" if num else (
            f'<td class="t">{esc(fmt(v, digits))}</td>')

    body = "".join("<tr>" + "".join(cell(v) for v in row) + "</tr>" for row in rows)
    ident = f' id="{esc(table_id)}"' if table_id else ""
    return (f'<table class="data"{ident}><caption>{esc(caption)}</caption>'
            f"<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")


def _error_box(what: str, exc: BaseException) -> str:
    last = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return f'<div class="error">Could not compute {esc(what)}: {esc(last)}</div>'


class Doc:
    """Collects HTML fragments and Bokeh models; figures are placed by token."""

    def __init__(self) -> None:
        self.parts: list[str] = []
        self.models: dict[str, Any] = {}
        self.errors: list[str] = []
        self.toc: list[tuple[str, str]] = []
        self._plotly_js = False
        self.n_plotly = 0

    def h2(self, anchor: str, title: str) -> None:
        self.toc.append((anchor, title))
        self.parts.append(f'<h2 id="{esc(anchor)}">{esc(title)}</h2>')

    def add(self, fragment: str) -> None:
        self.parts.append(fragment)

    def fig(self, model: Any, caption: str = "") -> None:
        name = f"fig{len(self.models)}"
        self.models[name] = model
        cap = f"<figcaption>{esc(caption)}</figcaption>" if caption else ""
        self.parts.append(f'<figure>\x00{name}\x00{cap}</figure>')

    def plotly(self, fig: Any, caption: str = "") -> None:
        """A Plotly figure (:mod:`.cad_figures`); plotly.js goes in inline, once."""
        from .cad_figures import figure_html, plotly_script

        if not self._plotly_js:
            self.parts.append(plotly_script())
            self._plotly_js = True
        cap = f"<figcaption>{esc(caption)}</figcaption>" if caption else ""
        self.parts.append(f"<figure>{figure_html(fig)}{cap}</figure>")
        self.n_plotly += 1

    def section(self, what: str, fn: Callable[[], None]) -> None:
        """Run ``fn``; if it raises, show the error in place (the other sections stay)."""
        try:
            fn()
        except Exception as exc:  # one failed section must not cost the rest of the report
            self.errors.append(f"{what}: {type(exc).__name__}: {exc}")
            self.parts.append(_error_box(what, exc))


_CSS = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1180px;
margin:2em auto;padding:0 1em;color:#222;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em}h2{margin-top:2em;border-bottom:1px solid #ddd}
table.data{border-collapse:collapse;margin:1em 0;font-size:.9em}
table.data caption{caption-side:top;text-align:left;font-weight:600;padding:.3em 0}
table.data th,table.data td{border:1px solid #ccc;padding:.25em .6em;text-align:right}
table.data th{background:#f3f3f3}table.data td.t{text-align:left}
figure{margin:1em 0}figcaption{font-size:.85em;color:#555;max-width:900px}
.error{background:#fee;border:1px solid #c66;padding:.5em;margin:1em 0}
.meta{color:#666;font-size:.9em}nav a{margin-right:1em}
"""


def _bokeh_assets(models: Sequence[Any]) -> str:
    """BokehJS and its CSS as inline ``<script>``/``<style>`` text, and nothing by reference.

    Always ``Resources(mode="inline")``, whatever ``BOKEH_RESOURCES``/``bokeh.settings`` or
    Panel set. Bokeh adds to any bundle the ``__javascript__``/``__css__`` URLs of EVERY model
    class registered in the process (not only those in ``models``); once Panel is imported
    (and its Tabulator, ESM models loaded, as in ``panel serve``) these are links relative to
    Panel's server (``static/extensions/panel/...``) that a saved file cannot load. The report
    uses Bokeh's own models only, so those references are dropped: only inline code is kept.
    """
    from bokeh.core.templates import CSS_RESOURCES, JS_RESOURCES
    from bokeh.resources import Resources

    inline = Resources(mode="inline")
    try:
        from bokeh.embed.bundle import bundle_for_objs_and_resources

        bundle = bundle_for_objs_and_resources(list(models), inline)
        js_raw, css_raw = bundle.js_raw, bundle.css_raw
    except Exception:  # API moved: ship the whole inline bundle instead
        js_raw, css_raw = inline.js_raw, inline.css_raw
    return (JS_RESOURCES.render(js_raw=js_raw, js_files=[])
            + CSS_RESOURCES.render(css_raw=css_raw, css_files=[]))


def render(doc: Doc, title: str, subtitle: str) -> str:
    """The whole HTML page of ``doc``: its fragments, figures and inline BokehJS."""
    from bokeh.embed import components

    script, divs = ("", {})
    assets = ""
    if doc.models:
        script, divs = components(doc.models)
        assets = _bokeh_assets(list(doc.models.values()))
    body = "\n".join(doc.parts)
    for name, div in divs.items():
        body = body.replace(f"\x00{name}\x00", div)
    nav = " ".join(f'<a href="#{esc(a)}">{esc(t)}</a>' for a, t in doc.toc)
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{esc(title)}</title><style>{_CSS}</style>{assets}</head><body>"
            f"<h1>{esc(title)}</h1><p class=\"meta\">{esc(subtitle)}</p><nav>{nav}</nav>"
            f"{body}{script}</body></html>\n")
