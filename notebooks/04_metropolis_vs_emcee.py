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
# # 4. Metropolis against emcee
#
# The fairing paper anneals with **Metropolis** sampling: one chain, one knot moved per
# proposal. **emcee**'s affine-invariant *ensemble* is the alternative: many walkers, each
# proposing a move built from the positions of the others (a stretch towards another walker, a
# differential-evolution jump), so the proposal adapts to the shape of the target without
# tuning a step size. In knotlab both are samplers with the same
# `states(problem, schedule, rng, every, k)` generator, so `kl.fair(..., sampler="emcee")`
# swaps one for the other and everything downstream (traces, dashboard, sweeps) is unchanged.

# %%
import holoviews as hv

import knotlab as kl
from knotlab.experiments.compare import compare_samplers, summarize, trace_quantiles
from knotlab.fairing.ensemble import EnsembleSampler

hv.extension("bokeh")

wave = kl.shapes.curve("wave")

# %% [markdown]
# ## One run each
#
# Same shape, same cooling. An ensemble *iteration* is one step of every walker, so it costs
# `n_walkers` energy evaluations; compare runs by **evaluations**, not iterations.

# %%
for sampler in ("metropolis", "emcee"):
    r = kl.fair(wave, sampler=sampler, cooling=0.99, rng=0)
    print(f"{sampler:10s}: {r.initial_energy:.2f} -> {r.energy:.2f}  "
          f"{r.n_iterations:5d} iterations  {r.n_evaluations:6d} evaluations  "
          f"{r.seconds:.2f} s")

# %% [markdown]
# ## The ensemble's walkers
#
# `EnsembleSampler(n_walkers, moves)`: the default moves are DE (0.8) and DE-snooker (0.2);
# `moves="stretch"` is emcee's classic Goodman-Weare stretch move. Each yielded state carries
# the acceptance fraction and an autocorrelation estimate (a mixing indicator: under annealing
# the chain is not stationary).

# %%
states = list(kl.fair_states(wave, sampler=EnsembleSampler(n_walkers=16, moves="stretch"),
                             cooling=0.99, rng=0, every=50))
s = states[-1]
print(type(s).__name__, "iteration", s.iteration, "evaluations", s.n_evaluations,
      "best", round(s.best_energy, 2), "acceptance", round(s.acceptance, 2))
acc = hv.Curve(([st.n_evaluations for st in states], [st.acceptance for st in states]),
               "evaluations", "acceptance")
best = hv.Curve(([st.n_evaluations for st in states], [st.best_energy for st in states]),
                "evaluations", "best energy")
(acc.opts(width=420, height=240) + best.opts(width=420, height=240))

# %% [markdown]
# ## A fair comparison: equal budgets, several seeds
#
# `compare_samplers` gives every sampler the same start temperature, the same final
# temperature and the same budget of energy evaluations, stretching each schedule so that it
# finishes cooling at the budget; one row per sampler and seed.

# %%
df = compare_samplers(wave, ["metropolis-single", "metropolis-all", "emcee-stretch",
                             "emcee-de+snooker"], seeds=4, budget=4000)
df[["sampler", "seed", "best_energy", "n_evaluations", "seconds"]].round(3)

# %%
summarize(df).round(3)

# %% [markdown]
# `reached` is the fraction of runs that came within 0.5 % of the best energy any run found;
# `median_evaluations_to_within` how many evaluations that took.

# %%
q = trace_quantiles(df.attrs["traces"], n_grid=80)
curves = []
for name, g in q.groupby("sampler", sort=False):
    curves.append(hv.Area(g, "n_evaluations", ["q25", "q75"], label=name).opts(alpha=0.2))
    curves.append(hv.Curve(g, "n_evaluations", "median", label=name))
hv.Overlay(curves).opts(width=650, height=330, legend_position="top_right",
                        title="best energy: median and quartiles over seeds")

# %% [markdown]
# ## Reading the result
#
# * Compare medians and the spread between seeds (`q25`..`q75`), never single runs: one
#   seed can put either sampler ahead.
# * `median_seconds` can differ far more than the energies: a Metropolis step is one compiled
#   energy evaluation, an ensemble step goes through emcee's Python loop (each
#   half-ensemble's energies are one compiled batch call).
# * The move matters as much as the sampler: the stretch move and the differential-evolution
#   moves behave differently on the same problem and budget.
# * Metropolis moving **one knot** at a time uses the structure of the problem (a knot mostly
#   changes the curve near it); the ensemble needs no step size and its moves follow
#   correlations between knots.
#
# The same comparison on a patch (rugby ball, more free knots), with a small budget:

# %%
patch = compare_samplers(kl.shapes.surface("rugby"), ["metropolis-single", "emcee-de+snooker"],
                         seeds=2, budget=1000)
summarize(patch).round(3)
