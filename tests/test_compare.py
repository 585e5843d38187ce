"""Tests of :mod:`knotlab.experiments.compare`: Metropolis against emcee at an equal evaluation
budget."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import knotlab as kl
from knotlab.experiments.compare import compare_samplers, summarize, trace_quantiles, traces_frame
from knotlab.fairing.anneal import Metropolis
from knotlab.fairing.ensemble import EnsembleSampler

BUDGET = 800
WITHIN = "evaluations_to_within_0.5%_of_best_known"
IMPROVED = "evaluations_to_95%_of_improvement"


@pytest.fixture(scope="module")
def table():
    samplers = ("metropolis-single", "metropolis-all", "emcee-stretch", "emcee-de+snooker")
    return compare_samplers("gauss", samplers, seeds=[3, 4, 5], budget=BUDGET, n_points=40)


def test_one_row_per_sampler_and_seed(table):
    df = table
    assert isinstance(df, pd.DataFrame)
    assert len(df) == 4 * 3
    assert df.groupby(["sampler", "seed"]).size().eq(1).all()
    assert list(df["sampler"].unique()) == [
        "metropolis-single",
        "metropolis-all",
        "emcee-stretch",
        "emcee-de+snooker",
    ]
    assert list(df.columns[:7]) == [
        "sampler",
        "seed",
        "best_energy",
        WITHIN,
        IMPROVED,
        "n_evaluations",
        "seconds",
    ]
    assert (df["n_evaluations"] <= BUDGET).all()
    # every sampler spends (nearly) the whole budget: Metropolis' schedule is stretched
    assert (df["n_evaluations"] >= 0.9 * BUDGET).all()
    assert (df["seconds"] > 0).all()
    ref = df["best_energy"].min()
    assert (df["best_known"] == ref).all()
    assert (df["gap_percent"] >= 0).all() and (df["gap_percent"] == 0).any()
    assert (df["best_energy"] < df["initial_energy"]).all()
    hit = df[WITHIN].dropna()
    assert (hit <= df.loc[hit.index, "n_evaluations"]).all()
    assert df.loc[df["gap_percent"] <= 0.5, WITHIN].notna().all()
    # 95 % of the improvement from the initial energy to the best known
    improved = ref + 0.05 * (df["initial_energy"] - ref)
    assert df.loc[df["best_energy"] <= improved, IMPROVED].notna().all()
    assert df.loc[df["best_energy"] > improved, IMPROVED].isna().all()
    for label, runs in df.attrs["traces"].items():
        for tr, n in zip(runs, df.loc[df["sampler"] == label, IMPROVED], strict=True):
            if np.isfinite(n):
                i = int(np.flatnonzero(tr["n_evaluations"] == n)[0])
                assert tr["best_energy"][i] <= improved.iloc[0]
                assert i == 0 or tr["best_energy"][i - 1] > improved.iloc[0]


def test_traces_match_table(table):
    traces = table.attrs["traces"]
    assert list(traces) == list(table["sampler"].unique())
    for label, runs in traces.items():
        rows = table[table["sampler"] == label]
        assert len(runs) == len(rows)
        for tr, (_, row) in zip(runs, rows.iterrows(), strict=True):
            n = len(tr["n_evaluations"])
            assert n >= 10
            assert all(len(v) == n for v in tr.values())
            assert np.all(np.diff(tr["n_evaluations"]) > 0)
            assert np.all(np.diff(tr["best_energy"]) <= 0)
            assert tr["best_energy"][-1] == row["best_energy"]
            assert tr["n_evaluations"][-1] == row["n_evaluations"]
            assert np.all(tr["best_energy"] <= tr["energy"] + 1e-12)


def test_same_seeds_same_table():
    args = ("gauss", ("metropolis", "emcee"), [1, 2], 400)
    a = compare_samplers(*args, n_points=20)
    b = compare_samplers(*args, n_points=20)
    cols = [c for c in a.columns if c != "seconds"]
    pd.testing.assert_frame_equal(a[cols], b[cols])


def test_quantiles_and_summary(table):
    q = trace_quantiles(table.attrs["traces"], n_grid=30)
    assert len(q) == 4 * 30
    ok = q.dropna()
    assert (ok["q25"] <= ok["median"]).all() and (ok["median"] <= ok["q75"]).all()
    for _, g in q[q["n_runs"] == 3].groupby("sampler"):  # all runs present: never rises
        assert np.all(np.diff(g["median"].to_numpy()) <= 1e-12)
    last = q.groupby("sampler").tail(1).set_index("sampler")
    med = table.groupby("sampler")["best_energy"].median()
    assert np.allclose(last.loc[med.index, "median"], med)

    s = summarize(table)
    assert list(s.index) == list(table["sampler"].unique())
    assert s["runs"].eq(3).all()
    assert s["rank"].min() == 1
    assert s.loc[s["rank"] == 1, "median"].iloc[0] == s["median"].min()
    assert ((s["reached"] >= 0) & (s["reached"] <= 1)).all()

    long = traces_frame(table.attrs["traces"], seeds=[3, 4, 5])
    assert set(long["run"]) == {3, 4, 5}
    assert len(long) == sum(len(tr["n_evaluations"]) for r in table.attrs["traces"].values()
                            for tr in r)


def test_custom_samplers_and_shape_object():
    shape = kl.shapes.curve("gauss")
    df = compare_samplers(
        shape,
        {"small-step": Metropolis(step=0.05), "emcee-16": EnsembleSampler(16, "de")},
        seeds=1,
        budget=300,
        n_points=10,
        best_known=0.0 + 1.0,  # lower than any run: nothing comes within 0.5 %
    )
    assert list(df["sampler"]) == ["small-step", "emcee-16"]
    assert df["best_known"].eq(1.0).all()
    assert df[WITHIN].isna().all()
    # emcee with 16 walkers spends whole steps of 16 evaluations
    assert df.loc[1, "n_evaluations"] % 16 == 0


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"samplers": ("metropolis", "hmc")}, ValueError, "unknown sampler 'hmc'"),
        ({"samplers": ()}, ValueError, "samplers must not be empty"),
        ({"samplers": (3,)}, TypeError, "samplers entries"),
        ({"samplers": {"x": object()}}, TypeError, "no .states"),
        ({"seeds": []}, ValueError, "seeds"),
        ({"budget": 5}, ValueError, "budget"),
        ({"budget": 100.0}, TypeError, "budget"),
        ({"t0": "hot"}, ValueError, "t0"),
        ({"tolerance": 1.5}, ValueError, "tolerance"),
    ],
)
def test_bad_arguments(kwargs, exc, match):
    args = {"samplers": ("metropolis",), "seeds": [0], "budget": 100} | kwargs
    with pytest.raises(exc, match=match):
        compare_samplers("gauss", **args)
