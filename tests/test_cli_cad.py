"""``knotlab fair MODEL.3dm --out`` and ``knotlab fit DATA.csv --out``: CAD files in and out."""

from __future__ import annotations

import json
from importlib import resources

import numpy as np
import pytest
import rhino3dm as rh

import knotlab as kl
from knotlab.cli import main
from knotlab.io import rhino as R

TITANIUM = str(resources.files("knotlab").joinpath("datasets/titanium.csv"))
FAST = ("--cooling", "0.95", "--seed", "4")


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def cvs(geom):
    """A rhino3dm curve's control points as OpenNURBS stores them: ``(w x, w y, w z, w)``."""
    return [(p.X, p.Y, p.Z, p.W) for p in (geom.Points[i] for i in range(len(geom.Points)))]


def model_file(path):
    """Two NURBS curves (one rational, chord-length-like knots), a NURBS surface, a line, a
    point and a mesh, on two layers, with names, a colour and a user string."""
    f = rh.File3dm()
    ids = []
    for name in ("Rails", "Skin"):
        layer = rh.Layer()
        layer.Name = name
        ids.append(f.Layers.Add(layer))

    def attrs(name, layer):
        a = rh.ObjectAttributes()
        a.Name = name
        a.LayerIndex = ids[layer]
        a.SetUserString("part", f"p-{name}")
        return a

    wave = kl.shapes.curve("wave")
    rng = np.random.default_rng(0)
    rational = kl.NurbsCurve(wave.control_points, rng.uniform(0.5, 2.0, wave.n_basis),
                             wave.knots * 0.8 + 0.5)
    a = attrs("rail", 0)
    a.ObjectColor = (10, 200, 30, 255)
    a.ColorSource = rh.ObjectColorSource.ColorFromObject
    f.Objects.Add(R._new_geometry(rational, "rail"), a)
    f.Objects.Add(R._new_geometry(kl.shapes.curve("helix"), "helix"), attrs("helix", 0))
    f.Objects.Add(R._new_geometry(kl.shapes.surface("gauss"), "gauss"), attrs("hill", 1))
    f.Objects.Add(rh.LineCurve(rh.Point3d(0, 0, 0), rh.Point3d(3, 1, 0)), attrs("axis", 0))
    f.Objects.AddPoint(rh.Point3d(1, 2, 3), attrs("origin", 1))
    mesh = rh.Mesh()
    for v in ((0, 0, 0), (1, 0, 0), (1, 1, 0), (0, 1, 0)):
        mesh.Vertices.Add(*v)
    mesh.Faces.AddFace(0, 1, 2, 3)
    f.Objects.Add(mesh, attrs("floor", 1))
    assert f.Write(str(path), 0)
    return path


def test_fair_a_3dm_keeps_everything_but_the_knots(tmp_path, capsys):
    src = model_file(tmp_path / "model.3dm")
    out = tmp_path / "faired.3dm"
    code, stdout, err = run(capsys, "fair", src, "--out", out, "--json", *FAST)
    assert code == 0 and err == ""
    assert len(stdout.strip().splitlines()) == 1
    d = json.loads(stdout)
    assert d["file"] == str(src) and d["out"] == str(out) and d["faired"] == 3
    entries = d["objects"]
    assert [(e["index"], e["name"], e["layer"], e["kind"], e["status"]) for e in entries] == [
        (0, "rail", "Rails", "curve", "faired"), (1, "helix", "Rails", "curve", "faired"),
        (2, "hill", "Skin", "surface", "faired"), (3, "axis", "Rails", "curve", "kept"),
        (4, "origin", "Skin", "other", "kept"), (5, "floor", "Skin", "other", "kept")]
    assert "LineCurve" in entries[3]["reason"] and "point" in entries[4]["reason"]

    before, after = rh.File3dm.Read(str(src)), rh.File3dm.Read(str(out))
    old, new = list(before.Objects), list(after.Objects)
    assert [str(o.Attributes.Id) for o in new] == [str(o.Attributes.Id) for o in old]
    for o0, o1 in zip(old, new, strict=True):
        a0, a1 = o0.Attributes, o1.Attributes
        assert (a1.Name, a1.LayerIndex, a1.ObjectColor, a1.GetUserString("part")) == (
            a0.Name, a0.LayerIndex, a0.ObjectColor, a0.GetUserString("part"))
        assert type(o1.Geometry) is type(o0.Geometry)
    assert [layer.FullPath for layer in after.Layers] == ["Rails", "Skin"]
    loc = new[4].Geometry.Location
    assert (loc.X, loc.Y, loc.Z) == (1.0, 2.0, 3.0)
    assert len(new[5].Geometry.Vertices) == 4 and new[5].Geometry.Faces.QuadCount == 1

    shapes0, shapes1 = kl.io.read(src), kl.io.read(out)
    for e, s0, s1, g0, g1 in zip(entries[:3], shapes0, shapes1, old, new, strict=False):
        g0, g1 = g0.Geometry, g1.Geometry
        # control points unchanged, to the bit, in OpenNURBS' own (homogeneous) storage
        if e["kind"] == "curve":
            assert cvs(g1) == cvs(g0)
            free1 = s1.interior_knots
        else:
            free1 = np.concatenate(s1.interior_knots)
            assert e["n_knots_u"] == s1.interior_knots[0].size
        np.testing.assert_array_equal(s1.control_points, s0.control_points)
        np.testing.assert_array_equal(s1.weights, s0.weights)
        # the knots moved, and are the ones reported
        assert free1.tolist() == e["knots"] != e["initial_knots"]
        assert e["initial_energy"] == pytest.approx(kl.energy(s0), rel=1e-12)
        assert e["energy"] == pytest.approx(kl.energy(s1), rel=1e-12)
        assert e["energy"] <= e["initial_energy"]
        assert e["iterations"] > 0 and e["evaluations"] > 0
    # the same seed gives the same knots
    code, again, _ = run(capsys, "fair", src, "--out", tmp_path / "again.3dm", "--json", *FAST)
    assert [e.get("knots") for e in json.loads(again)["objects"]] == [e.get("knots")
                                                                      for e in entries]


def test_fair_readable_output_and_geomdl_json(tmp_path, capsys):
    src = model_file(tmp_path / "model.3dm")
    code, stdout, _ = run(capsys, "fair", src, "--out", tmp_path / "f.3dm", *FAST)
    assert code == 0
    assert stdout.startswith(f"{src}: 3 of 6 objects faired -> {tmp_path / 'f.3dm'}")
    assert "hill" in stdout and "kept: a LineCurve" in stdout and "%)" in stdout
    js = tmp_path / "curves.json"
    kl.io.write(js, [kl.shapes.curve("gauss").with_meta(name="g"), kl.shapes.curve("circle")])
    code, stdout, _ = run(capsys, "fair", js, "--out", tmp_path / "f.json", "--json", *FAST)
    assert code == 0
    d = json.loads(stdout)
    assert [e["status"] for e in d["objects"]] == ["faired", "faired"]
    back = kl.io.read(tmp_path / "f.json")
    assert back[0].meta["name"] == "g" and back[0].interior_knots.tolist() == \
        d["objects"][0]["knots"]


@pytest.mark.parametrize(("argv", "needle"), [
    (["fair", "{bad}", "--out", "{out}"], "bad.3dm: not a .3dm file (OpenNURBS cannot read it)"),
    (["fair", "{missing}", "--out", "{out}"], "No such file or directory"),
    (["fair", "{good}"], "needs --out OUT"),
    (["fair", "{good}", "--out", "{tmp}/x.json"], "must be a .3dm file like"),
    (["fair", "{good}", "--out", "{tmp}/x.igs"], "unknown format '.igs'"),
    (["fair", "{good}", "--out", "{out}", "--table"], "--table does not go with a MODEL file"),
    (["fair", "{good}", "--out", "{out}", "--shape", "wave"], "--shape does not go with a MODEL"),
    (["fair", "--out", "{out}"], "--out needs a MODEL file"),
    (["fair", "{good}", "--out", "{out}", "--cooling", "2"], "cooling must lie in (0, 1)"),
    (["fair", "{periodic}", "--out", "{out}"], "object 0 'hoop' (NurbsCurve) on layer"),
    (["fit", TITANIUM, "--knots", "3", "--out", "{tmp}/fit.step"], "unknown format '.step'"),
])
def test_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, argv, needle):
    (tmp_path / "bad.3dm").write_text("not a model")
    good = model_file(tmp_path / "good.3dm")
    f = rh.File3dm()
    a = rh.ObjectAttributes()
    a.Name = "hoop"
    f.Objects.Add(rh.NurbsCurve.Create(True, 3, [rh.Point3d(i, i % 2, 0) for i in range(7)]), a)
    f.Write(str(tmp_path / "periodic.3dm"), 0)
    out = tmp_path / "out.3dm"
    subs = {"{bad}": tmp_path / "bad.3dm", "{missing}": tmp_path / "missing.3dm",
            "{good}": good, "{out}": out, "{periodic}": tmp_path / "periodic.3dm"}
    args = [str(subs.get(a, a)).replace("{tmp}", str(tmp_path)) for a in argv]
    before = sorted(p.name for p in tmp_path.iterdir())
    code, stdout, err = run(capsys, *args)
    assert code == 2 and stdout == ""
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert needle in err
    assert sorted(p.name for p in tmp_path.iterdir()) == before


def test_a_failed_run_leaves_the_old_output(tmp_path, capsys):
    src = model_file(tmp_path / "model.3dm")
    out = tmp_path / "faired.3dm"
    out.write_bytes(b"old")
    code, _, err = run(capsys, "fair", src, "--out", out, "--metric", "wiggle")
    assert code == 2 and "unknown metric 'wiggle'" in err
    assert out.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["faired.3dm", "model.3dm"]


# --------------------------------------------------------------------------------------------
# fit --out
# --------------------------------------------------------------------------------------------
def test_fit_out_json_is_the_fitted_curve(tmp_path, capsys):
    out = tmp_path / "fit.json"
    code, stdout, _ = run(capsys, "fit", TITANIUM, "--knots", "4", "--bspline", "--json",
                          "--out", out)
    assert code == 0
    d = json.loads(stdout)
    assert d["out"] == str(out)
    (c,) = kl.io.read(out)
    assert c.control_points.tolist() == d["control_points"]
    assert c.weights.tolist() == d["weights"] and c.knots.tolist() == d["full_knots"]
    assert c.meta["name"] == "fit titanium" and c.meta["layer"] == "knotlab"


@pytest.mark.parametrize("bspline", [True, False])
def test_fit_out_3dm_holds_the_graph_of_a_scalar_fit(tmp_path, capsys, bspline):
    out = tmp_path / "fit.3dm"
    flags = ["--bspline"] if bspline else ["--starts", "2"]
    code, stdout, _ = run(capsys, "fit", TITANIUM, "--knots", "3", *flags, "--json",
                          "--out", out)
    assert code == 0
    d = json.loads(stdout)
    fitted = kl.NurbsCurve(np.array(d["control_points"]), d["weights"], d["full_knots"],
                           d["degree"])
    (g,) = kl.io.read(out)
    assert g.dim == 2 and g.meta["name"] == "fit titanium"
    u = np.linspace(*fitted.domain, 201)
    xy = g.evaluate(u)
    np.testing.assert_allclose(xy[:, 0], u, rtol=1e-13)
    np.testing.assert_allclose(xy[:, 1], fitted.evaluate(u)[:, 0], rtol=1e-12, atol=1e-12)
    geom = rh.File3dm.Read(str(out)).Objects[0].Geometry
    p = geom.PointAt(float(u[77]))
    assert (p.X, p.Y) == pytest.approx(tuple(xy[77]), rel=1e-12)


def test_fit_out_3dm_of_a_plane_curve_is_exact(tmp_path, capsys):
    _, pts = kl.data.w_form(rng=0)
    csv = tmp_path / "w.csv"
    csv.write_text("x,y\n" + "".join(f"{float(x)!r},{float(y)!r}\n" for x, y in pts))
    out = tmp_path / "w.3dm"
    code, stdout, _ = run(capsys, "fit", csv, "--knots", "4", "--params", "chord",
                          "--starts", "2", "--json", "--out", out)
    assert code == 0
    d = json.loads(stdout)
    (c,) = kl.io.read(out)
    assert c.control_points.tolist() == d["control_points"]
    assert c.weights.tolist() == d["weights"] and c.knots.tolist() == d["full_knots"]


def test_an_object_that_cannot_take_the_settings_is_kept_with_the_reason(tmp_path, capsys):
    src = model_file(tmp_path / "model.3dm")
    code, stdout, _ = run(capsys, "fair", src, "--out", tmp_path / "f.3dm", "--json",
                          "--metric", "elastic", *FAST)
    assert code == 0
    entries = json.loads(stdout)["objects"]
    assert [e["status"] for e in entries[:3]] == ["faired", "faired", "kept"]
    assert entries[2]["reason"].startswith("not faired: metric 'elastic' is defined for curves")
    (_, _, hill) = kl.io.read(tmp_path / "f.3dm")[:3]
    (_, _, hill0) = kl.io.read(src)[:3]
    assert hill.knots_u.tolist() == hill0.knots_u.tolist()
