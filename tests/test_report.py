"""The static HTML report: offline, every table, sane numbers, atomic writes, bad input."""

from __future__ import annotations

import html
import re
from importlib import metadata

import numpy as np
import pytest

import knotlab as kl
from knotlab import cli, data
from knotlab.experiments.compare import compare_samplers
from knotlab.experiments.sweep import sweep
from knotlab.fitting.curve import fit, fixed_knot_fit
from knotlab.fitting.fitpack import fitpack_reference
from knotlab.report import build as report_build
from knotlab.report.build import ReportError, build_report

# a tag that loads something: <script src=...>, <link href=...>, <img src=...>, <iframe src=...>
_LOADS = re.compile(r"<(script|link|img|iframe|source|embed)\b[^>]*\b(src|href)\s*=\s*"
                    r"[\"']?([^\"'\s>]+)", re.IGNORECASE)


def _table(text: str, table_id: str) -> list[list[str]]:
    m = re.search(rf'<table class="data" id="{re.escape(table_id)}">(.*?)</table>', text, re.S)
    assert m, f"table {table_id!r} missing"
    body = m.group(1).split("<tbody>", 1)[1]
    return [[html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)]
            for row in re.findall(r"<tr>(.*?)</tr>", body, re.S)]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    d = tmp_path_factory.mktemp("report")
    results = d / "results.csv"
    sweep({"shape": "wave", "cooling": [0.9, 0.95], "t0": ["auto", 5.0]}, seeds=2,
          out=results, workers=0)
    wave = kl.shapes.curve("wave")
    t, pts = data.titanium()
    state = {"title": "Dashboard", "parameters": {"shape": "wave", "cooling": 0.9},
             "alpha": 1e9, "fairing": kl.fair(wave, cooling=0.9, rng=0), "shape": wave,
             "fit": fit(t, pts, n_knots=4, n_starts=2, rng=0), "data": (t, pts),
             "compare": compare_samplers(wave, ["metropolis", "emcee"], seeds=2, budget=300)}
    (d / "report.html").write_text("old contents")
    path = build_report(d / "report.html", quick=True, sweep=results, state=state)
    return path, path.read_text(encoding="utf-8")


def test_report_is_one_offline_file(report):
    path, text = report
    assert text.startswith("<!DOCTYPE html>") and text.rstrip().endswith("</html>")
    loads = _LOADS.findall(text)
    remote = [url for _, _, url in loads if re.match(r"(https?:)?//", url)]
    assert remote == [], remote
    assert loads == []  # nothing is loaded at all: scripts and styles are inline
    assert "Bokeh.safely" in text and "bokeh.min.js" in text  # BokehJS itself is inline
    n_roots = len(re.findall(r'data-root-id="', text))
    assert n_roots >= 8
    # the atomic write left no temporary file and replaced the old one
    assert [p.name for p in path.parent.iterdir() if p.name.endswith(".tmp")] == []
    assert path.stat().st_mode & 0o777 == 0o644  # readable by others, like any saved file


def test_report_has_every_table(report):
    _, text = report
    assert 'class="error"' not in text, re.findall(r'<div class="error">(.*?)</div>', text)
    for table_id in ("table-1", "table-2", "table-3", "table-4", "table-5", "sweep-table",
                     "settings", "versions", "state-parameters", "state-fairing", "state-fit",
                     "state-compare"):
        assert _table(text, table_id), table_id


def test_tables_1_and_2_are_the_papers_shapes(report):
    _, text = report
    t1, t2 = _table(text, "table-1"), _table(text, "table-2")
    assert [r[0] for r in t1] == ["Wave", "Helix", "Gauss", "Circle"]
    assert [r[0] for r in t2] == ["Gauss", "Rugby", "Terrain", "Cloth", "Question-mark"]
    for row in t1 + t2:
        original, improved, steps = float(row[1]), float(row[2]), int(row[3])
        assert 0 < improved <= original and steps > 0
    # the paper's numbers are printed alongside
    assert t1[0][6] == "408.83" and t2[3][7] == "5433.70"


def test_fit_table_compares_with_fitpack(report):
    _, text = report
    rows = _table(text, "table-3")
    titanium = [r for r in rows if r[0].startswith("Titanium")]
    methods = [r[1] for r in titanium]
    assert any("FITPACK" in m for m in methods) and any("free knots" in m for m in methods)
    assert all(float(r[3]) >= 0 for r in rows)
    assert any(r[0].startswith("W-form") for r in rows)


def test_sampler_and_sweep_tables(report):
    _, text = report
    samplers = [r[0] for r in _table(text, "table-4")]
    assert samplers == ["metropolis", "emcee"]
    sw = _table(text, "sweep-table")
    assert len(sw) == 2 and all(len(r) == 3 for r in sw)  # cooling x t0 (2 x 2)


def test_versions_are_reported(report):
    _, text = report
    versions = dict(_table(text, "versions"))
    assert versions["knotlab"] == kl.__version__
    for pkg in ("numpy", "numba", "scipy"):
        assert versions[pkg] == metadata.version(pkg)
    settings = dict(_table(text, "settings"))
    assert settings["seed"] == "0" and "curve_cooling" in settings


def test_fitpack_reference_is_the_least_squares_spline_on_its_knots():
    x, y = data.titanium()
    ref = fitpack_reference(x, y, 5)
    assert ref["n_knots"] == len(ref["knots"]) == 5
    assert np.all(np.diff(ref["knots"]) > 0)
    assert ref["knots"].min() > x.min() and ref["knots"].max() < x.max()
    # least squares on fixed knots beats the smoothing spline on the same knots ...
    assert ref["rss"] <= ref["rss_smoothing"] * (1 + 1e-12)
    # ... and agrees with knotlab's own fixed-knot B-spline solve
    ours = fixed_knot_fit(x, y, ref["knots"], rational=False)
    rss = float(np.sum((ours.evaluate(x)[:, 0] - y) ** 2))
    assert rss == pytest.approx(ref["rss"], rel=1e-8)
    t, pts = data.w_form(rng=0)
    ref2 = fitpack_reference(t, pts, 6)
    assert ref2["n_knots"] >= 6 and ref2["curve"].dim == 2


def test_report_without_sections_is_quick(tmp_path):
    path = build_report(tmp_path / "r.html", sections=())
    text = path.read_text()
    assert _table(text, "versions") and "table-1" not in text


@pytest.mark.parametrize(
    ("kwargs", "exc", "match"),
    [
        ({"sections": ["fairing", "paint"]}, ValueError, "sections"),
        ({"seed": -1}, ValueError, "seed"),
        ({"state": [1, 2]}, TypeError, "state"),
    ],
)
def test_bad_input(tmp_path, kwargs, exc, match):
    with pytest.raises(exc, match=match):
        build_report(tmp_path / "r.html", **kwargs)
    assert not (tmp_path / "r.html").exists()


def test_cli_report(tmp_path, capsys):
    out = tmp_path / "r.html"
    assert cli.main(["report", "--out", str(out), "--sections", ""]) == 0
    assert out.is_file() and "wrote" in capsys.readouterr().out
    assert cli.main(["report", "--out", str(out), "--sweep", str(tmp_path / "no.csv")]) == 2
    assert cli.main(["report", "--out", str(out), "--sections", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all("error" in line for line in err)


def test_sweep_heat_maps_per_other_parameter(tmp_path):
    df = sweep({"a": [1.0, 2.0, 3.0], "b": ["x", "y"], "c": [0.0, 1.0]},
               task=lambda rng=None, a=0, b="x", c=0: {"energy": a + 10 * c + (b == "y")},
               seeds=2, workers=0)
    text = build_report(tmp_path / "r.html", sections=(), sweep=df).read_text()
    ids = re.findall(r'<table class="data" id="(sweep-table[^"]*)"', text)
    assert ids == ["sweep-table", "sweep-table-2"]  # one heat map per value of c
    first, second = _table(text, "sweep-table"), _table(text, "sweep-table-2")
    # rows b, columns a (the most distinct values), c fixed at 0 then 1
    assert [r[0] for r in first] == ["x", "y"]
    assert [float(v) for v in first[1][1:]] == [2.0, 3.0, 4.0]
    assert [float(v) for v in second[0][1:]] == [11.0, 12.0, 13.0]
    best = _table(text, "sweep-best")
    assert best[0][:3] == ["1.0", "x", "0.0"] and float(best[0][3]) == 1.0
    assert [float(r[3]) for r in best] == sorted(float(r[3]) for r in best)


def test_failed_section_is_shown_and_strict_raises(tmp_path, capsys):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")  # not a sweep's results file
    text = build_report(tmp_path / "r.html", sections=(), sweep=bad).read_text()
    assert 'class="error"' in text and "not a sweep results file" in text
    assert _table(text, "versions")  # the rest of the report is there
    with pytest.raises(ReportError, match="1 report section") as exc:
        build_report(tmp_path / "r2.html", sections=(), sweep=bad, strict=True)
    assert exc.value.path.is_file() and len(exc.value.errors) == 1
    assert cli.main(["report", "--out", str(tmp_path / "r3.html"), "--sections", "",
                     "--sweep", str(bad)]) == 1
    assert (tmp_path / "r3.html").is_file()
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "section" in err[0]


def test_report_stays_offline_in_a_process_that_imported_panel(tmp_path, monkeypatch):
    # `panel serve` imports Panel's models (Tabulator, ESM, ...) whose __javascript__/__css__
    # are links relative to Panel's server; Bokeh puts EVERY registered model's links into a
    # bundle. Reproduce that state (and a hostile BOKEH_RESOURCES) in this process.
    import panel as pn
    import panel.models.tabulator  # registers a model with external CSS and JS
    from bokeh.resources import INLINE
    from panel.io.resources import set_resource_mode

    monkeypatch.setenv("BOKEH_RESOURCES", "server")
    pn.extension()
    wave = kl.shapes.curve("wave")
    state = {"title": "Dashboard", "fairing": kl.fair(wave, cooling=0.5, rng=0), "shape": wave}
    with set_resource_mode("server"):
        assert any("static/" in str(f) for f in INLINE.css_files + INLINE.js_files)  # reproduced
        text = build_report(tmp_path / "r.html", state=state, sections=()).read_text("utf-8")
    assert _LOADS.findall(text) == []
    assert "static/extensions" not in text
    assert "Bokeh.safely" in text and "bokeh.min.js" in text  # BokehJS itself is inline
    assert len(re.findall(r'data-root-id="', text)) >= 1


def test_overwriting_keeps_the_mode_of_the_file(tmp_path):
    out = tmp_path / "r.html"
    out.write_text("old contents")
    out.chmod(0o600)  # a private report stays private
    build_report(out, sections=())
    assert out.stat().st_mode & 0o777 == 0o600 and out.read_text().startswith("<!DOCTYPE")
    out.chmod(0o640)
    build_report(out, sections=())
    assert out.stat().st_mode & 0o777 == 0o640


def test_unwritable_out_fails_before_anything_is_computed(tmp_path, monkeypatch, capsys):
    computed = []
    monkeypatch.setattr(report_build, "_document", lambda *a, **k: computed.append(1))
    blocker = tmp_path / "a-file"
    blocker.write_text("x")
    for out in (blocker / "r.html", tmp_path):  # a parent that is a file; a directory
        assert cli.main(["report", "--out", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"cannot write {str(out)!r}" in err
    assert computed == [] and blocker.read_text() == "x"


def test_an_interrupted_report_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch):
    out = tmp_path / "r.html"
    out.write_text("old contents")

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(report_build, "_document", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_report(out, sections=())
    assert out.read_text() == "old contents" and [p.name for p in tmp_path.iterdir()] == [
        "r.html"]
