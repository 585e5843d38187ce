"""``knotlab fit``: output, JSON, plot, and bad input (exit 2, one line, no traceback)."""

from __future__ import annotations

import json
import shutil
from importlib import resources

import numpy as np
import pytest

import knotlab as kl
from knotlab.cli import main

TITANIUM = str(resources.files("knotlab").joinpath("datasets/titanium.csv"))


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_fit_json_titanium_bspline(capsys):
    code, out, err = _run(capsys, "fit", TITANIUM, "--knots", "5", "--bspline", "--json")
    assert code == 0 and err == ""
    d = json.loads(out)
    assert {"rss", "knots", "weights", "control_points", "seconds"} <= set(d)
    assert d["rss"] <= 0.00773
    assert len(d["knots"]) == 5 and len(d["weights"]) == len(d["control_points"]) == 9
    assert d["weights"] == [1.0] * 9
    # the shared vocabulary: "evaluations" and "iterations", as in fair --json
    assert "n_evaluations" not in d
    x, y = np.loadtxt(TITANIUM, delimiter=",", skiprows=1, unpack=True)
    res = kl.fit(x, y, n_knots=5, rational=False, rng=0)
    assert d["evaluations"] == res.n_evaluations and d["rss"] == res.rss
    assert d["iterations"] == len(res.trace["iteration"]) >= 1


def test_fit_text_output_nurbs_and_degree(capsys):
    code, out, _ = _run(capsys, "fit", TITANIUM, "--knots", "3", "--degree", "2",
                        "--starts", "2")
    assert code == 0
    assert out.startswith("NURBS degree 2, 3 interior knots, 49 points")
    assert "rss" in out and "knots" in out


def test_fit_point_cloud_with_params_and_plot(tmp_path, capsys):
    ang = np.linspace(0, 1.5 * np.pi, 60)
    f = tmp_path / "arc.csv"
    np.savetxt(f, np.column_stack([np.cos(ang), np.sin(ang)]), delimiter=",", header="x,y",
               comments="")
    html = tmp_path / "fit.html"
    code, out, _ = _run(capsys, "fit", str(f), "--knots", "2", "--params", "chord", "--json",
                        "--plot", str(html))
    assert code == 0
    d = json.loads(out)
    assert d["rss"] < 1e-4 and np.array(d["control_points"]).shape[1] == 2
    text = html.read_text()
    assert text.startswith("<!DOCTYPE html>") and "Bokeh" in text and len(text) > 10000


def test_fit_auto_json_has_the_criterion(tmp_path, capsys):
    rng = np.random.default_rng(0)
    t = np.linspace(0, 1, 80)
    f = tmp_path / "d.csv"
    np.savetxt(f, np.column_stack([t, np.sin(6 * t) + rng.normal(0, 0.01, 80)]),
               delimiter=",", header="t,y", comments="")
    code, out, _ = _run(capsys, "fit", str(f), "--knots", "auto", "--bspline", "--json",
                        "--starts", "1")
    assert code == 0
    d = json.loads(out)
    crit = d["criterion"]
    assert crit["name"] == "bic" and len(crit["bic"]) == len(crit["n_knots"]) >= 2
    assert d["n_knots"] == crit["n_knots"][int(np.argmin(crit["bic"]))]


@pytest.mark.parametrize(("content", "args", "needle"), [
    (None, ("--knots", "5"), "No such file or directory"),
    ("", ("--knots", "5"), "empty file"),
    ("t,y\n0,1\n1,zz\n", ("--knots", "1"), "line 3, column 2 ('y'): not a number: 'zz'"),
    ("t,y\n0,1\n1,nan\n", ("--knots", "1"), "line 3, column 2 ('y'): not finite"),
    ("t,y\n" + "0.5,1\n" * 10, ("--knots", "1"), "params are all equal"),
    ("t,y\n0,1\n0.5,2\n1,3\n", ("--knots", "2"), "too few distinct parameters"),
    ("TITANIUM", ("--knots", "-1"), "n_knots must be >= 0, got -1"),
    ("TITANIUM", ("--knots", "five"), "--knots must be an integer or 'auto', got 'five'"),
    ("TITANIUM", ("--knots", "2", "--eps", "0.9"), "eps must lie in [0, 0.5), got 0.9"),
])
def test_fit_bad_input_exit_2_one_line(tmp_path, capsys, content, args, needle):
    if content == "TITANIUM":
        path = str(tmp_path / "ti.csv")
        shutil.copy(TITANIUM, path)
    else:
        path = str(tmp_path / "data.csv")
        if content is not None:
            with open(path, "w") as fh:
                fh.write(content)
    code, out, err = _run(capsys, "fit", path, *args)
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and err.startswith("knotlab fit: error: ")
    assert needle in err and "Traceback" not in err


def test_fit_missing_knots_flag_is_a_usage_error(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["fit", TITANIUM])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--knots" in err


def test_plot_is_written_atomically_and_keeps_the_mode(tmp_path, capsys):
    plot = tmp_path / "fit.html"
    plot.write_text("old")
    plot.chmod(0o600)
    code, _, err = _run(capsys, "fit", TITANIUM, "--knots", "2", "--bspline", "--starts", "1",
                        "--plot", str(plot))
    assert code == 0 and err == ""
    assert plot.stat().st_mode & 0o777 == 0o600 and "Bokeh" in plot.read_text()
    assert [p.name for p in tmp_path.iterdir()] == ["fit.html"]  # no temporary left
    blocker = tmp_path / "fit.html" / "x.html"  # its parent is a file
    code, out, err = _run(capsys, "fit", TITANIUM, "--knots", "2", "--bspline", "--starts",
                          "1", "--plot", str(blocker))
    assert code == 2 and out == "" and err.count("\n") == 1 and "cannot write" in err
    assert "Traceback" not in err and "Bokeh" in plot.read_text()
