"""The fairing paper's Tables 1 and 2 have one implementation: every row is a direct
``kl.fair`` call, and ``knotlab fair --table`` and the report print the same numbers."""

from __future__ import annotations

import html
import json
import re

import pytest

import knotlab as kl
from knotlab import cli, shapes
from knotlab.experiments.tables import SEED, SETTINGS, fairing_table, fairing_tables, format_table
from knotlab.report.build import ReportSettings, build_report


def test_the_documented_row_is_the_plain_fair_call(capsys):
    """Defaults: ``kl.fair(shape, rng=0)``, the number ``knotlab fair --shape wave`` prints."""
    assert SEED == 0 and SETTINGS == {}
    (row,) = fairing_table("curve", names=["wave"])
    res = kl.fair(shapes.curve("wave"), rng=0)
    assert row.result.energy == res.energy and row.result.initial_energy == res.initial_energy
    assert (row.result.free_knots == res.free_knots).all()
    assert row.result.n_iterations == res.n_iterations == 9206
    assert cli.main(["fair", "--shape", "wave", "--seed", "0", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["energy"] == res.energy
    assert cli.main(["fair", "--table", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert rows[0]["name"] == "wave" and rows[0]["energy"] == res.energy


def test_rows_are_direct_calls_with_the_given_settings():
    rows = fairing_tables(seed=5, settings={"cooling": 0.9},
                          surface_settings={"cooling": 0.8, "bound": 0.3})
    assert [(r.kind, r.name) for r in rows] == [
        *(("curve", n) for n in shapes.CURVES), *(("surface", n) for n in shapes.SURFACES)]
    for r in rows:
        make = shapes.curve if r.kind == "curve" else shapes.surface
        kw = {"cooling": 0.9} if r.kind == "curve" else {"cooling": 0.8, "bound": 0.3}
        assert r.settings == kw and r.seed == 5
        res = kl.fair(make(r.name), rng=5, **kw)
        assert r.result.energy == res.energy and (r.result.free_knots == res.free_knots).all()
        assert r.result.initial_energy == kl.energy(make(r.name))
        assert r.result.energy <= r.result.initial_energy
    text = format_table(rows)
    assert "Table 1" in text and "Table 2" in text and "question-mark" in text


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    ({"kind": "line"}, ValueError, "kind"),
    ({"kind": "curve", "names": ["spiral"]}, ValueError, "spiral"),
    ({"kind": "curve", "seed": -1}, ValueError, "seed"),
    ({"kind": "curve", "seed": 1.5}, TypeError, "seed"),
    ({"kind": "curve", "settings": {"rng": 3}}, ValueError, "rng"),
    ({"kind": "curve", "settings": {"cooling": 1.5}}, ValueError, "cooling"),
])
def test_bad_input(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        fairing_table(**kwargs)


def _report_cells(text: str, table_id: str) -> list[list[str]]:
    m = re.search(rf'<table class="data" id="{table_id}">(.*?)</table>', text, re.S)
    body = m.group(1).split("<tbody>", 1)[1]
    return [[html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", row, re.S)]
            for row in re.findall(r"<tr>(.*?)</tr>", body, re.S)]


def test_cli_and_report_print_the_same_numbers(tmp_path, capsys):
    assert cli.main(["fair", "--table", "--seed", "3", "--cooling", "0.9"]) == 0
    printed = {}
    kind = None
    for line in capsys.readouterr().out.splitlines():
        if line.startswith("Table 1"):
            kind = "curve"
        elif line.startswith("Table 2"):
            kind = "surface"
        elif kind and line and not line.startswith("Name"):
            name, original, improved, _change, iterations, _seconds = line.split()
            printed[kind, name] = [original, improved, iterations]
    s = ReportSettings(seed=3, curve_cooling=0.9, surface_cooling=0.9)
    text = build_report(tmp_path / "r.html", settings=s, sections=["fairing"]).read_text()
    reported = {}
    for kind, table_id in (("curve", "table-1"), ("surface", "table-2")):
        for row in _report_cells(text, table_id):
            reported[kind, row[0].lower()] = row[1:4]
    assert len(printed) == 9 and printed == reported
