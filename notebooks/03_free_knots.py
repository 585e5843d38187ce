# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # 3. Free knots: the linear solve, the penalty, Levenberg-Marquardt, local minima
#
# Fitting noisy samples $(t_i, M_i)$ by a NURBS has three kinds of unknowns: control points,
# weights and knots. For *fixed* knots the first two come from a linear solve; so the knots
# are the only unknowns left (*variable projection*), and the fit is a small non-linear
# least-squares problem in the knots. We follow it on the classic *titanium heat* data
# (49 points, a sharp peak that equidistant knots cannot follow).

# %%
import holoviews as hv
import numpy as np
import pandas as pd

from knotlab import data
from knotlab.fitting.curve import fit, fit_states, fixed_knot_fit
from knotlab.fitting.fitpack import fitpack_reference

hv.extension("bokeh")

x, y = data.titanium()
dots = hv.Scatter((x, y), "temperature", "property").opts(color="grey", size=5)
dots.opts(width=600, height=280, title="titanium heat data")

# %% [markdown]
# ## The linear solve for fixed knots
#
# With the knots fixed, a B-spline fit is linear least squares in the control points. A NURBS
# fit is not (the weights divide), but Elsässer's system $(A + \lambda B)\,y = \lambda r$
# gives weights and points from one linear solve, with $\lambda$ raised until every weight
# is positive (knotlab then polishes on the true residual). Five equidistant interior knots:

# %%
u = np.linspace(x.min(), x.max(), 600)
equi = np.linspace(x.min(), x.max(), 7)[1:-1]
curves = {}
for label, rational in (("B-spline", False), ("NURBS", True)):
    c = fixed_knot_fit(x, y, equi, rational=rational)
    rss = float(np.sum((c.evaluate(x)[:, 0] - y) ** 2))
    curves[label] = c
    print(f"{label:8s} on equidistant knots: rss = {rss:.4f}")


def line(c, label, **kw):
    return hv.Curve((u, c.evaluate(u)[:, 0]), "temperature", "property", label=label).opts(**kw)


(dots * line(curves["B-spline"], "B-spline", color="steelblue")
 * line(curves["NURBS"], "NURBS", color="black")).opts(legend_position="top_left")

# %% [markdown]
# ## The energy over the knots has many minima
#
# With two free knots we can draw the whole landscape: the residual of the B-spline solve for
# every pair $\theta_1 < \theta_2$. Every point costs one linear solve.

# %%
grid = np.linspace(x.min() + 5, x.max() - 5, 45)
R = np.full((len(grid), len(grid)), np.nan)
for i, a in enumerate(grid):
    for j, b in enumerate(grid):
        if b > a + 2:
            c = fixed_knot_fit(x, y, [a, b], rational=False)
            R[j, i] = np.log10(np.sum((c.evaluate(x)[:, 0] - y) ** 2))
hv.Image((grid, grid, R), ["theta 1", "theta 2"], "log10 rss").opts(
    cmap="viridis", colorbar=True, width=460, height=400, title="rss of two free knots")

# %% [markdown]
# Valleys and several basins: a descent started in the wrong one stays there.
#
# ## The order penalty
#
# Levenberg-Marquardt on the raw knots can push them past each other. The paper adds
# $\alpha\,\mathrm{Tail}(T)$ to the residuals, with
# $\mathrm{Tail} = \sum_i R(\theta_{i+1} - \theta_i - \varepsilon)$ and
# $R(x) = (-x)^3$ for $x \le 0$ (else 0): nothing while every gap exceeds $\varepsilon$, a
# steep cubic wall once one does not.

# %%
gaps = np.linspace(-0.05, 0.05, 201)
eps = 1e-2
wall = np.where(gaps - eps <= 0, (eps - gaps) ** 3, 0.0)
hv.Curve((gaps, wall), "gap theta[i+1] - theta[i]", "R(gap - eps)").opts(
    width=500, height=250, title=f"the penalty term (eps = {eps})")

# %% [markdown]
# `alpha` (default 1e9) and `eps` (default 1e-3) act on the domain mapped to [0, 1].
#
# ## Levenberg-Marquardt, streamed
#
# `fit_states` returns the fit as a *run*: an iterator of `FitState` (iteration, rss,
# free knots, curve), one per LM iterate. Its `result()` builds the `FitResult` from the
# states consumed so far, and `fit` is exactly that run exhausted: the function, the stream
# and the dashboard cannot disagree. The paper's method (`strategy="equidistant"`) starts
# from equidistant knots:

# %%
run = fit_states(x, y, n_knots=5, strategy="equidistant", rng=0)
states = list(run)
path = pd.DataFrame({"iteration": [s.iteration for s in states],
                     "rss": [s.rss for s in states]})
print(len(states), "states; final rss", states[-1].rss)
print("final knots:", np.round(states[-1].free_knots, 1))
same = run.result().rss == fit(x, y, n_knots=5, strategy="equidistant", rng=0).rss
print("the run's result is fit's result and its last state:", same
      and states[-1].rss == run.result().rss)
hv.Curve(path, "iteration", "rss").opts(logy=True, width=500, height=250,
                                         title="LM from equidistant knots")

# %% [markdown]
# ## Local minima and the global strategy
#
# From equidistant knots LM finds *a* minimum. The default `strategy="multistart"` works in
# Jupp's log-gap variables (the knots stay ordered without relying on the penalty) and runs
# LM from the equidistant knots and from random knot vectors, keeping the best:

# %%
paper = fit(x, y, n_knots=5, strategy="equidistant", rng=0)
best = fit(x, y, n_knots=5, rng=0)
print(f"equidistant start : rss {paper.rss:.5f}  knots {np.round(paper.free_knots, 1)}")
print(f"multi-start       : rss {best.rss:.5f}  knots {np.round(best.free_knots, 1)}  "
      f"({best.n_evaluations} linear solves)")

# %%
tr = pd.DataFrame({k: best.trace[k] for k in ("start", "rss", "n_evaluations")})
per_start = tr.groupby("start")["rss"].min().rename("best rss of the start").reset_index()
hv.Scatter(per_start, "start", "best rss of the start").opts(
    logy=True, size=7, width=500, height=260, title="where each start ended")

# %% [markdown]
# The starts end at different minima (read the spread off the plot); the best of them is
# returned.

# %%
(dots * line(paper.curve, "equidistant start", color="steelblue")
 * line(best.curve, "multi-start", color="black")).opts(legend_position="top_left")

# %% [markdown]
# ## Against FITPACK's knots
#
# FITPACK's smoothing spline (`scipy.interpolate.splrep`) places knots where its residual is
# largest. With the same number of interior knots:

# %%
ref = fitpack_reference(x, y, 5)
bspl = fit(x, y, n_knots=5, rational=False, rng=0)
pd.DataFrame([
    {"method": "FITPACK smoothing spline", "rss": ref["rss_smoothing"]},
    {"method": "least squares B-spline on FITPACK's knots", "rss": ref["rss"]},
    {"method": "free-knot B-spline (knotlab)", "rss": bspl.rss},
    {"method": "free-knot NURBS (knotlab)", "rss": best.rss},
])

# %% [markdown]
# ## How many knots?
#
# `n_knots="auto"` scans 0, 1, 2, ... knots, each count with one start (the previous fit plus
# one knot where the residual is largest; no random start, so the scan is the same for every
# seed), and picks a count by BIC (residual against the number of parameters): a count wins
# over the one before it only if its BIC is lower by more than 2, and the scan stops after two
# counts that do not. Then that count gets the full multi-start fit (here with 4 starts).

# %%
auto = fit(x, y, n_knots="auto", rational=False, rng=0, n_starts=4)
crit = pd.DataFrame({"n_knots": auto.criterion["n_knots"], "bic": auto.criterion["bic"]})
print("chosen:", auto.n_knots, "interior knots")
hv.Curve(crit, "n_knots", "bic").opts(width=500, height=250) * hv.Scatter(crit, "n_knots",
                                                                          "bic")
