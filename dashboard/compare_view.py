"""The Compare tab: Metropolis against emcee on one problem, traces and a table."""

from __future__ import annotations

from typing import Any

import holoviews as hv
import numpy as np
import pandas as pd
import panel as pn
import param

from . import plots
from .experiments import CompareModel
from .views import (
    PLOT_OPTS,
    ModelView,
)

__all__ = ["CompareView"]

SAMPLER_COLOURS = {"metropolis": plots.ACCENT, "emcee": plots.WARM}
TABLE_CSS = """
table { border-collapse: collapse; font-size: 15px; width: 100%; }
th { background: #1f5fa8; color: white; padding: 6px 10px; text-align: right; }
td { padding: 5px 10px; text-align: right; border-bottom: 1px solid #ddd; }
tr:nth-child(even) td { background: #f4f6f9; }
"""


class CompareView(ModelView):
    model = param.ClassSelector(class_=CompareModel)
    RUN_LABEL = "▶ Compare"

    def __init__(self, **params: Any) -> None:
        super().__init__(**params)
        m = self.model
        self.w_problem = pn.widgets.Select.from_param(m.param.problem, name="Curve or patch",
                                                      sizing_mode="stretch_width")
        self.w_budget = pn.widgets.IntSlider.from_param(
            m.param.budget, name="Budget (energy evaluations per run)", step=500,
            sizing_mode="stretch_width")
        self.w_seeds = pn.widgets.IntSlider.from_param(m.param.n_seeds, name="Seeds per sampler",
                                                       sizing_mode="stretch_width")
        self.intro = pn.pane.Markdown(
            "Both samplers anneal the same problem with the same budget of energy "
            "evaluations; the x axis is that budget, so the curves compare the cost of "
            "reaching an energy. Press **Compare**.", sizing_mode="stretch_width")
        self.plot = pn.pane.HoloViews(self._traces_plot(), sizing_mode="stretch_width",
                                      min_height=430, linked_axes=False)
        self.table = pn.pane.DataFrame(None, index=False, sizing_mode="stretch_width",
                                       css_classes=["compare-table"], stylesheets=[TABLE_CSS])
        m.param.watch(self._redraw, "resets")
        self._status_changed()

    @property
    def controls(self) -> pn.Column:
        return pn.Column(
            pn.pane.Markdown("### Metropolis against emcee", margin=(0, 10)),
            self.w_problem, self.w_budget, self.w_seeds,
            pn.Row(self.b_run, self.b_stop, self.b_reset),
            sizing_mode="stretch_width",
        )

    def __panel__(self) -> pn.viewable.Viewable:
        return pn.Column(pn.Row(self.status, self.intro, sizing_mode="stretch_width"),
                         self.message, self.plot, self.table, sizing_mode="stretch_width")

    def _traces_plot(self) -> hv.Overlay:
        m = self.model
        curves = []
        traces = m.traces
        if traces is not None:
            for (sampler, seed), tr in _iter_traces(traces):
                x = np.asarray(tr["n_evaluations"], dtype=float)
                y = np.asarray(tr["best_energy"], dtype=float)
                first = seed == _first_seed(traces, sampler)
                curves.append(hv.Curve((x, y), "energy evaluations", "best energy",
                                       label=f"{sampler}: each seed" if first else "").opts(
                    color=SAMPLER_COLOURS.get(sampler, plots.INK), line_width=1,
                    alpha=0.45))
            curves += plots.quantile_elements(traces, SAMPLER_COLOURS)
        if not curves:
            curves = [hv.Curve([], "energy evaluations", "best energy")]
        return hv.Overlay(curves).opts(
            responsive=True, min_height=430, show_grid=True, legend_position="top_right",
            title="Best energy against evaluations: median, quartiles (band), each seed (thin)",
            **PLOT_OPTS)

    def tick(self) -> bool:
        if not self.model.drain():
            return False
        self._redraw()
        return True

    def _redraw(self, *events: Any) -> None:
        m = self.model
        with pn.io.hold():
            self.plot.object = self._traces_plot()
            self.table.object = None if m.table is None else _display_table(m.table)



def _iter_traces(traces: Any):
    """``((sampler, run), {column: array})`` from ``df.attrs["traces"]`` of compare_samplers
    (a mapping sampler -> list of per-seed traces)."""
    for label, runs in traces.items():
        for j, tr in enumerate(runs):
            yield (label, j), tr


def _first_seed(traces: Any, sampler: str) -> Any:
    for (s, seed), _ in _iter_traces(traces):
        if s == sampler:
            return seed
    return None


def _display_table(df: pd.DataFrame) -> pd.DataFrame:
    """The columns a reader compares, rounded, with readable names."""
    within = df.attrs.get("within_column")
    cols = {"sampler": "sampler", "seed": "seed", "best_energy": "best energy",
            "gap_percent": "gap to best (%)", "n_evaluations": "evaluations",
            "seconds": "time (s)"}
    if within in df.columns:
        cols[within] = "evaluations to within 0.5 %"
    out = df[[c for c in cols if c in df.columns]].rename(columns=cols)
    out.attrs = {}  # the traces stay out of the table (pandas compares attrs on concat)
    out = out.round({"best energy": 2, "gap to best (%)": 2, "time (s)": 3})
    within_label = "evaluations to within 0.5 %"
    if within_label in out.columns:
        out[within_label] = [("not reached" if v != v else f"{v:.0f}")
                             for v in out[within_label]]
    return out
