"""The dashboard's CAD path (issue 14) and surface fit mode (issue 15), driven without a
browser: .3dm / geomdl JSON uploads and their pick list, the download of the faired shape, the
live comb and the shaded patch, the surface fit model and view."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

import knotlab as kl
from dashboard.models import OWN_SHAPE, FairingModel, SurfaceFitModel
from tests.ui.cad_files import CURVE_POINTS, chord_knots, designer_3dm, surface_points

# time-bounded waits below must not include compiling a clean clone's kernels
pytestmark = pytest.mark.usefixtures("compiled_kernels")


def _fast(**kw) -> FairingModel:
    params = dict(cooling=0.99, t_min_ratio=1e-2, every=10, seed=1)
    params.update(kw)
    return FairingModel(**params)


def _event(name: str, data: bytes) -> SimpleNamespace:
    return SimpleNamespace(new={name: data})


@pytest.fixture(scope="module")
def designer() -> bytes:
    return designer_3dm()


# -- uploads and the pick list ---------------------------------------------------------------
def test_a_3dm_upload_lists_its_curves_and_surfaces(designer):
    m = _fast()
    m.load_own_shape(designer, "designer.3dm")
    assert m.problem == OWN_SHAPE and m.status == "idle"
    assert list(m.cad_objects) == ["0: rail (curve, NurbsCurve)",
                                   "2: hood (surface, NurbsSurface)"]
    assert m.own_object == "0: rail (curve, NurbsCurve)"  # the first one is picked
    np.testing.assert_array_equal(m.shape.knots, chord_knots(CURVE_POINTS))
    assert "3 object(s)" in m.cad_summary and "2 to fair" in m.cad_summary
    m.step(2)
    m.own_object = "2: hood (surface, NurbsSurface)"  # a new problem: the run is discarded
    assert m.status == "idle" and m.n_states == 0
    assert m.is_patch
    np.testing.assert_array_equal(m.shape.control_points, surface_points())


def test_a_geomdl_json_upload_is_read_whole_and_downloads_a_new_3dm():
    curves = [kl.NurbsCurve(CURVE_POINTS, knots=chord_knots(CURVE_POINTS)).with_meta(name=n)
              for n in ("a", "b")]
    data = kl.io.dumps(curves, "json")
    m = _fast()
    m.load_own_shape(data, "pair.json")
    assert list(m.cad_objects) == ["0: a (curve, spline)", "1: b (curve, spline)"]
    m.own_object = "1: b (curve, spline)"
    m.step(3)
    (back,) = kl.io.read(m.faired_file(), format="3dm")
    assert back.meta["name"] == "b"
    np.testing.assert_array_equal(back.knots, m.best_shape.knots)
    np.testing.assert_array_equal(back.control_points, CURVE_POINTS)
    assert m.download_name == "pair-faired.3dm"


def test_the_dashboards_own_json_and_csv_still_work():
    m = _fast()
    m.load_own_shape(b'{"control_points": [[0,0],[1,2],[2,0],[3,2],[4,0],[5,1]]}', "own.json")
    assert m.problem == OWN_SHAPE and m.cad_objects == {} and m.shape.n_basis == 6
    assert m.cad_summary == ""


@pytest.mark.parametrize("data, name, match", [
    (b"not a rhino file", "junk.3dm", r"^junk\.3dm: not a \.3dm file"),
    (b'{"shape": {"type": "curve", "data": [{"type": "spline", "degree": 3, "knotvector": '
     b'[0,0,0,0,1,1,1,1], "control_points": {"points": [[0,0],[1,1],[2,0],[3,1]]}}]}}',
     "bare.json", r"^bare\.json: no curve or surface that can be faired \(object 0"),
])
def test_a_bad_cad_upload_is_refused_with_its_name(data, name, match):
    m = _fast()
    with pytest.raises(ValueError, match=match):
        m.load_own_shape(data, name)
    assert m.problem == "Curve: wave" and m.cad_objects == {}


def test_cad_upload_errors_show_in_the_page_escaped():
    from dashboard.fairing_view import FairingView

    view = FairingView(model=_fast())
    name = "<img src=x onerror=alert(1)>.3dm"
    assert not view._upload(_event(name, b"junk"))
    shown = view.message.object
    assert "<img" not in shown and "&lt;img src=x onerror=alert(1)&gt;.3dm" in shown
    assert "not a .3dm file" in shown and view.message.visible


# -- the download ----------------------------------------------------------------------------
def test_the_download_keeps_the_file_and_changes_only_the_knots(designer):
    m = _fast()
    m.load_own_shape(designer, "designer.3dm")
    m.step(20)
    best = m.best_shape
    assert not np.array_equal(best.knots, m.shape.knots), "the run moved no knot"
    model = kl.io.load(m.faired_file(), format="3dm", name="faired.3dm")
    before = kl.io.load(designer, format="3dm", name="designer.3dm")
    assert [(o.kind, o.name, o.layer) for o in model.objects] == \
        [(o.kind, o.name, o.layer) for o in before.objects]
    curve = model.objects[0].shape
    np.testing.assert_array_equal(curve.control_points, before.objects[0].shape.control_points)
    np.testing.assert_array_equal(curve.knots, best.knots)
    after_s, before_s = model.objects[2].shape, before.objects[2].shape  # untouched
    for key in ("control_points", "weights", "knots_u", "knots_v"):
        np.testing.assert_array_equal(getattr(after_s, key), getattr(before_s, key))
    # the faired knots are what the page reports as best
    problem = m.fairing_problem
    assert problem.energy(curve.interior_knots) == pytest.approx(m.latest.best_energy,
                                                                rel=1e-9)


def test_the_download_of_a_library_shape_is_a_new_named_file():
    m = _fast()
    assert m.download_problem == "" and m.download_name == "wave-faired.3dm"
    (original,) = kl.io.read(m.faired_file(), format="3dm")  # before Run: the shape itself
    np.testing.assert_array_equal(original.knots, m.shape.knots)
    m.step(5)
    (back,) = kl.io.read(m.faired_file(), format="3dm")
    assert back.meta["name"] == "wave"
    np.testing.assert_array_equal(back.knots, m.best_shape.knots)


def test_a_shape_a_3dm_cannot_hold_disables_the_download():
    from dashboard.fairing_view import FairingView

    view = FairingView(model=_fast())
    cp = np.random.default_rng(0).normal(size=(5, 5, 2))  # a planar map: no .3dm surface
    view._upload(_event("map.json", json.dumps({"control_points": cp.tolist()}).encode()))
    assert view.model.is_patch
    assert "dim=2" in view.model.download_problem
    assert view.w_download.disabled and "dim=2" in view.w_download.description
    view.model.problem = "Curve: wave"
    assert not view.w_download.disabled and view.w_download.filename == "wave-faired.3dm"


# -- the pictures ----------------------------------------------------------------------------
def test_the_comb_is_knotlabs_comb_projected_on_one_scale():
    from dashboard import plots
    from knotlab import shapes
    from knotlab.geometry.curvature import comb

    curve = shapes.curve("wave")
    frame = plots.comb_frame(curve)
    ref = comb(curve, per_span=16)
    np.testing.assert_array_equal(frame["x0"], ref.points[:, 0])
    np.testing.assert_array_equal(frame["y1"], ref.tips[:, 1])
    assert frame["scale"] == ref.scale > 0
    again = plots.comb_frame(curve.with_interior_knots(curve.interior_knots * 0.9 + 0.05),
                             frame["scale"])
    assert again["scale"] == frame["scale"]  # the scale given is kept
    helix = plots.comb_frame(shapes.curve("helix"))  # 3-D: projected like the curve
    assert helix["x0"].shape == helix["y0"].shape and np.isfinite(helix["x1"]).all()


def test_the_fairing_view_streams_the_comb_and_shades_a_patch(designer):
    import plotly.graph_objects as go

    from dashboard.fairing_view import FairingView

    view = FairingView(model=_fast())
    comb = view.shape_plot.sources["comb"]
    assert len(comb.data["x0"]) > 0 and view.curve_box.visible and not view.patch_box.visible
    first = np.array(comb.data["x1"])
    view.model.step(10)
    view.model._queue.put((view.model._run_id, "state", view.model.latest, None))  # as the worker
    assert view.tick()
    assert not np.array_equal(np.array(comb.data["x1"]), first), "the comb did not follow"
    assert view._upload(_event("designer.3dm", designer))
    assert view.w_pick.visible and view.w_pick.options == list(view.model.cad_objects)
    view.w_pick.value = "2: hood (surface, NurbsSurface)"
    assert view.model.is_patch and view.patch_box.visible and not view.curve_box.visible
    assert view.patch_pane.object is None  # drawn by the next tick, a message of its own
    assert view.tick() and view._patch_due is False
    fig = view.patch_pane.object
    assert isinstance(fig, go.Figure)
    assert [type(t).__name__ for t in fig.data] == ["Surface", "Scatter3d"]  # current only
    assert fig.layout.updatemenus == () and fig.layout.uirevision == "patch"
    view.w_colour.value = "zebra"
    assert view.patch_pane.object.data[0].cmin == -1.0  # zebra: sin of the stripe phase
    m = view.model
    m.start()  # a run: the patch is not redrawn at each state, but once it pauses
    shown = view.patch_pane.object
    for _ in range(400):
        if m.n_states or m.drain():
            break
        m.wait(0.05)  # (returns after 0.05 s while the run goes on)
    assert m.running and m.latest is not None
    view.tick()
    assert view.patch_pane.object is shown
    m.stop()
    assert m.wait(20)
    assert view.tick() and view.patch_pane.object is not shown
    view.model.dispose()


# -- the surface fit mode --------------------------------------------------------------------
def _surface(**kw) -> SurfaceFitModel:
    params = dict(n_grid=12, n_knots_u=2, n_knots_v=2, rational=False, delay=0.0)
    params.update(kw)
    return SurfaceFitModel(**params)


def test_the_surface_fit_shows_its_runs_own_result():
    m = _surface()
    for _ in range(200):
        m.step(20)
        if m.status == "finished":
            break
    assert m.status == "finished"
    u, v, z, grid = m.data
    assert grid and z.shape == (12, 12)
    ref = kl.fit_surface(u, v, z, n_knots=(2, 2), rational=False, rng=0, grid=True)
    surface, rss = m.shown()
    assert rss == ref.rss
    np.testing.assert_array_equal(surface.knots_u, ref.surface.knots_u)
    np.testing.assert_array_equal(surface.knots_v, ref.surface.knots_v)
    assert m.readout()["rss"] == f"{ref.rss:.6g}"
    assert m.trace["rss"][-1] == m.latest.rss and len(m.trace["rss"]) == m.n_states


def test_the_surface_fit_stops_through_the_runner():
    m = _surface(dataset="Franke (scattered)", n_scattered=3000, n_knots_u=10, n_knots_v=10,
                 rational=True, delay=0.02)
    m.start()
    assert m.status == "running"
    deadline = 200
    while not m.drain() and deadline:
        m.wait(0.05)
        deadline -= 1
    m.stop()
    assert m.status == "paused" and m.wait(10)
    m.drain()
    n = m.n_states
    assert m.drain() == [] and m.n_states == n
    surface, rss = m.shown()
    assert rss == m.result().rss and surface.shape[0] == 10 + 4
    m.dispose()
    assert m.join(10)


def test_surface_csv_upload_grid_scattered_and_refused():
    m = _surface()
    uu, vv = np.meshgrid([0.0, 0.5, 1.0, 1.5], [0.0, 1.0, 2.0], indexing="ij")
    rows = sorted(zip(vv.ravel(), uu.ravel(), (uu + vv).ravel(), strict=True))  # any order
    text = "u,v,z\n" + "".join(f"{b},{a},{c}\n" for a, b, c in rows)
    m.load_csv(text.encode(), "grid.csv")
    u, v, z, grid = m.data
    assert m.dataset == "upload" and grid and z.shape == (4, 3)
    assert u.tolist() == [0.0, 0.5, 1.0, 1.5] and v.tolist() == [0.0, 1.0, 2.0]
    np.testing.assert_array_equal(z, uu + vv)
    g = np.random.default_rng(0).uniform(size=(50, 3))
    m.load_csv(("x,y,z\n" + "".join(f"{a},{b},{c}\n" for a, b, c in g)).encode(), "s.csv")
    *_, z, grid = m.data
    assert not grid and z.shape == (50,) and m.n_points == 50
    with pytest.raises(ValueError, match=r"^four\.csv: expected 3 columns u, v, z, got 4"):
        m.load_csv(b"u,v,z,w\n0,0,0,0\n", "four.csv")
    with pytest.raises(ValueError, match=r"^pts\.txt: expected a \.csv file"):
        m.load_csv(b"u,v,z\n", "pts.txt")


def test_the_surface_view_draws_points_surface_and_knot_lines():
    from dashboard.surface_fit_view import SurfaceFitView

    view = SurfaceFitView(model=_surface())
    fig = view.view.object
    assert [t.name for t in fig.data] == ["data"] and len(fig.data[0].x) == 144
    view.model.step(5)
    view.model._queue.put((view.model._run_id, "state", view.model.latest, None))
    assert view.tick()  # the readout and the trace; the paused run's result() next tick
    assert [t.name for t in view.view.object.data] == ["data"]
    assert view.tick()
    assert [t.name for t in view.view.object.data] == ["data", "fit", "knot lines"]
    assert not view.tick()  # drawn once
    assert "rss-value" in view.readout.object and "144 data points" in view.readout.object
    assert len(view.trace.trace.data["rss"]) == 1


def test_the_fit_tab_switches_modes_and_the_app_ticks_both():
    from dashboard.application import KnotlabApp

    app = KnotlabApp()
    app.__panel__()
    tab = app.fit_tab
    assert tab._main.objects == [tab.layouts["Curve"][1]]
    tab.w_mode.value = "Surface"
    assert tab._main.objects == [tab.layouts["Surface"][1]]
    assert tab.surface.w_knots_u in tab._controls.objects[0].objects
    assert app.models["fit_surface"] is tab.surface.model
    app.fit_surface.model.param.update(n_grid=10, n_knots_u=1, n_knots_v=1, rational=False)
    app.fit_surface.model.start()
    assert app.fit_surface.model.wait(30)
    app.tick()
    assert app.fit_surface.model.n_states > 0
    app.close()
