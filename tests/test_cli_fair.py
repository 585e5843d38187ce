"""`knotlab fair`: the readable table, --json, --table, and exit status 2 on bad input."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import pytest

import knotlab as kl
from knotlab import cli, shapes


def run(capsys, *argv):
    code = cli.main(["fair", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_is_one_object_with_the_contract_fields(capsys):
    code, out, err = run(capsys, "--shape", "gauss", "--seed", "3", "--cooling", "0.99",
                         "--json")
    assert code == 0 and err == ""
    lines = out.strip().splitlines()
    assert len(lines) == 1
    d = json.loads(lines[0])
    for key in ("initial_energy", "energy", "iterations", "evaluations", "knots", "seconds"):
        assert key in d
    res = kl.fair(shapes.curve("gauss"), rng=3, cooling=0.99)
    assert d["energy"] == res.energy and d["initial_energy"] == res.initial_energy
    assert d["knots"] == res.free_knots.tolist() and d["iterations"] == res.n_iterations
    assert d["evaluations"] == res.n_evaluations and d["seconds"] > 0


def test_readable_output_and_options(capsys):
    code, out, _ = run(capsys, "--shape", "gauss", "--kind", "surface", "--cooling", "0.9",
                       "--t0", "5", "--t-min", "0.5", "--bound", "0.3", "--k", "2",
                       "--metric", "length")
    assert code == 0
    assert "surface gauss" in out and "iterations" in out and "knots" in out
    # 5 * 0.9**21 >= 0.5 > 5 * 0.9**22: 22 temperature steps
    assert re.search(r"^iterations\s+22$", out, re.MULTILINE)
    code, out, _ = run(capsys, "--shape", "wave", "--metric", "distance", "--point", "3,0.5",
                       "--cooling", "0.9", "--json")
    assert code == 0 and json.loads(out)["energy"] >= 0


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["--shape", "spiral"], "valid curves: wave"),
        (["--metric", "wiggle"], "valid metrics: curvature"),
        (["--sampler", "gibbs"], "valid samplers: metropolis, emcee"),
        (["--cooling", "1.5"], "cooling must lie in (0, 1)"),
        (["--t0", "-1"], "t0 must be > 0"),
        (["--t0", "warm"], "--t0 must be 'auto' or a number"),
        (["--t0", "1", "--t-min", "2"], "t_min must satisfy"),
        (["--bound", "0"], "bound must be > 0"),
        (["--metric", "distance"], "needs point"),
        (["--metric", "distance", "--point", "a,b"], "--point must be numbers"),
        (["--cooling", "fast"], "invalid float value"),
        (["--cooling", "0.9999999999999999"], "from t0 to its default t_min = t0 * 1e-4 at "
         "cooling 0.9999999999999999 has 8.3e+16 iterations, more than max_iterations=10000000"),
        (["--cooling", "0.9999", "--max-iterations", "1000"], "9.21e+04 iterations, more than "
         "max_iterations=1000"),
        (["--max-iterations", "0"], "max_iterations must be >= 1, got 0"),
    ],
)
def test_bad_input_exits_2_with_one_line(capsys, argv, needle):
    with pytest.raises(SystemExit) as exc:  # argparse errors exit directly
        code = cli.main(["fair", *argv])
        raise SystemExit(code)
    out, err = capsys.readouterr()
    assert exc.value.code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err


def test_max_iterations_is_passed_on(capsys):
    code, out, _ = run(capsys, "--shape", "gauss", "--cooling", "0.99", "--max-iterations",
                       "917", "--json")
    assert code == 0 and json.loads(out)["iterations"] == 917  # exactly the limit: allowed
    with pytest.raises(SystemExit) as exc:
        raise SystemExit(cli.main(["fair", "--shape", "gauss", "--cooling", "0.99",
                                   "--max-iterations", "916"]))
    assert exc.value.code == 2 and "917 iterations, more than max_iterations=916" in \
        capsys.readouterr().err


def test_the_real_command_exits_2_without_traceback():
    p = subprocess.run([sys.executable, "-m", "knotlab", "fair", "--shape", "nope"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 2 and p.stdout == ""
    assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
    assert "unknown shape 'nope'" in p.stderr


def test_table_json_rows_are_direct_fair_calls(capsys):
    code, out, err = run(capsys, "--table", "--seed", "4", "--cooling", "0.9", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert d["seed"] == 4 and d["settings"]["cooling"] == 0.9
    rows = d["rows"]
    assert [(r["kind"], r["name"]) for r in rows] == [
        *(("curve", n) for n in shapes.CURVES), *(("surface", n) for n in shapes.SURFACES)]
    for r in rows:
        make = shapes.curve if r["kind"] == "curve" else shapes.surface
        res = kl.fair(make(r["name"]), rng=4, cooling=0.9)
        assert r["energy"] == res.energy and r["initial_energy"] == res.initial_energy
        assert r["iterations"] == res.n_iterations and r["evaluations"] == res.n_evaluations
        assert r["knots"] == res.free_knots.tolist()


@pytest.mark.parametrize(("argv", "needle"), [
    (["--table", "--shape", "wave"], "drop --shape"),
    (["--table", "--metric", "length"], "drop --metric"),
    (["--table", "--cooling", "2"], "cooling must lie in (0, 1)"),
])
def test_table_bad_flags_exit_2(capsys, argv, needle):
    code, out, err = run(capsys, *argv)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and needle in err
