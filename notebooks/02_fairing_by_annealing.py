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
# # 2. Fairing by annealing: temperature, k, cooling, acceptance
#
# *Fairing* keeps a curve's control points and weights and moves its interior knots (each by at
# most `bound` = 0.5 of its neighbouring knot spans, i.e. $\pm 0.5$ on the default unit-spaced
# knots, never reordering) to make the curve *fairer*: a smaller
# curvature integral, here the total turning of the tessellated curve in degrees. The energy
# over the knots is bumpy, so the fairing paper searches it by **simulated annealing** with
# Metropolis sampling: propose a move of one knot; always accept it if the energy falls;
# accept a rise $\Delta E$ with probability $e^{-\Delta E / kT}$; lower $T$ slowly.

# %%
import holoviews as hv
import numpy as np
import pandas as pd

import knotlab as kl
from knotlab.fairing.problem import FairingProblem

hv.extension("bokeh")

# %% [markdown]
# ## The problem: an energy over the free knots
#
# `FairingProblem` turns a shape and a metric into a function of the free knots with a box
# around the defaults. The paper's *Wave* curve has 9 control points, so 5 interior knots.

# %%
wave = kl.shapes.curve("wave")
problem = FairingProblem(wave, metric="curvature", bound=0.5)
print("free knots x0:", problem.x0)
print("box          :", problem.lower, problem.upper)
print("energy at x0 :", problem.energy(problem.x0))

# %% [markdown]
# ## A slice of the landscape
#
# Move the middle knot through its box, the others fixed. The energy is not convex: there are
# kinks and several local minima, which is where a greedy descent gets stuck.

# %%
i = 2
xs = np.linspace(problem.lower[i] + 1e-6, problem.upper[i] - 1e-6, 201)
X = np.repeat(problem.x0[None, :], len(xs), axis=0)
X[:, i] = xs
E = problem.energy_batch(X)  # one compiled loop over the rows
hv.Curve((xs, E), "knot 3", "curvature integral (degrees)").opts(width=600, height=280)

# %% [markdown]
# ## One annealing run, streamed
#
# `kl.fair_states` returns a *run*: an iterator of `State`s (iteration, temperature, energy,
# best energy, acceptance, free knots) that can build the `FairingResult` of the states seen so
# far at any time (`run.result()`); `kl.fair` runs it to the end and returns that result.
# `t0="auto"` picks the start temperature so that about 80 % of uphill proposals are accepted at
# first; the temperature is multiplied by `cooling` each iteration down to `t_min` (default
# `t0 * 1e-4`). A state comes every `every` iterations (and, on big shapes, whenever 0.2 s of
# work passed: `progress=True`, not a trace point).

# %%
run = kl.fair_states(wave, cooling=0.995, rng=1, every=25)
states = [s for s in run if not s.progress]
trace = pd.DataFrame([{k: getattr(s, k) for k in ("iteration", "temperature", "energy",
                                                  "best_energy", "acceptance")}
                      for s in states])
print(len(states), "states; final best energy", trace.best_energy.iloc[-1],
      "=", run.result().energy)
trace.head()

# %%
opts = dict(width=420, height=240)
(hv.Curve(trace, "iteration", "energy", label="current").opts(color="grey", **opts)
 * hv.Curve(trace, "iteration", "best_energy", label="best").opts(color="black")
 + hv.Curve(trace, "iteration", "temperature").opts(logy=True, **opts)
 + hv.Curve(trace, "iteration", "acceptance").opts(ylim=(0, 1), **opts)).cols(2)

# %% [markdown]
# Early on (high $T$) most proposals are accepted and the energy wanders; as $T$ falls the
# acceptance drops towards zero and the run settles in one basin. The best state seen is
# kept.

# %%
result = kl.fair(wave, cooling=0.995, rng=1)  # the same run, to its end: run.result()
print(f"original {result.initial_energy:.2f} -> improved {result.energy:.2f} "
      f"({result.n_iterations} iterations, {result.n_evaluations} evaluations)")


def xy(c):
    return c.evaluate(np.linspace(*c.domain, 400))


before, after = xy(wave), xy(result.shape)
ctrl = wave.control_points
(hv.Curve((before[:, 0], before[:, 1]), label="original").opts(color="grey", line_width=3)
 * hv.Curve((after[:, 0], after[:, 1]), label="improved").opts(color="black")
 * hv.Scatter((ctrl[:, 0], ctrl[:, 1])).opts(marker="triangle", size=8, color="black")
 ).opts(width=650, height=280, legend_position="top_left")

# %% [markdown]
# ## Only $k T$ matters
#
# The acceptance test uses $\Delta E / (kT)$, so doubling $k$ and halving $T_0$ gives the
# same run, draw for draw:

# %%
a = kl.fair(wave, cooling=0.99, t0=8.0, k=1.0, rng=3)
b = kl.fair(wave, cooling=0.99, t0=4.0, k=2.0, rng=3)
print(a.energy, b.energy, "identical knots:", np.array_equal(a.free_knots, b.free_knots))

# %% [markdown]
# $k$ is therefore a knob on the energy's scale: a metric measured in other units (radians
# instead of degrees, a length instead of an angle) needs a different $kT$, and
# `t0="auto"` adapts to it.
#
# ## Cooling: speed against quality
#
# Faster cooling (a smaller factor) means fewer iterations and a larger chance of freezing in a
# local minimum. A small sweep (in-process here; notebook 5 runs sweeps on Dask) over the
# cooling factor and five seeds:

# %%
df = kl.sweep({"shape": "wave", "cooling": [0.9, 0.97, 0.99, 0.997]}, seeds=5, workers=0)
summary = df.groupby("cooling").agg(iterations=("iterations", "mean"),
                                    best=("energy", "min"), mean=("energy", "mean"),
                                    spread=("energy", "std"))
summary.round(2)

# %%
hv.Scatter(df, "iterations", ["energy", "cooling"]).opts(
    color="cooling", cmap="viridis", size=8, logx=True, colorbar=True, width=600, height=300,
    title="final energy per run (5 seeds per cooling factor)")

# %% [markdown]
# Slower cooling reaches lower energies, best and mean, at the price of more iterations (the
# iteration count is `log(t_min / t0) / log(cooling)`); the paper's 0.999 takes about 9200
# iterations here. The spread between seeds shows how much one run can be trusted: compare
# it with the gain from cooling more slowly.
#
# ## The start temperature
#
# Too cold a start is close to a greedy descent (it keeps the first basin); a hot start spends
# its first iterations wandering (with `t_min = t0 * 1e-4` it also runs the same number of
# iterations, just at higher temperatures). `t0="auto"` aims at 80 % acceptance of uphill
# moves; the column "initial acceptance" (all proposals of the first chunk) shows what each
# start temperature gives.

# %%
rows = []
for t0 in ("auto", 0.05, 1.0, 50.0):
    for seed in range(4):
        r = kl.fair(wave, cooling=0.99, t0=t0, rng=seed)
        rows.append({"t0": str(t0), "t0 used": r.t0, "seed": seed, "energy": r.energy,
                     "initial acceptance": r.initial_acceptance})
pd.DataFrame(rows).groupby("t0").mean(numeric_only=True)

# %% [markdown]
# ## Patches
#
# The same search works on a patch: the free knots are the interior u knots then the interior
# v knots, and the metric sums the angles between neighbouring facet normals.

# %%
patch = kl.shapes.surface("gauss")
res = kl.fair(patch, cooling=0.97, rng=0)
print(f"Gauss patch: {res.initial_energy:.1f} -> {res.energy:.1f} in {res.n_iterations} "
      f"iterations; knots u {res.shape.knots_u[4:-4]}, v {res.shape.knots_v[4:-4]}")
