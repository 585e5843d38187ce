"""Parameter sweeps: grid -> tidy table, local pools, Dask, resume, pivot."""

from __future__ import annotations

import contextlib
import json
import os
import sys

import distributed
import numpy as np
import pandas as pd
import pytest

import knotlab as kl
from knotlab import cli
from knotlab.experiments.sweep import RESULT_COLUMNS, read_results, sweep, sweep_iter, sweep_pivot

from _sweep_tasks import (  # isort: skip
    CALLS,
    LIMIT,
    standin,
    standin_dies,
    standin_interrupt_after,
    standin_pid,
)

sweep_module = sys.modules["knotlab.experiments.sweep"]


@pytest.fixture(autouse=True)
def _clear():
    CALLS.clear()


def test_exported():
    assert kl.sweep is sweep and kl.sweep_pivot is sweep_pivot and kl.sweep_iter is sweep_iter


def test_one_row_per_configuration_and_seed():
    df = sweep({"a": [1, 2, 3], "b": ["x", "auto"]}, task=standin, seeds=4, workers=0)
    assert len(df) == 3 * 2 * 4 == len(CALLS)
    assert list(df.columns) == ["a", "b", "seed", *RESULT_COLUMNS["fair"]]
    assert not df.duplicated(["a", "b", "seed"]).any()
    assert (df["error"] == "").all()
    # different seeds -> different energies; same seed -> same energy for every (a, b) offset
    e = df[(df.a == 1) & (df.b == "x")]["energy"].to_numpy()
    assert len(np.unique(e)) == 4
    knots = json.loads(df["knots"].iloc[0])
    assert len(knots) == 3
    assert (df["seconds"] >= 0).all()


@pytest.mark.parametrize("delay", [0.0, 0.1])
def test_default_moves_to_a_pool_only_when_worth_it(monkeypatch, delay):
    monkeypatch.setattr(sweep_module, "_POOL_WORTH", 0.5)
    df = sweep({"a": [1.0, 2.0, 3.0, 4.0], "delay": delay}, task=standin_pid, seeds=2)
    pids = df["energy"].astype(int)
    assert len(df) == 8 and (df["error"] == "").all()
    if delay == 0.0:  # cheap runs: all here
        assert set(pids) == {os.getpid()}
    else:  # 6 remaining runs x 0.1 s > 0.5 s: the rest went to worker processes
        assert (pids == os.getpid()).sum() == 2 and pids.nunique() > 1


def test_failed_run_is_a_row_with_its_error():
    df = sweep({"a": 1.0, "fail": [False, True]}, task=standin, seeds=2, workers=0)
    assert len(df) == 4
    failed = df[df["fail"]]
    assert (failed["error"] == "RuntimeError: boom").all()
    assert failed["energy"].isna().all()
    assert (df[~df["fail"]]["error"] == "").all()


def test_process_pool_matches_in_process(tmp_path):
    grid = {"a": [1.0, 2.0], "b": ["x", "y"]}
    local = sweep(grid, task=standin, seeds=3, workers=0)
    pooled = sweep(grid, task=standin, seeds=3, workers=2, out=tmp_path / "r.csv")
    key = ["a", "b", "seed"]
    m = local.merge(pooled, on=key, suffixes=("_l", "_p"))
    assert len(m) == len(local) == len(pooled) == 12
    np.testing.assert_array_equal(m["energy_l"].to_numpy(), m["energy_p"].to_numpy())


def test_dask_local_cluster_two_workers():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        assert len(client.scheduler_info()["workers"]) == 2
        df = sweep({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin, seeds=5, client=client)
        real = sweep({"shape": "wave", "cooling": [0.9, 0.95], "t_min": 1e-3}, seeds=3,
                     client=client)
        by_address = sweep({"a": [1.0, 2.0], "b": "x"}, task=standin, seeds=2,
                           scheduler=cluster.scheduler_address)
    assert len(by_address) == 4 and (by_address["error"] == "").all()
    assert len(real) == 6 and (real["error"] == "").all(), real["error"].tolist()
    for _, g in real.groupby("cooling"):
        assert g["energy"].nunique() == 3 and g["knots"].nunique() == 3
    assert len(df) == 15
    assert not df.duplicated(["a", "seed"]).any()
    for _, g in df.groupby("a"):
        assert g["energy"].nunique() == 5  # pure=False and one seed per task: no merging
    # the same seeds give the same results as a local run
    local = sweep({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin, seeds=5, workers=0)
    m = local.merge(df, on=["a", "seed"])
    np.testing.assert_array_equal(m["energy_x"].to_numpy(), m["energy_y"].to_numpy())


def test_rerun_skips_finished_configurations(tmp_path):
    out = tmp_path / "results.csv"
    part = sweep({"a": [1, 2], "b": "x"}, task=standin, seeds=3, out=out, workers=0)
    assert len(part) == len(CALLS) == 6
    CALLS.clear()
    full = sweep({"a": [1, 2, 3], "b": "x"}, task=standin, seeds=3, out=out, workers=0)
    assert len(CALLS) == 3  # only a=3 ran
    assert {c[0] for c in CALLS} == {3}
    assert len(full) == 9
    assert full[["a", "seed"]].values.tolist() == [[a, s] for a in (1, 2, 3) for s in range(3)]
    assert len(pd.read_csv(out)) == 9
    # the finished rows are the same values as before
    m = part.merge(full, on=["a", "b", "seed"])
    np.testing.assert_array_equal(m["energy_x"].to_numpy(), m["energy_y"].to_numpy())
    CALLS.clear()
    again = sweep({"a": [1, 2, 3], "b": "x"}, task=standin, seeds=3, out=out, workers=0)
    assert CALLS == [] and len(again) == 9


def test_interrupted_sweep_keeps_rows_and_resumes(tmp_path):
    out = tmp_path / "results.csv"
    grid = {"a": [1.0, 2.0, 3.0], "b": "x"}
    LIMIT[0] = 4
    with pytest.raises(KeyboardInterrupt):
        sweep(grid, task=standin_interrupt_after, seeds=2, out=out, workers=0)
    LIMIT[0] = 10**6
    kept = pd.read_csv(out)
    assert len(kept) == 4  # the rows that finished before the interrupt are on disk
    # a kill mid-write leaves a partial line: it is dropped, the rest is kept
    with open(out, "a") as f:
        f.write("3.0,x,4,1.2")
    CALLS.clear()
    df = sweep(grid, task=standin_interrupt_after, seeds=2, out=out, workers=0)
    assert len(CALLS) == 2 and len(df) == 6
    assert not df.duplicated(["a", "seed"]).any()


def test_lost_worker_rows_are_not_persisted(tmp_path):
    out = tmp_path / "r.csv"
    df = sweep({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin_dies, seeds=2, out=out,
               workers=2)
    assert len(df) == 6
    lost = df[df["error"].str.startswith("worker lost")]
    assert len(lost) >= 2 and set(lost["a"]) >= {3.0}
    on_disk = read_results(out)
    assert not on_disk["error"].str.startswith("worker lost").any()
    assert len(on_disk) == 6 - len(lost)
    CALLS.clear()
    again = sweep({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin, seeds=2, out=out, workers=0)
    assert len(CALLS) == len(lost) and (again["error"] == "").all()


def test_sweep_iter_streams_rows_and_stops_early(tmp_path):
    out = tmp_path / "r.csv"
    with pytest.raises(TypeError, match="cooling must be a number, got 'fast'"):
        sweep_iter({"cooling": "fast"}, task="fair")  # checked at the call, not at next()
    rows = sweep_iter({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin, seeds=2, out=out,
                      workers=0)
    first = next(rows)
    assert first["a"] == 1.0 and first["seed"] == 0 and first["error"] == ""
    assert len(read_results(out)) == 1  # written before it was yielded
    second = next(rows)
    rows.close()  # a stop is just not asking for more
    assert len(CALLS) == 2 and second["seed"] == 1
    assert len(read_results(out)) == 2
    # the rest runs on the next call; the two finished rows are not run again
    CALLS.clear()
    rest = list(sweep_iter({"a": [1.0, 2.0, 3.0], "b": "x"}, task=standin, seeds=2, out=out,
                           workers=0))
    assert len(rest) == len(CALLS) == 4 and len(read_results(out)) == 6


def test_sweep_iter_close_cancels_pool_runs(tmp_path):
    out = tmp_path / "r.csv"
    rows = sweep_iter({"a": [float(i) for i in range(12)], "delay": 0.2}, task=standin_pid,
                      seeds=1, out=out, workers=2)
    got = [next(rows), next(rows)]
    rows.close()
    assert len(got) == 2 and len(read_results(out)) == 2


def test_failed_rows_are_kept_unless_retried(tmp_path):
    out = tmp_path / "r.csv"
    sweep({"a": 1.0, "fail": True}, task=standin, seeds=2, out=out, workers=0)
    CALLS.clear()
    df = sweep({"a": 1.0, "fail": True}, task=standin, seeds=2, out=out, workers=0)
    assert CALLS == [] and (df["error"] != "").all()
    df = sweep({"a": 1.0, "fail": True}, task=standin, seeds=2, out=out, workers=0,
                  retry_failed=True)
    assert len(CALLS) == 2 and len(df) == 2  # the retried rows replace the old ones


def test_out_of_another_sweep_is_refused(tmp_path):
    out = tmp_path / "r.csv"
    sweep({"a": 1.0}, task=standin, seeds=1, out=out, workers=0)
    with pytest.raises(ValueError, match="another sweep"):
        sweep({"a": 1.0, "b": "x"}, task=standin, seeds=1, out=out, workers=0)


@pytest.mark.parametrize(
    ("grid", "task", "match"),
    [({"shape": "nosuch"}, "fair", "shape"), ({"shape": "wave", "sampler": "gibbs"}, "fair",
                                                "sampler"),
     ({"metric": "beauty"}, "fair", "metric"), ({"data": "no/such.csv"}, "fit", "data")],
)
def test_unknown_names_fail_before_running(grid, task, match):
    with pytest.raises(ValueError, match=match):
        sweep(grid, task=task, workers=0)


@pytest.mark.parametrize(
    ("grid", "task", "match"),
    [({"shape": "wave", "coolng": [0.99, 0.999]}, "fair",
      r"unknown fair setting\(s\) 'coolng'; valid: blocks, bound, closed, cooling, dt"),
     ({"nknots": 5}, "fit", r"unknown fit setting\(s\) 'nknots'; valid: .*n_knots"),
     ({"n_knots": 5, "rng": 3}, "fit", "'rng'")],
)
def test_misspelled_settings_fail_before_any_run(tmp_path, grid, task, match):
    out = tmp_path / "r.csv"
    with pytest.raises(ValueError, match=match):
        sweep(grid, task=task, workers=0, out=out)
    assert not out.exists()


@pytest.mark.parametrize(
    ("grid", "match"),
    [({"shape": "wave", "cooling": [0.99, 2.0]}, r"cooling must lie in \(0, 1\), got 2.0"),
     ({"shape": "wave", "bound": [0.5, 0.0]}, "bound must be > 0"),
     ({"shape": "wave", "t0": [1.0], "t_min": [5.0]}, "t_min"),
     ({"shape": "wave", "sampler": "emcee", "sweeps": [1, 3]}, "sweeps=3 applies")],
)
def test_impossible_settings_fail_before_any_run(grid, match, tmp_path):
    """A value no run could take is the caller's error, not a column of failed rows."""
    out = tmp_path / "r.csv"
    with pytest.raises(ValueError, match=match):
        sweep(grid, task="fair", workers=0, out=out)
    assert not out.exists()


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"grid": {"a": []}}, "empty"),
        ({"grid": {"seed": [1]}}, "seed"),
        ({"grid": {"a": 1}, "seeds": 0}, "seeds"),
        ({"grid": {"a": 1}, "seeds": [1, 1]}, "distinct"),
        ({"grid": {"a": 1}, "workers": -1}, "workers"),
        ({"grid": {"a": 1}, "task": "paint"}, "task"),
        ({"grid": {"a": 1}, "workers": 2, "scheduler": "tcp://x:1"}, "at most one"),
    ],
)
def test_bad_input(kwargs, match):
    kwargs.setdefault("task", standin)
    with pytest.raises(ValueError, match=match):
        sweep(**kwargs)


@pytest.mark.parametrize(
    ("grid", "task", "exc", "match"),
    [
        ({"cooling": ["fast"]}, "fair", TypeError, "cooling must be a number, got 'fast'"),
        ({"t0": [-1.0]}, "fair", ValueError, "t0 must be > 0"),
        ({"t0": ["hot"]}, "fair", ValueError, "t0 must be 'auto' or a number"),
        ({"n_knots": [3, 2.5]}, "fit", TypeError, "n_knots must be an integer"),
        ({"n_knots": ["many"]}, "fit", ValueError, "n_knots must be an integer"),
        ({"n_knots": 3, "degree": [3, 0]}, "fit", ValueError, "degree"),
        ({"n_knots": 3, "eps": [1e-3, 0.9]}, "fit", ValueError,
         r"eps must lie in \[0, 0.5\), got 0.9"),
    ],
)
def test_settings_are_checked_by_the_tasks_own_checks(grid, task, exc, match):
    """The message is the one fair()/fit() give (their check_settings), plus the config."""
    with pytest.raises(exc, match=match) as info:
        sweep_iter(grid, task=task)
    assert "in the configuration" in str(info.value)


def test_what_fit_accepts_the_sweep_accepts():
    """n_knots="auto" is a fit setting: a fit sweep takes it (it was refused)."""
    rows = sweep_iter({"n_knots": ["auto", 3]}, task="fit", workers=0)
    rows.close()
    rows = sweep_iter({"data": "w_form", "n": 30, "noise": 0.05, "n_knots": [2]},
                      task="fit", workers=0)  # W-form's own options are no fit settings
    rows.close()


def test_a_callable_task_checks_its_own_arguments():
    """No sweep-side type tables: a callable may take any value under any name."""
    df = sweep({"cooling": ["fast", "slow"], "n_knots": 2.5},
               task=lambda rng=None, cooling="", n_knots=0: {"energy": len(cooling) + n_knots},
               seeds=1, workers=0)
    assert df["energy"].tolist() == [6.5, 6.5] and (df["error"] == "").all()


def test_a_schedule_past_max_iterations_is_refused():
    """cooling 1 - 1e-16 plans 8e16 iterations: fair's check_settings refuses it (the
    max_iterations bound of the fairing settings), so the sweep does before any run."""
    with pytest.raises(ValueError, match="max_iterations"):
        sweep_iter({"shape": "wave", "cooling": [0.99, 0.9999999999999999]}, task="fair")


def test_pivot_over_two_parameters():
    df = sweep({"a": [1.0, 2.0], "b": ["x", "auto"], "c": [0.5, 1.5]},
                  task=lambda rng=None, a=1, b="x", c=0: {"energy": a * 10 + c + (b == "x")},
                  seeds=2, workers=0)
    p = sweep_pivot(df, "a", "b", c=0.5)
    assert p.shape == (2, 2)
    assert list(p.columns) == [1.0, 2.0] and list(p.index) == ["auto", "x"]
    assert p.loc["x", 2.0] == 21.5 and p.loc["auto", 1.0] == 10.5
    # unfixed parameters are averaged
    assert sweep_pivot(df, "a", "b").loc["auto", 1.0] == 11.0
    with pytest.raises(ValueError, match="column"):
        sweep_pivot(df, "a", "nope")


def test_pivot_mixed_t0_column_from_file(tmp_path):
    out = tmp_path / "r.csv"
    sweep({"t0": ["auto", 1.0, 10.0], "a": [1.0, 2.0]},
             task=lambda rng=None, t0=0, a=0: {"energy": a + (0 if t0 == "auto" else t0)},
             seeds=1, workers=0, out=out)
    df = read_results(out)
    p = sweep_pivot(df, "t0", "a")
    assert list(p.columns) == [1.0, 10.0, "auto"]
    assert p.loc[2.0, 10.0] == 12.0 and p.loc[1.0, "auto"] == 1.0
    assert sweep_pivot(df, "a", "seed", t0="auto").loc[0, 2.0] == 2.0


def test_fair_sweep_different_seeds_differ():
    df = sweep({"shape": "wave", "cooling": [0.9], "t_min": 1e-3}, seeds=3, workers=0)
    assert (df["error"] == "").all(), df["error"].tolist()
    assert df["energy"].nunique() == 3
    assert (df["energy"] <= df["initial_energy"] + 1e-12).all()
    assert (df["evaluations"] > 0).all()


def test_cli_sweep(tmp_path, capsys):
    out = tmp_path / "r.csv"
    rc = cli.main(["sweep", "--shape", "wave", "--cooling", "0.9,0.95", "--t-min", "1e-3",
                   "--seeds", "2", "--workers", "0", "--out", str(out)])
    assert rc == 0
    df = read_results(out)
    assert len(df) == 4 and (df["error"] == "").all()


@pytest.mark.parametrize(
    "argv",
    [
        ["sweep", "--cooling", "abc", "--out", "x.csv"],
        ["sweep", "--seeds", "0", "--out", "x.csv"],
        ["sweep", "--set", "novalue", "--out", "x.csv"],
        ["sweep", "--shape", "wave"],
        ["sweep", "--shape", "nosuch", "--out", "x.csv"],
    ],
)
def test_cli_bad_input_exit_2(argv, tmp_path, capsys):
    os.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(cli.main(argv))
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "error" in err


# --------------------------------------------------------------------------------------------
# resuming a results file: a partial last row is rerun, a garbage row is refused
# --------------------------------------------------------------------------------------------

_GRID4 = {"a": [1.0, 2.0], "b": "x"}  # 2 configurations x 2 seeds = 4 runs


def _cut_last_row(out, inside):
    """Cut the file's last row as a killed write would: inside a number or the knots."""
    text = out.read_text()
    head, last = text[:-1].rsplit("\n", 1)
    cut = last.index('"[') + 5 if inside == "knots" else last.index(",", last.index(",") + 1) + 4
    out.write_text(head + "\n" + last[:cut])
    return last


@pytest.mark.parametrize("inside", ["number", "knots"])
def test_a_partial_last_row_is_rerun(tmp_path, inside):
    out = tmp_path / "r.csv"
    full = sweep(_GRID4, task=standin, seeds=2, out=out, workers=0)
    last = _cut_last_row(out, inside)
    assert not out.read_text().endswith("\n")
    assert len(read_results(out)) == 3  # the cut row is no row (and no parse error)
    CALLS.clear()
    again = sweep(_GRID4, task=standin, seeds=2, out=out, workers=0)
    assert len(CALLS) == 1 and len(again) == 4  # the cut row ran again ...
    lines = out.read_text().splitlines()
    assert len(lines) == 5 and lines[-1].split(",")[:3] == last.split(",")[:3]  # ... once
    np.testing.assert_array_equal(again["energy"].to_numpy(), full["energy"].to_numpy())


@pytest.mark.parametrize("inside", ["number", "knots"])
def test_cli_resume_of_a_partial_last_row(tmp_path, capsys, inside):
    out = tmp_path / "r.csv"
    argv = ["sweep", "--shape", "wave", "--cooling", "0.5,0.6", "--seeds", "2", "--workers",
            "0", "--quiet", "--out", str(out)]
    assert cli.main(argv) == 0
    _cut_last_row(out, inside)
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert capsys.readouterr().out.startswith("4 runs (0 failed)")
    df = read_results(out)
    assert len(df) == 4 and (df["error"] == "").all()
    assert len(out.read_text().splitlines()) == 5


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda f: f.replace(",x,1,", ",x,garbage,", 1), "line 3: seed must be an integer"),
        (lambda f: f.replace(",x,1,", ",x,-1,", 1), "line 3: seed must be an integer"),
        (lambda f: f.replace(",x,1,", ",x,1,oops,", 1), "line 3: 11 fields, the header has 10"),
        (lambda f: f.replace("\n2.0,x,0,", "\n2.0,x,0,lots", 1), "line 4: energy must be a"),
        (lambda f: f.replace('"[', '"[{', 1), "line 2: knots must be a JSON list"),
        (lambda f: f + 'garbage,"unterminated\n', "line 6"),
    ],
)
def test_a_garbage_row_is_refused_naming_its_line(tmp_path, edit, match):
    out = tmp_path / "r.csv"
    sweep(_GRID4, task=standin, seeds=2, out=out, workers=0)
    out.write_text(edit(out.read_text()))
    CALLS.clear()
    with pytest.raises(ValueError, match=match):
        sweep(_GRID4, task=standin, seeds=2, out=out, workers=0)
    with pytest.raises(ValueError, match=match):
        read_results(out)
    assert CALLS == []


def test_every_row_stays_one_line(tmp_path):
    with pytest.raises(ValueError, match="line break"):
        sweep({"b": ["x\ny", "z"]}, task=standin, seeds=1, workers=0)
    out = tmp_path / "r.csv"  # a task's row the file could not give back is a failed row
    df = sweep({"a": [1.0, 2.0]}, task=_odd_rows, seeds=1, out=out, workers=0)
    assert df["error"].tolist() == [
        "TypeError: the task returned initial_energy='a\\nb', not a number",
        "TypeError: the task returned knots='1, 2', not numbers"]
    assert out.read_text().count("\n") == 3
    assert read_results(out)["error"].tolist() == df["error"].tolist()


def _odd_rows(rng=None, a=0):
    if a == 1.0:
        return {"energy": a, "initial_energy": "a\nb"}
    return {"energy": a, "knots": "1, 2"}


# --------------------------------------------------------------------------------------------
# a scheduler out of reach, a killed sweep
# --------------------------------------------------------------------------------------------


def test_a_scheduler_out_of_reach_fails_fast_and_leaves_nothing(tmp_path, monkeypatch, capsys):
    assert sweep_module.CONNECT_TIMEOUT <= 5  # Dask's own default waits 30 s
    monkeypatch.setattr(sweep_module, "CONNECT_TIMEOUT", 0.5)
    out = tmp_path / "r.csv"
    rc = cli.main(["sweep", "--shape", "wave", "--cooling", "0.5", "--out", str(out),
                   "--scheduler", "tcp://127.0.0.1:1"])  # no --quiet: no progress bar either
    out_, err = capsys.readouterr()
    assert rc == 2 and out_ == "" and err.count("\n") == 1
    assert "cannot reach the Dask scheduler 'tcp://127.0.0.1:1' within 0.5 s" in err
    assert "after 0.5 s" in err  # Dask's own words: the timeout was passed to the client
    assert list(tmp_path.iterdir()) == []  # no header-only file


def test_an_unwritable_out_is_refused_before_any_run(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    for out, match in ((blocker / "r.csv", "not found"), (tmp_path, "is a directory")):
        with pytest.raises(OSError, match=match):
            sweep({"a": 1.0}, task=standin, seeds=1, out=out, workers=0)
    assert CALLS == []


def test_pool_workers_exit_with_a_killed_sweep(tmp_path):
    """SIGKILL runs no cleanup: the workers (and multiprocessing's resource tracker, alive
    while a worker holds its pipe) must notice their parent is gone and exit."""
    import signal
    import subprocess
    import time

    import psutil

    out = tmp_path / "r.csv"
    p = subprocess.Popen([sys.executable, "-m", "knotlab", "sweep", "--shape", "wave",
                          "--cooling", "0.99999", "--seeds", "6", "--workers", "2", "--quiet",
                          "--out", str(out)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL)  # no pipe an orphan could hold open
    children: list = []
    try:
        parent = psutil.Process(p.pid)
        deadline = time.monotonic() + 120
        workers: list = []
        while len(workers) < 2 and time.monotonic() < deadline and p.poll() is None:
            time.sleep(0.2)
            workers = [c for c in parent.children(recursive=True)
                       if "spawn_main" in " ".join(c.cmdline())]
        assert len(workers) == 2, "the pool never started"
        children = parent.children(recursive=True)  # the workers and the resource tracker
        assert any("resource_tracker" in " ".join(c.cmdline()) for c in children)
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
        _, alive = psutil.wait_procs(children, timeout=30)
        alive = [c for c in alive if c.is_running() and c.status() != psutil.STATUS_ZOMBIE]
        assert alive == [], [" ".join(c.cmdline()) for c in alive]
    finally:
        for proc in [p, *children]:  # on a failure, end what this test started
            with contextlib.suppress(Exception):
                proc.kill()
        p.wait(timeout=30)
