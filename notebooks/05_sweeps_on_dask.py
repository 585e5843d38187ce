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
# # 5. Parameter sweeps on Dask
#
# How do the cooling factor and the start temperature act together? One run answers nothing
# (annealing is random); a **sweep** runs every combination of parameter values with several
# seeds and collects one tidy row per run. `kl.sweep` runs in-process, on a local process
# pool, or on a **Dask** cluster: here a `LocalCluster` on this machine; the same code runs
# on a cluster of many machines given its scheduler's address
# (`kl.sweep(..., scheduler="tcp://host:8786")`, or `knotlab sweep ... --scheduler ADDR`).

# %%
import tempfile
from pathlib import Path

import holoviews as hv
from distributed import Client, LocalCluster

import knotlab as kl
from knotlab.experiments.sweep import read_results

hv.extension("bokeh")

cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                       dashboard_address=None)
client = Client(cluster)
print(len(client.scheduler_info()["workers"]), "workers")

# %% [markdown]
# ## A grid times seeds
#
# Each run is one Dask task with its own seed, submitted with `pure=False` (Dask would
# otherwise treat two tasks with equal arguments as one). Rows are appended to the CSV file as
# runs finish.

# %%
out = Path(tempfile.mkdtemp()) / "results.csv"
grid = {"shape": "wave", "cooling": [0.95, 0.99, 0.995], "t0": ["auto", 1.0, 10.0]}
df = kl.sweep(grid, seeds=3, client=client, out=out)
print(len(df), "runs;", (df["error"] != "").sum(), "failed")
df.drop(columns=["knots"]).head(6).round(3)

# %% [markdown]
# ## Heat map of the final energy
#
# `kl.sweep_pivot(df, x, y, value)` averages over the seeds (and any parameter not fixed);
# other parameters can be held fixed by keyword.

# %%
pivot = kl.sweep_pivot(df, "cooling", "t0", "energy")
pivot.round(2)

# %%
long = pivot.stack().rename("energy").reset_index()
long["cooling"] = long["cooling"].astype(str)
long["t0"] = long["t0"].astype(str)
hv.HeatMap(long, ["cooling", "t0"], "energy").opts(
    cmap="viridis", colorbar=True, width=450, height=300, tools=["hover"],
    title="mean final energy over 3 seeds") * hv.Labels(long, ["cooling", "t0"],
                                                        "energy").opts(text_color="white")

# %% [markdown]
# The spread between seeds tells whether a difference between cells is real:

# %%
kl.sweep_pivot(df, "cooling", "t0", "energy", agg="std").round(2)

# %% [markdown]
# ## Interrupt and resume
#
# A rerun with the same `out=` file skips every configuration (parameters + seed) already
# there, so an interrupted sweep resumes and an extended grid only runs what is new. Adding a
# fourth cooling factor:

# %%
more = kl.sweep({**grid, "cooling": [0.95, 0.99, 0.995, 0.998]}, seeds=3, client=client,
                out=out)
print(len(more), "rows in the table;", len(read_results(out)), "in the file;",
      "new runs:", len(more) - len(df))

# %% [markdown]
# ## Rows as they finish
#
# `kl.sweep_iter` is the same sweep as a generator: each row arrives as its run finishes
# (already written to `out`), so a live view can update, and stopping early is just not
# asking for more.

# %%
best = float("inf")
for row in kl.sweep_iter({"shape": "wave", "cooling": 0.99, "t0": [0.5, 2.0, 8.0]}, seeds=2,
                         client=client):
    best = min(best, row["energy"])
    print(f"t0={row['t0']:<4} seed={row['seed']}  energy {row['energy']:.2f}  "
          f"best so far {best:.2f}")

# %% [markdown]
# ## A failed run is a row
#
# A value that no run could take (a cooling rate of 2, a negative bound) is refused before
# anything runs. A run that fails only when it runs does not end the sweep; its row carries the
# error. Here `t_min=100` fails because `t0="auto"` picks a lower initial temperature for the
# wave:

# %%
try:
    kl.sweep({"shape": "wave", "cooling": 0.95, "bound": [0.5, -1.0]}, seeds=2, client=client)
except ValueError as exc:
    print("refused:", exc)

bad = kl.sweep({"shape": "wave", "cooling": 0.95, "t_min": [1e-3, 100.0]}, seeds=2,
               client=client)
bad[["t_min", "seed", "energy", "error"]]

# %% [markdown]
# ## Sweeping a fit
#
# `task="fit"` sweeps the free-knot fit instead (`data` is "titanium", "w_form" or a CSV
# path); the value column is then `rss`.

# %%
fits = kl.sweep({"data": "titanium", "n_knots": [3, 4, 5, 6], "rational": [False, True],
                 "n_starts": 4}, task="fit", seeds=2, client=client)
kl.sweep_pivot(fits, "n_knots", "rational", "rss", agg="min")

# %%
client.close()
cluster.close()
