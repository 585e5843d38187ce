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
# # 1. NURBS and knots: how the knot vector shapes a curve
#
# A NURBS curve of degree $p$ with control points $P_i$, weights $w_i > 0$ and a non-decreasing
# knot vector $T = (t_0, \dots, t_{n+p})$ is
#
# $$C(u) = \frac{\sum_i w_i N_{i,p}(u) P_i}{\sum_i w_i N_{i,p}(u)},$$
#
# where the B-spline basis functions $N_{i,p}$ are built from the knots alone. The control
# points say *where* the curve goes; the knots say *when*, i.e. which part of the parameter
# range each control point influences. Fairing (notebook 2) keeps the points and moves the
# knots; free-knot fitting (notebook 3) moves the knots and solves for the points.

# %%
import holoviews as hv
import numpy as np

import knotlab as kl

hv.extension("bokeh")

# %% [markdown]
# ## The default knot vector
#
# knotlab's default (the fairing paper's) is *clamped* (the first and last knot repeated
# $p+1$ times, so the curve starts and ends at the end control points) with interior knots at
# unit spacing: for 6 points of degree 3, $T = [0,0,0,0,1,2,3,3,3,3]$.

# %%
points = np.array([[0.0, 0.0], [1.0, 2.0], [2.5, -1.0], [4.0, 2.5], [5.5, -0.5], [6.0, 1.0]])
curve = kl.NurbsCurve(points)
print(curve.knots, curve.domain, curve.interior_knots)

# %% [markdown]
# ## The basis functions
#
# `kl.design_matrix(knots, degree, u)` is the sparse matrix $B_{ji} = N_{i,p}(u_j)$, the one
# basis evaluator every part of knotlab uses. Each row sums to one (partition of unity) and at
# most $p+1$ entries of a row are non-zero (local support).

# %%
u = np.linspace(*curve.domain, 301)
B = kl.design_matrix(curve.knots, curve.degree, u).toarray()
print("partition of unity:", np.abs(B.sum(axis=1) - 1).max())
print("non-zeros per row :", (B > 0).sum(axis=1).max())


def basis_plot(knots, degree=3, title=""):
    x = np.linspace(knots[0], knots[-1], 301)
    m = kl.design_matrix(knots, degree, x).toarray()
    curves = [hv.Curve((x, m[:, i]), "u", "N(u)", label=f"N{i}") for i in range(m.shape[1])]
    ticks = hv.Spikes(np.unique(knots), "u").opts(color="black", spike_length=0.1)
    return hv.Overlay([*curves, ticks]).opts(title=title, width=420, height=250,
                                             show_legend=False)


basis_plot(curve.knots, title="uniform interior knots")

# %% [markdown]
# ## Moving one interior knot
#
# Move the knot at $u = 2$ to $u = 1.2$. The control points are unchanged, but the span
# $[1, 2]$ shrinks to $[1, 1.2]$ and $[2, 3]$ grows to $[1.2, 3]$: the basis functions change
# shape, and so does the curve itself (changing the knots is not just a reparametrisation:
# the geometry depends on them).

# %%
moved = curve.with_interior_knots([1.0, 1.2])
basis_plot(curve.knots, title="before") + basis_plot(moved.knots, title="knot 2 -> 1.2")

# %%
def curve_plot(c, label, color, n=400):
    xy = c.evaluate(np.linspace(*c.domain, n))
    return hv.Curve((xy[:, 0], xy[:, 1]), "x", "y", label=label).opts(color=color)


ctrl = hv.Curve((points[:, 0], points[:, 1])).opts(color="lightgrey", line_dash="dashed")
ctrl_pts = hv.Scatter((points[:, 0], points[:, 1])).opts(marker="triangle", size=9,
                                                         color="black")
(ctrl * ctrl_pts * curve_plot(curve, "uniform", "grey")
 * curve_plot(moved, "[1, 1.2]", "black")).opts(width=600, height=320, legend_position="top")

# %%
gap = np.abs(curve.evaluate(u) - moved.evaluate(u)).max()
print(f"largest pointwise difference between the two curves: {gap:.3f}")

# %% [markdown]
# ## What the knots control: continuity and the end conditions
#
# A knot of multiplicity $m$ leaves the curve $C^{p-m}$ there. Two knots merging into one
# (multiplicity 2 in a cubic) leave a curvature jump; three make a corner. This is why the
# fairing search keeps each knot within `bound` of its default and never lets knots cross.

# %%
double = curve.with_interior_knots([1.5, 1.5])
d2 = double.derivative(np.array([1.5 - 1e-9, 1.5 + 1e-9]), order=2)
print("second derivative left/right of a double knot:\n", d2.round(3))
d2u = curve.derivative(np.array([1.5 - 1e-9, 1.5 + 1e-9]), order=2)
print("same place, simple knots:\n", d2u.round(3))

# %% [markdown]
# ## Knot insertion keeps the curve
#
# Inserting a knot (Boehm's algorithm) adds a control point and changes nothing else: the same
# curve on a finer basis. This is how you add freedom without moving the shape.

# %%
finer = curve.insert_knot(2.5)
print(len(curve.control_points), "->", len(finer.control_points), "control points")
print("largest change:", np.abs(finer.evaluate(u) - curve.evaluate(u)).max())

# %% [markdown]
# ## Weights
#
# Weights pull the curve towards their control point (rational curves can draw exact conics).
# With all weights equal the NURBS is a plain B-spline.

# %%
w = np.ones(len(points))
w[3] = 4.0
heavy = kl.NurbsCurve(points, weights=w)
(ctrl * ctrl_pts * curve_plot(curve, "w = 1", "grey")
 * curve_plot(heavy, "w[3] = 4", "black")).opts(width=600, height=320, legend_position="top")

# %% [markdown]
# **Take-away.** For fixed control points and weights the knot vector still decides the
# curve's shape and smoothness. Notebook 2 searches it for the *fairest* curve.
