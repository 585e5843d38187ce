"""knotlab.io: .3dm (rhino3dm) and geomdl JSON in and out, metadata, errors, and OpenNURBS as
a second exactness peer beside SciPy."""

from __future__ import annotations

import base64
import json
import os
import pickle

import numpy as np
import pytest
import rhino3dm as rh
from hypothesis import given, settings
from hypothesis import strategies as st

import knotlab as kl
from knotlab.io import rhino as R
from tests._nurbs_cases import span_midpoints

# names OpenNURBS keeps: no white space at the ends, no bracket first, no control characters
NAMES = st.text(alphabet=st.characters(min_codepoint=32, max_codepoint=0x2FF,
                                       blacklist_categories=("Cc", "Cs"),
                                       blacklist_characters=":"), max_size=12).filter(
    lambda s: s == s.strip() and not s.startswith(tuple("([{}])")))
LAYERS = st.lists(st.text(alphabet="abcXYZ _-0189éü(", min_size=1, max_size=6).map(str.strip)
                  .filter(lambda s: s and s[0] != "("), min_size=1, max_size=3,
                  unique_by=str.lower).map("::".join)


def random_knots(rng, n, degree, clamped=True, scale=1.0, shift=0.0):
    """Non-uniform knots, sometimes with repeated interior knots, clamped or not."""
    n_int = n - degree - 1
    inner = np.sort(rng.uniform(0.05, 0.95, n_int))
    if n_int >= 2 and degree >= 2 and rng.random() < 0.3:
        inner[1] = inner[0]
    if clamped:
        t = np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)])
    else:
        t = np.concatenate([np.sort(rng.uniform(-0.5, 0.0, degree + 1)), inner,
                            np.sort(rng.uniform(1.0, 1.5, degree + 1))])
    return t * scale + shift


def make_curve(seed, degree, dim, rational, clamped=True, size=1.0):
    rng = np.random.default_rng(seed)
    n = degree + 1 + int(rng.integers(1, 6))
    p = rng.normal(size=(n, dim)) * size
    w = rng.uniform(0.2, 5.0, n) if rational else None
    return kl.NurbsCurve(p, w, random_knots(rng, n, degree, clamped, rng.uniform(0.1, 50),
                                            rng.uniform(-10, 10)), degree)


def make_surface(seed, rational, size=1.0):
    rng = np.random.default_rng(seed)
    du, dv = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    nu, nv = du + 1 + int(rng.integers(1, 4)), dv + 1 + int(rng.integers(1, 4))
    w = rng.uniform(0.2, 5.0, (nu, nv)) if rational else None
    return kl.NurbsSurface(rng.normal(size=(nu, nv, 3)) * size, w,
                           random_knots(rng, nu, du, scale=rng.uniform(0.1, 50)),
                           random_knots(rng, nv, dv, rng.random() < 0.8), du, dv)


def assert_same(a, b):
    """Bitwise the same shape (data arrays, degrees)."""
    assert type(a) is type(b)
    if isinstance(a, kl.NurbsCurve):
        assert a.degree == b.degree
        keys = ("control_points", "weights", "knots")
    else:
        assert (a.degree_u, a.degree_v) == (b.degree_u, b.degree_v)
        keys = ("control_points", "weights", "knots_u", "knots_v")
    for key in keys:
        x, y = getattr(a, key), getattr(b, key)
        assert x.shape == y.shape, key
        assert x.tobytes() == y.tobytes(), key


def f3dm_bytes(f):
    return base64.b64decode(f.Encode())


def homogeneous_cvs(geom):
    return [(p.X, p.Y, p.Z, p.W) for p in (geom.Points[i] for i in range(len(geom.Points)))]


# --------------------------------------------------------------------------------------------
# metadata on the shapes
# --------------------------------------------------------------------------------------------
def test_meta_travels_with_the_shape_and_is_ignored_by_equality():
    c = kl.shapes.curve("wave")
    assert dict(c.meta) == {}
    named = c.with_meta(name="rail", layer="Curves")
    assert dict(named.meta) == {"name": "rail", "layer": "Curves"} and dict(c.meta) == {}
    assert named == c and named.control_points is c.control_points
    more = named.with_meta({"layer": "Other"}, index=3)
    assert dict(more.meta) == {"name": "rail", "layer": "Other", "index": 3}
    for derived in (named.with_knots(named.knots), named.with_interior_knots(c.interior_knots),
                    named.insert_knot(1.5), pickle.loads(pickle.dumps(named)),
                    kl.fair(named, cooling=0.9, rng=0).shape):
        assert dict(derived.meta) == {"name": "rail", "layer": "Curves"}
    with pytest.raises(TypeError):
        named.meta["name"] = "x"
    with pytest.raises(TypeError, match="meta must be a mapping"):
        c.with_meta(["name"])
    with pytest.raises(TypeError, match="meta keys must be strings"):
        c.with_meta({1: "x"})
    s = kl.shapes.surface("gauss").with_meta(name="patch")
    for derived in (s.with_knots(), pickle.loads(pickle.dumps(s))):
        assert dict(derived.meta) == {"name": "patch"}


# --------------------------------------------------------------------------------------------
# round trips, exact to the bit
# --------------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), degree=st.integers(1, 5), dim=st.sampled_from([2, 3]),
       rational=st.booleans(), clamped=st.booleans(), name=NAMES, layer=LAYERS,
       fmt=st.sampled_from(["3dm", "json"]))
def test_curve_round_trip_is_exact(seed, degree, dim, rational, clamped, name, layer, fmt):
    c = make_curve(seed, degree, dim, rational, clamped).with_meta(name=name, layer=layer)
    (back,) = kl.io.read(kl.io.dumps([c], fmt), format=fmt)
    assert_same(c, back)
    assert back.meta["name"] == name and back.meta["layer"] == layer
    assert back.meta["index"] == 0


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rational=st.booleans(), name=NAMES, layer=LAYERS,
       fmt=st.sampled_from(["3dm", "json"]))
def test_surface_round_trip_is_exact(seed, rational, name, layer, fmt):
    s = make_surface(seed, rational).with_meta(name=name, layer=layer)
    (back,) = kl.io.read(kl.io.dumps([s], fmt), format=fmt)
    assert_same(s, back)
    assert (back.meta["name"], back.meta["layer"]) == (name, layer)


def test_round_trip_through_files_of_several_shapes(tmp_path):
    shapes = [make_curve(1, 3, 3, True).with_meta(name="a", layer="Rails::Left"),
              make_curve(2, 2, 2, False).with_meta(name="b", layer="Rails::Right"),
              make_surface(3, True).with_meta(name="s", layer="Skin")]
    path = kl.io.write(tmp_path / "m.3dm", shapes)
    back = kl.io.read(path)
    for a, b in zip(shapes, back, strict=True):
        assert_same(a, b)
        assert (a.meta["name"], a.meta["layer"]) == (b.meta["name"], b.meta["layer"])
    assert oct(os.stat(path).st_mode & 0o777) == "0o644"
    f = rh.File3dm.Read(str(path))
    assert sorted(layer.FullPath for layer in f.Layers) == ["Rails", "Rails::Left",
                                                            "Rails::Right", "Skin"]
    assert [o.Attributes.Name for o in f.Objects] == ["a", "b", "s"]
    # a 2-D curve is a planar 3-D curve in Rhino
    assert f.Objects[1].Geometry.Dimension == 3 and f.Objects[1].Geometry.IsPlanar()
    kl.io.write(tmp_path / "c.json", shapes[:2])
    for a, b in zip(shapes[:2], kl.io.read(tmp_path / "c.json"), strict=True):
        assert_same(a, b)
    # a shape without a layer lands on Default in a .3dm (every Rhino object has a layer)
    (d,) = kl.io.read(kl.io.dumps(kl.shapes.curve("wave"), "3dm"), format="3dm")
    assert d.meta["layer"] == "Default" and d.meta["name"] == ""


def test_exact_string_is_only_written_when_needed_and_only_trusted_while_it_matches():
    plain = make_curve(5, 3, 3, False)
    f = rh.File3dm.FromByteArray(kl.io.dumps([plain], "3dm"))
    assert f.Objects[0].Geometry.GetUserString(R.EXACT_KEY) == ""
    # a rational curve whose (w x)/w does not give x back needs the stored points
    for seed in range(100):
        c = make_curve(seed, 3, 3, True)
        if not np.array_equal((c.control_points * c.weights[:, None]) / c.weights[:, None],
                              c.control_points):
            break
    f = rh.File3dm.FromByteArray(kl.io.dumps([c], "3dm"))
    geom = f.Objects[0].Geometry
    assert "control_points" in json.loads(geom.GetUserString(R.EXACT_KEY))
    assert_same(kl.io.read(f3dm_bytes(f), format="3dm")[0], c)
    # edited in Rhino (here: a control point moved): the OpenNURBS data rule
    p = geom.Points[0]
    geom.Points[0] = rh.Point4d(p.X + p.W, p.Y, p.Z, p.W)
    (edited,) = kl.io.read(f3dm_bytes(f), format="3dm")
    assert edited.control_points[0, 0] == pytest.approx(c.control_points[0, 0] + 1, rel=1e-12)
    np.testing.assert_allclose(edited.control_points[1:], c.control_points[1:], rtol=1e-14)


# --------------------------------------------------------------------------------------------
# OpenNURBS' storage: superfluous knots, homogeneous points
# --------------------------------------------------------------------------------------------
def rhino_curve(hom, on_knots, degree):
    c = rh.NurbsCurve(3, True, degree + 1, len(hom))
    for i, p in enumerate(hom):
        c.Points[i] = rh.Point4d(*p)
    for i, k in enumerate(on_knots):
        c.Knots[i] = k
    assert c.IsValid
    return c


def test_superfluous_knots_and_homogeneous_points_from_an_opennurbs_file():
    hom = [(0, 0, 0, 1), (2, 3, 0, 2), (1.5, 0.5, 1, 0.5), (4, 4, 4, 1), (10, 0, 5, 2.5)]
    on_knots = [0, 0, 0, 0.7, 2.0, 2.0, 2.0]  # n + degree - 1 = 7 for cubic, 5 points
    f = rh.File3dm()
    f.Objects.AddCurve(rhino_curve(hom, on_knots, 3))
    (c,) = kl.io.read(f3dm_bytes(f), format="3dm")
    np.testing.assert_array_equal(c.knots, [0, 0, 0, 0, 0.7, 2, 2, 2, 2])
    h = np.array(hom, float)
    np.testing.assert_array_equal(c.weights, h[:, 3])
    np.testing.assert_array_equal(c.control_points, h[:, :3] / h[:, 3:])
    geom = f.Objects[0].Geometry
    u = np.linspace(0, 2, 11)
    theirs = np.array([[p.X, p.Y, p.Z] for p in (geom.PointAt(t) for t in u)])
    np.testing.assert_allclose(c.evaluate(u), theirs, atol=1e-13)
    # unclamped (uniform) OpenNURBS knots: the extrapolated superfluous knots
    g = rh.NurbsCurve.Create(False, 2, [rh.Point3d(i, i % 2, 0) for i in range(5)])
    for i, k in enumerate([-1.0, 0.0, 1.0, 2.0, 3.0, 4.0]):
        g.Knots[i] = k
    f = rh.File3dm()
    f.Objects.AddCurve(g)
    (c,) = kl.io.read(f3dm_bytes(f), format="3dm")
    np.testing.assert_array_equal(c.knots, [g.Knots.SuperfluousKnot(True), -1, 0, 1, 2, 3, 4,
                                            g.Knots.SuperfluousKnot(False)])
    assert c.domain == (0.0, 3.0)


def mixed_file(path, periodic=False):
    """A .3dm with two NURBS curves, a surface, a Brep surface, a line, a polyline, a mesh, a
    box and a point, with names, layers, colours and user strings."""
    f = rh.File3dm()
    layer = rh.Layer()
    layer.Name = "Rails"
    li = f.Layers.Add(layer)

    def attrs(name, color=None):
        a = rh.ObjectAttributes()
        a.Name = name
        a.LayerIndex = li
        if color is not None:
            a.ObjectColor = color
            a.ColorSource = rh.ObjectColorSource.ColorFromObject
        a.SetUserString("owner", name.upper())
        return a

    hom = [(0, 0, 0, 1), (2, 3, 0, 2), (1.5, 0.5, 1, 0.5), (4, 4, 4, 1), (6, 1, 0, 1.5),
           (10, 0, 5, 2.5)]
    f.Objects.Add(rhino_curve(hom, [0, 0, 0, 0.6, 1.9, 3, 3, 3], 3), attrs("rail",
                                                                                (200, 0, 0, 255)))
    wave = kl.shapes.curve("wave")
    f.Objects.Add(R._new_geometry(wave.with_knots(wave.knots * 0.37 + 2), "wave"), attrs("wave"))
    s = kl.shapes.surface("gauss")
    f.Objects.Add(R._new_geometry(s, "gauss"), attrs("gauss"))
    f.Objects.Add(rh.Brep.CreateFromSurface(R._new_geometry(kl.shapes.surface("rugby"), "r")),
                  attrs("rugby"))
    f.Objects.Add(rh.LineCurve(rh.Point3d(0, 0, 0), rh.Point3d(1, 1, 1)), attrs("line"))
    f.Objects.Add(rh.PolylineCurve([rh.Point3d(0, 0, 0), rh.Point3d(2, 0, 0),
                                    rh.Point3d(2, 3, 0), rh.Point3d(5, 3, 1)]), attrs("poly"))
    mesh = rh.Mesh()
    for v in ((0, 0, 0), (1, 0, 0), (0, 1, 0)):
        mesh.Vertices.Add(*v)
    mesh.Faces.AddFace(0, 1, 2)
    f.Objects.Add(mesh, attrs("mesh", (0, 0, 255, 255)))
    f.Objects.Add(rh.Brep.CreateFromBox(rh.Box(rh.BoundingBox(0, 0, 0, 1, 2, 3))), attrs("box"))
    f.Objects.AddPoint(rh.Point3d(1, 2, 3), attrs("pt"))
    if periodic:
        f.Objects.Add(rh.NurbsCurve.Create(True, 3, [rh.Point3d(i, i % 2, 0) for i in range(7)]),
                      attrs("hoop"))
    assert f.Write(str(path), 0)
    return path


def test_load_lists_every_object(tmp_path):
    m = kl.io.load(mixed_file(tmp_path / "m.3dm"))
    got = [(o.kind, o.source, o.name, o.layer, o.native) for o in m.objects]
    assert got == [
        ("curve", "NurbsCurve", "rail", "Rails", True),
        ("curve", "NurbsCurve", "wave", "Rails", True),
        ("surface", "NurbsSurface", "gauss", "Rails", True),
        ("surface", "Brep", "rugby", "Rails", True),
        ("curve", "LineCurve", "line", "Rails", False),
        ("curve", "PolylineCurve", "poly", "Rails", False),
        ("other", "Mesh", "mesh", "Rails", False),
        ("other", "Brep", "box", "Rails", False),
        ("other", "Point", "pt", "Rails", False),
    ]
    assert "polysurface of 6 faces" in m.objects[7].note
    assert [dict(s.meta)["name"] for s in m.shapes] == ["rail", "wave", "gauss", "rugby",
                                                       "line", "poly"]
    assert len(kl.io.read(m.source)) == 6
    assert_same(m.shapes[3], kl.shapes.surface("rugby"))
    f = rh.File3dm.Read(m.source)
    for rec, obj in zip(m.objects[4:6], list(f.Objects)[4:6], strict=True):
        # a line's and a polyline's NURBS forms run over the same parameters
        g = obj.Geometry
        u = np.linspace(g.Domain.T0, g.Domain.T1, 9)
        theirs = np.array([[p.X, p.Y, p.Z] for p in (g.PointAt(t) for t in u)])
        np.testing.assert_allclose(rec.shape.evaluate(u), theirs, atol=1e-14)


def test_writing_back_new_knots_keeps_everything_else(tmp_path):
    src = mixed_file(tmp_path / "m.3dm")
    m = kl.io.load(src)
    before = rh.File3dm.Read(str(src))
    rail, wave, gauss, rugby = m.shapes[:4]
    new = {0: rail.with_interior_knots(rail.interior_knots + np.array([0.05, 0.2])),
           1: wave.with_interior_knots(wave.interior_knots + 0.01),
           2: gauss.with_knots(gauss.knots_u, np.r_[gauss.knots_v[:4], 1.3, 2.2, 3.6,
                                                    gauss.knots_v[7:]]),
           3: rugby.with_knots(rugby.knots_u, rugby.knots_v)}
    out = m.write(tmp_path / "out.3dm", new)
    after = rh.File3dm.Read(str(out))
    old_objs, new_objs = list(before.Objects), list(after.Objects)
    assert len(new_objs) == len(old_objs)
    # the NURBS curves and surface: edited in place (same place), homogeneous CVs untouched
    for i in (0, 1):
        g0, g1 = old_objs[i].Geometry, new_objs[i].Geometry
        assert homogeneous_cvs(g1) == homogeneous_cvs(g0)
        assert list(g1.Knots.ToList()) == new[i].knots[1:-1].tolist()
    assert list(new_objs[2].Geometry.KnotsV.ToList()) == new[2].knots_v[1:-1].tolist()
    # the Brep was rebuilt from its new surface: it moved to the end, with its id and attributes
    ids0 = [str(o.Attributes.Id) for o in old_objs]
    ids1 = [str(o.Attributes.Id) for o in new_objs]
    assert ids1 == ids0[:3] + ids0[4:] + ids0[3:4]
    for o0 in old_objs:
        o1 = after.Objects.FindId(str(o0.Attributes.Id))
        a0, a1 = o0.Attributes, o1.Attributes
        assert (a1.Name, a1.LayerIndex, a1.ObjectColor, a1.GetUserString("owner")) == (
            a0.Name, a0.LayerIndex, a0.ObjectColor, a0.GetUserString("owner"))
        assert type(o1.Geometry) is type(o0.Geometry)
    # the mesh, box and point untouched
    assert len(new_objs[5].Geometry.Vertices) == 3
    assert len(new_objs[6].Geometry.Faces) == 6
    pt = new_objs[7].Geometry.Location
    assert (pt.X, pt.Y, pt.Z) == (1.0, 2.0, 3.0)
    back = kl.io.load(out)
    for shape, index in ((new[0], 0), (new[1], 1), (new[2], 2), (new[3], 8)):
        assert_same(back.objects[index].shape, shape)
    assert back.objects[8].source == "Brep" and back.objects[8].name == "rugby"


def test_replacing_a_line_makes_it_a_nurbs_curve(tmp_path):
    m = kl.io.load(mixed_file(tmp_path / "m.3dm"))
    poly = m.objects[5].shape
    moved = poly.with_interior_knots(poly.interior_knots + 0.25)
    back = kl.io.load(m.to_bytes({5: moved}), format="3dm")
    rec = back.objects[-1]
    assert (rec.source, rec.name, rec.native) == ("NurbsCurve", "poly", True)
    assert_same(rec.shape, moved)


def test_replacement_errors(tmp_path):
    m = kl.io.load(mixed_file(tmp_path / "m.3dm"))
    c = m.shapes[0]
    with pytest.raises(ValueError, match=r"m\.3dm: no object 42 \(the file has 9 objects\)"):
        m.to_bytes({42: c})
    with pytest.raises(ValueError, match=r"object 6 'mesh' \(Mesh\) is not a curve or surface"):
        m.to_bytes({6: c})
    with pytest.raises(TypeError, match="is a surface; its replacement must be a NurbsSurface"):
        m.to_bytes({2: c})
    with pytest.raises(TypeError, match="replace must be a mapping"):
        m.to_bytes([c])
    with pytest.raises(ValueError, match=r"a 3dm model is written as \.3dm"):
        m.write(tmp_path / "x.json", {})
    assert m.to_bytes() == (tmp_path / "m.3dm").read_bytes()


def test_periodic_curves_are_refused_or_kept(tmp_path):
    src = mixed_file(tmp_path / "p.3dm", periodic=True)
    with pytest.raises(ValueError) as err:
        kl.io.read(src)
    msg = str(err.value)
    assert msg.startswith(f"{src}: object 9 'hoop' (NurbsCurve) on layer 'Rails' is not "
                          "supported: it is a periodic curve")
    m = kl.io.load(src, unsupported="keep")
    assert m.objects[9].kind == "other" and "periodic" in m.objects[9].note
    assert len(m.shapes) == 6
    rail = m.shapes[0]
    out = rh.File3dm.FromByteArray(m.to_bytes({0: rail.with_knots(rail.knots)}))
    assert out.Objects[9].Geometry.IsPeriodic
    with pytest.raises(ValueError, match="unknown unsupported 'skip'; valid: raise, keep"):
        kl.io.load(src, unsupported="skip")


# --------------------------------------------------------------------------------------------
# bad files
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "content", "needle"), [
    ("x.3dm", b"hello", "x.3dm: not a .3dm file (OpenNURBS cannot read it)"),
    ("x.3dm", b"", "x.3dm: not a .3dm file"),
    ("x.json", b'{"shape": ', "x.json: malformed JSON: Expecting value at line 1 column 11"),
    ("x.json", b"\xff\xfe", "x.json: not a geomdl JSON file (not UTF-8 text"),
    ("x.json", b"[1, 2]", "x.json: not a geomdl JSON exchange file (no 'shape' object"),
    ("x.json", b'{"shape": {"type": "volume", "data": []}}',
     "x.json: unsupported geomdl shape type 'volume'"),
    ("x.json", b'{"shape": {"type": "curve", "data": {}}}', "'shape.data' must be a list"),
    ("x.json", b'{"shape": {"type": "curve", "data": [{"type": "freeform", "points": []}]}}',
     "x.json: object 0 (freeform): is a geomdl 'freeform' curve; knotlab reads 'spline'"),
    ("x.json", b'{"shape": {"type": "curve", "data": [{"name": "a", "degree": 2}]}}',
     "x.json: object 0 'a' (spline): has no 'control_points' entry"),
    ("x.json", b'{"shape": {"type": "curve", "data": [{"degree": 1, "knotvector": [0, 0, 1, 1],'
     b' "control_points": {"points": [[0, 0], ["a", 1]]}}]}}',
     "object 0 (spline): 'control_points.points' must hold numbers only"),
    ("x.json", b'{"shape": {"type": "curve", "data": [{"degree": 1, "knotvector": [0, 1, 0, 1],'
     b' "control_points": {"points": [[0, 0], [1, 1]]}}]}}',
     "object 0 (spline): knots must be non-decreasing; knots[1]=1.0 > knots[2]=0.0"),
    ("x.json", b'{"shape": {"type": "surface", "data": [{"degree_u": 1, "degree_v": 1, '
     b'"size_u": 2, "size_v": 3, "knotvector_u": [0, 0, 1, 1], "knotvector_v": [0, 0, 1, 1],'
     b' "control_points": {"points": [[0, 0, 0], [1, 1, 1], [1, 0, 0], [0, 1, 0]]}}]}}',
     "size_u * size_v = 2 * 3 = 6 control points expected, got 4"),
    ("x.json", b'{"shape": {"type": "curve", "data": [{"degree": 1.5}]}}',
     "has no 'control_points' entry"),
    ("x.json", b'{"shape": {"type": "curve", "data": [7]}}', "object 0 must be a JSON object"),
])
def test_bad_files_name_the_file_and_the_object(tmp_path, name, content, needle):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ValueError) as err:
        kl.io.read(path)
    assert needle in str(err.value)
    assert str(err.value).startswith(str(path))


def test_source_and_format_errors(tmp_path):
    with pytest.raises(ValueError, match=r"x\.igs: unknown format '\.igs'; knotlab\.io reads"):
        kl.io.read(tmp_path / "x.igs")
    with pytest.raises(FileNotFoundError):
        kl.io.read(tmp_path / "missing.3dm")
    with pytest.raises(ValueError, match="bytes need format="):
        kl.io.load(b"{}")
    with pytest.raises(ValueError, match=r"upload\.json: not a geomdl JSON exchange file"):
        kl.io.load(b"{}", name="upload.json")
    with pytest.raises(ValueError, match="unknown format 'step'"):
        kl.io.load(b"{}", format="step")
    with pytest.raises(TypeError, match="source must be a path or bytes"):
        kl.io.load(3)


def test_write_errors_leave_nothing_on_disk(tmp_path):
    c = kl.shapes.curve("wave")
    target = tmp_path / "keep.3dm"
    kl.io.write(target, [c])
    before = target.read_bytes()
    cases = [
        ([c, "x"], TypeError, r"keep\.3dm: shapes\[1\] must be a NurbsCurve or NurbsSurface"),
        ([kl.NurbsCurve(np.arange(5.0))], ValueError,
         r"is a scalar function .* knotlab\.io\.graph_curve"),
        ([kl.NurbsCurve(np.ones((5, 4)) * np.arange(5)[:, None])], ValueError, "dim=4"),
        ([c.with_meta(name=5)], TypeError, r"shapes\[0\]\.meta\['name'\] must be a string"),
    ]
    for shapes, exc, needle in cases:
        with pytest.raises(exc, match=needle):
            kl.io.write(target, shapes)
    for meta in ({"name": "{x"}, {"name": " a"}, {"name": "a\tb"}, {"layer": "A::(b"}):
        with pytest.raises(ValueError, match=r"shapes\[1\]: a \.3dm file cannot keep the "):
            kl.io.write(target, [c, c.with_meta(meta)])
    with pytest.raises(ValueError, match="holds curves or surfaces, not both"):
        kl.io.write(tmp_path / "mixed.json", [c, kl.shapes.surface("gauss")])
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["keep.3dm"]


# --------------------------------------------------------------------------------------------
# geomdl JSON: compatibility with geomdl itself, unknown keys kept
# --------------------------------------------------------------------------------------------
def test_geomdl_reads_our_json_and_we_read_geomdls(tmp_path):
    from geomdl import NURBS, exchange

    c = make_curve(11, 3, 3, True).with_meta(name="c0")
    kl.io.write(tmp_path / "ours.json", [c])
    (g,) = exchange.import_json(str(tmp_path / "ours.json"))
    assert g.name == "c0" and g.degree == 3
    assert list(g.weights) == c.weights.tolist()
    np.testing.assert_allclose(g.ctrlpts, c.control_points, rtol=1e-14)
    # geomdl's importer maps the knots onto [0, 1]
    lo, hi = c.knots[0], c.knots[-1]
    np.testing.assert_allclose(g.knotvector, (c.knots - lo) / (hi - lo), atol=1e-15)
    u = np.linspace(*c.domain, 7)
    np.testing.assert_allclose(g.evaluate_list(((u - lo) / (hi - lo)).tolist()), c.evaluate(u),
                               atol=1e-12)

    s = NURBS.Surface(normalize_kv=False)
    s.degree_u, s.degree_v = 2, 1
    s.ctrlpts_size_u, s.ctrlpts_size_v = 3, 2
    s.ctrlpts = [[0, 0, 0], [0, 1, 0.5], [1, 0, 1], [1, 1, 0], [2, 0, 0.2], [2, 1, 0]]
    s.weights = [1, 0.5, 2, 1, 1, 3]
    s.knotvector_u = [0, 0, 0, 2, 2, 2]
    s.knotvector_v = [1, 1, 4, 4]
    exchange.export_json(s, str(tmp_path / "geomdl.json"))
    (ours,) = kl.io.read(tmp_path / "geomdl.json")
    assert ours.shape == (3, 2) and ours.knots_v.tolist() == [1, 1, 4, 4]
    np.testing.assert_array_equal(ours.weights, [[1, 0.5], [2, 1], [1, 3]])
    np.testing.assert_allclose(ours.control_points.reshape(6, 3), s.ctrlpts, rtol=1e-14)
    np.testing.assert_allclose(ours.evaluate([0.5, 1.7], [1.2, 3.9]).reshape(-1, 3),
                               s.evaluate_list([[0.5, 1.2], [0.5, 3.9], [1.7, 1.2],
                                                [1.7, 3.9]]), atol=1e-12)


def test_json_model_keeps_other_keys_and_trimmed_surfaces(tmp_path):
    doc = {"shape": {"type": "surface", "count": 2, "extra": "kept", "data": [
        json.loads(kl.io.dumps([kl.shapes.surface("cloth")], "json"))["shape"]["data"][0]
        | {"id": 7, "delta": 0.05, "name": "cloth", "mine": [1, 2]},
        json.loads(kl.io.dumps([kl.shapes.surface("gauss")], "json"))["shape"]["data"][0]
        | {"trims": {"count": 1, "data": [{"type": "spline"}]}},
    ]}}
    path = tmp_path / "s.json"
    path.write_text(json.dumps(doc))
    m = kl.io.load(path)
    assert [o.kind for o in m.objects] == ["surface", "other"]
    assert "trimmed surface" in m.objects[1].note
    s = m.shapes[0]
    moved = s.with_knots(s.knots_u, np.r_[s.knots_v[:4], 1.2, 2, 3.1, s.knots_v[7:]])
    out = json.loads(m.to_bytes({0: moved}))
    item = out["shape"]["data"][0]
    assert (item["id"], item["delta"], item["name"], item["mine"]) == (7, 0.05, "cloth", [1, 2])
    assert item["knotvector_v"] == moved.knots_v.tolist()
    assert out["shape"]["extra"] == "kept" and out["shape"]["data"][1] == doc["shape"]["data"][1]
    assert_same(kl.io.read(m.to_bytes({0: moved}), format="json")[0], moved)


# --------------------------------------------------------------------------------------------
# the graph of a scalar function
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("clamped", [True, False])
@pytest.mark.parametrize("rational", [False, True])
def test_graph_curve_is_the_graph(rational, clamped):
    f = make_curve(4, 3, 1, rational, clamped).with_meta(name="fit")
    g = kl.io.graph_curve(f)
    assert g.dim == 2 and g.domain == f.domain and dict(g.meta) == {"name": "fit"}
    assert g.degree == (f.degree + 1 if rational else f.degree)
    u = np.linspace(*f.domain, 301)
    xy = g.evaluate(u)
    np.testing.assert_allclose(xy[:, 0], u, rtol=1e-13, atol=1e-13 * np.abs(u).max())
    np.testing.assert_allclose(xy[:, 1], f.evaluate(u)[:, 0], atol=1e-12)
    (back,) = kl.io.read(kl.io.dumps([g], "3dm"), format="3dm")
    assert_same(back, g)
    with pytest.raises(ValueError, match="scalar function"):
        kl.io.graph_curve(g)
    with pytest.raises(TypeError, match="curve must be a NurbsCurve"):
        kl.io.graph_curve(kl.shapes.surface("gauss"))


# --------------------------------------------------------------------------------------------
# OpenNURBS as an exactness peer: PointAt, DerivativeAt, NormalAt, FrameAt
# --------------------------------------------------------------------------------------------
def chord_knots(points, degree, scale, shift):
    """Clamped knots by de Boor's averaging of the chord-length parameters of ``points``."""
    d = np.linalg.norm(np.diff(points, axis=0), axis=1)
    t = np.concatenate([[0], np.cumsum(d)]) / d.sum()
    inner = [t[j:j + degree].mean() for j in range(1, len(points) - degree)]
    return np.concatenate([np.zeros(degree + 1), inner, np.ones(degree + 1)]) * scale + shift


@settings(max_examples=50, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), degree=st.integers(1, 5), rational=st.booleans(),
       size=st.sampled_from([1e-3, 1.0, 1e4]), scale=st.sampled_from([0.01, 1.0, 300.0]))
def test_curves_agree_with_opennurbs(seed, degree, rational, size, scale):
    rng = np.random.default_rng(seed)
    n = degree + 1 + int(rng.integers(1, 8))
    p = rng.normal(size=(n, 3)) * size + rng.normal(size=3) * 3 * size
    w = rng.uniform(0.2, 5.0, n) if rational else None
    c = kl.NurbsCurve(p, w, chord_knots(p, degree, scale, rng.uniform(-5, 5)), degree)
    (geom,) = [o.Geometry for o in rh.File3dm.FromByteArray(kl.io.dumps([c], "3dm")).Objects]
    lo, hi = c.domain
    u = np.concatenate([np.linspace(lo, hi, 9), span_midpoints(c.knots, degree)])
    ours = c.derivatives(u, 2)
    order = min(degree, 2)
    theirs = np.array([[[v.X, v.Y, v.Z] for v in geom.DerivativeAt(float(t), order)]
                       for t in u]).transpose(1, 0, 2)
    extent = float(np.linalg.norm(np.ptp(p, axis=0)))
    for k in range(order + 1):
        tol = 1e-9 * extent / (hi - lo) ** k
        if k == order and degree > 1:
            tol *= 10  # the top derivative jumps at knots: compare inside the spans only
            sel = slice(9, None)
        else:
            sel = slice(None)
        np.testing.assert_allclose(theirs[k][sel], ours[k][sel], atol=tol, rtol=0)
    at = np.array([[q.X, q.Y, q.Z] for q in (geom.PointAt(float(t)) for t in u)])
    np.testing.assert_allclose(at, ours[0], atol=1e-9 * extent, rtol=0)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), rational=st.booleans(),
       size=st.sampled_from([1e-3, 1.0, 1e4]))
def test_surfaces_agree_with_opennurbs(seed, rational, size):
    rng = np.random.default_rng(seed)
    du, dv = int(rng.integers(1, 4)), int(rng.integers(1, 4))
    nu, nv = du + 1 + int(rng.integers(1, 5)), dv + 1 + int(rng.integers(1, 5))
    grid = np.stack(np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij"), -1)
    p = np.concatenate([grid + rng.uniform(-0.3, 0.3, (nu, nv, 2)),
                        rng.normal(size=(nu, nv, 1))], -1) * size
    w = rng.uniform(0.2, 5.0, (nu, nv)) if rational else None
    ku = chord_knots(p[:, nv // 2], du, rng.uniform(0.1, 100), 0.0)
    kv = chord_knots(p[nu // 2], dv, rng.uniform(0.1, 100), rng.uniform(-5, 5))
    s = kl.NurbsSurface(p, w, ku, kv, du, dv)
    (geom,) = [o.Geometry for o in rh.File3dm.FromByteArray(kl.io.dumps([s], "3dm")).Objects]
    (u0, u1), (v0, v1) = s.domain
    u = np.concatenate([np.linspace(u0, u1, 5), span_midpoints(ku, du)[:4]])
    v = np.concatenate([np.linspace(v0, v1, 4), span_midpoints(kv, dv)[:4]])
    pts, su, _ = s.derivatives(u, v)
    normals = s.normals(u, v)
    extent = float(np.linalg.norm(np.ptp(p.reshape(-1, 3), axis=0)))
    for i, a in enumerate(u):
        for j, b in enumerate(v):
            q = geom.PointAt(float(a), float(b))
            np.testing.assert_allclose([q.X, q.Y, q.Z], pts[i, j], atol=1e-9 * extent, rtol=0)
            n = geom.NormalAt(float(a), float(b))
            np.testing.assert_allclose([n.X, n.Y, n.Z], normals[i, j], atol=1e-9, rtol=0)
            ok, frame = geom.FrameAt(float(a), float(b))
            assert ok
            x = frame.XAxis
            np.testing.assert_allclose([x.X, x.Y, x.Z], su[i, j] / np.linalg.norm(su[i, j]),
                                       atol=1e-9, rtol=0)


def test_curves_made_by_opennurbs_agree_with_knotlab():
    rng = np.random.default_rng(8)
    f = rh.File3dm()
    pts = [rh.Point3d(*q) for q in rng.normal(size=(9, 3)) * 20]
    for degree in (1, 2, 3, 5):
        f.Objects.AddCurve(rh.NurbsCurve.Create(False, degree, pts))
    f.Objects.AddSurface(rh.NurbsSurface.CreateFromSphere(rh.Sphere(rh.Point3d(1, 2, 3), 4.0)))
    f.Objects.AddSurface(rh.NurbsSurface.CreateFromCylinder(
        rh.Cylinder(rh.Circle(rh.Point3d(0, 0, 0), 2.0), 5.0)))
    shapes = kl.io.read(f3dm_bytes(f), format="3dm")
    for geom, shape in zip([o.Geometry for o in f.Objects], shapes, strict=True):
        if isinstance(shape, kl.NurbsCurve):
            u = np.linspace(*shape.domain, 33)
            theirs = np.array([[q.X, q.Y, q.Z] for q in (geom.PointAt(float(t)) for t in u)])
            np.testing.assert_allclose(shape.evaluate(u), theirs, atol=1e-12)
        else:
            (u0, u1), (v0, v1) = shape.domain
            u, v = np.linspace(u0, u1, 7), np.linspace(v0, v1, 6)
            ours = shape.evaluate(u, v)
            for i, a in enumerate(u):
                for j, b in enumerate(v):
                    q = geom.PointAt(float(a), float(b))
                    np.testing.assert_allclose([q.X, q.Y, q.Z], ours[i, j], atol=1e-12)
