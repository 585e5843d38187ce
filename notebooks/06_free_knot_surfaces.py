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
# # 6. Free-knot surfaces
#
# The free-knot paper ends with "the second future work will consist in extending this
# algorithm for surfaces". Here it is: a tensor-product NURBS surface
#
# $$S(u, v) = \frac{\sum_{a,b} w_{ab} P_{ab} N_a(u) M_b(v)}{\sum_{a,b} w_{ab} N_a(u) M_b(v)}$$
#
# fitted to samples $(u_k, v_k, z_k)$ with *both* knot vectors free. As for curves (notebook
# 3), the control points and weights come from a linear solve for every pair of knot vectors
# (Elsässer's system, now with tensor-product basis rows), so only the knots are left to
# Levenberg-Marquardt, with the order penalty $\alpha\,\mathrm{Tail}$ and the separation
# $\varepsilon$ in each direction.
#
# The test surface is Franke's function, the standard test of surface fitting (two peaks, a
# ridge and a dip), with Gaussian noise $\sigma = 0.01$.

# %%
import holoviews as hv
import numpy as np
import pandas as pd

import knotlab as kl
from knotlab.fitting.fitpack import fitpack_lsq_surface

hv.extension("bokeh")

u, v, z = kl.data.franke(33, noise=0.01, rng=0)  # a 33 x 33 grid
hv.Image((u, v, z.T), ["u", "v"], "z").opts(cmap="viridis", colorbar=True, width=380,
                                             height=330, title="Franke + noise, 33 x 33 grid")

# %% [markdown]
# ## Equidistant knots: what FITPACK does
#
# SciPy's FITPACK fits least-squares surfaces on knots it is given (`LSQBivariateSpline`) or
# inserts while smoothing; it never moves them. With 4 interior knots in each direction
# placed equidistantly:

# %%
ref = fitpack_lsq_surface(u, v, z, 4)
print(f"FITPACK least squares on equidistant knots: rss = {ref['rss']:.4f} "
      f"(the noise alone: m sigma^2 = {z.size * 0.01**2:.4f})")

# %% [markdown]
# ## Free knots, as a run
#
# `kl.fit_surface_states` returns the fit as a *run*: an iterator of states (each with its rss,
# free knots and surface) that also has `.result()`. `kl.fit_surface` is exactly that run
# exhausted. We keep the states to watch the knots move.

# %%
run = kl.fit_surface_states(u, v, z, n_knots=4, rational=False, rng=0)
states = list(run)
bspline = run.result()
print(f"free-knot B-spline: rss = {bspline.rss:.4f} ({bspline.rss / ref['rss']:.2f} x "
      f"FITPACK), {bspline.n_evaluations} linear solves, {len(states)} states, "
      f"{bspline.seconds:.2f} s")
print("u knots", np.round(bspline.free_knots_u, 3), " v knots", np.round(bspline.free_knots_v, 3))

trace = pd.DataFrame({"iteration": bspline.trace["iteration"], "rss": bspline.trace["rss"],
                      "start": bspline.trace["start"]})
hv.Scatter(trace, "iteration", ["rss", "start"]).opts(
    color="start", cmap="Category10", logy=True, width=600, height=260, size=4,
    title="rss of every iterate (colour: the start of the multi-start search)")

# %% [markdown]
# The knots of the best start, iterate by iterate (u knots solid, v knots dashed):

# %%
best = min(states, key=lambda s: s.rss).start
ku = np.array([s.free_knots_u for s in states if s.start == best])
kv = np.array([s.free_knots_v for s in states if s.start == best])
lines = [hv.Curve((np.arange(len(ku)), ku[:, j]), "iterate", "knot").opts(color="black")
         for j in range(ku.shape[1])]
lines += [hv.Curve((np.arange(len(kv)), kv[:, j]), "iterate", "knot").opts(
    color="firebrick", line_dash="dashed") for j in range(kv.shape[1])]
hv.Overlay(lines).opts(width=600, height=260, title=f"knots of start {best}")

# %% [markdown]
# ## NURBS, and where each fit misses
#
# The NURBS (the default, `rational=True`) adds the weights. The maps show $|S - z|$: FITPACK's
# equidistant knots miss the peaks, the free knots move there and leave mostly noise.

# %%
nurbs = kl.fit_surface(u, v, z, n_knots=4, rng=0)
print(f"free-knot NURBS: rss = {nurbs.rss:.4f} ({nurbs.rss / ref['rss']:.2f} x FITPACK)")


def misses(surface, title):
    r = np.abs(surface.evaluate(u, v)[..., 0] - z)
    img = hv.Image((u, v, r.T), ["u", "v"], "|residual|").opts(
        cmap="viridis", clim=(0, 0.03), colorbar=True, width=330, height=300, title=title)
    ku, kv = surface.interior_knots
    return img * hv.Overlay([hv.VLine(k).opts(color="white", line_width=1) for k in ku]
                            + [hv.HLine(k).opts(color="white", line_width=1) for k in kv])


misses(ref["surface"], "FITPACK, equidistant") + misses(nurbs.surface, "free-knot NURBS")

# %% [markdown]
# ## Scattered data
#
# The same call takes scattered points: `u`, `v` and `z` of one length. (A grid is detected
# from the shapes; `grid=True/False` settles the one ambiguous case, a square `z` with
# `len(u) == len(v)`.)

# %%
us, vs, zs = kl.data.franke(1000, grid=False, noise=0.01, rng=0)
ref_s = fitpack_lsq_surface(us, vs, zs, 4, grid=False)
rows = []
for label, rational in (("B-spline", False), ("NURBS", True)):
    r = kl.fit_surface(us, vs, zs, n_knots=4, rational=rational, rng=0)
    rows.append({"fit": f"free-knot {label}", "rss": r.rss, "vs FITPACK": r.rss / ref_s["rss"],
                 "seconds": r.seconds})
rows.append({"fit": "FITPACK, equidistant", "rss": ref_s["rss"], "vs FITPACK": 1.0})
pd.DataFrame(rows).round(4)

# %% [markdown]
# ## Exactness, and how many knots
#
# Samples of a NURBS surface are reproduced from its own knots to rounding error, and with
# `n_knots="auto"` the pair of knot counts is chosen by the same criterion as for curves (BIC):
# here for a B-spline surface with 2 interior knots in u and 1 in v, plus a little noise.

# %%
rng = np.random.default_rng(3)
true_u, true_v = [0.3, 0.55], [0.4]
shape = kl.NurbsSurface(rng.normal(size=(6, 5, 1)), None, np.r_[[0] * 4, true_u, [1] * 4],
                        np.r_[[0] * 4, true_v, [1] * 4])
gu, gv = np.linspace(0, 1, 36), np.linspace(0, 1, 30)
exact = shape.evaluate(gu, gv)[..., 0]
again = kl.fit_surface(gu, gv, exact, n_knots=(2, 1), knots0=(true_u, true_v), rng=0)
print(f"from its own knots: rss = {again.rss:.1e}")
auto = kl.fit_surface(gu, gv, exact + rng.normal(0, 1e-3, exact.shape), n_knots="auto",
                      rational=False, rng=0)
print(f"auto chose {auto.n_knots}: u knots {np.round(auto.free_knots_u, 3)}, "
      f"v knots {np.round(auto.free_knots_v, 3)}")
pd.DataFrame({"n_knots": [tuple(p) for p in auto.criterion["n_knots"]],
              "rss": auto.criterion["rss"], "bic": auto.criterion["bic"]}).round(4)
