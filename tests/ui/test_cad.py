"""CAD in, CAD out in the browser (issue 14) and the surface fit mode (issue 15).

A .3dm written with rhino3dm itself (:mod:`tests.ui.cad_files`: a curve and a surface on
non-uniform chord-length knots, and a point) is uploaded, one of its objects picked, faired,
stopped and downloaded; the download is read back with rhino3dm. The curve's comb and the
shaded patch (Plotly) render with no console error and no request outside the app's server
(``Page.errors``).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import knotlab as kl

from .cad_files import CURVE_POINTS, DEGREE, chord_knots, designer_3dm, read_back, surface_points
from .test_app import (
    PLOTLY_DEADLINE,
    PLOTLY_MS,
    UPDATE_DEADLINE,
    UPDATE_MS,
    _click,
    _max_sliders,
    _patch_drawn,
    _plotly_drawn,
    _slow_cooling,
    _stop_and_measure,
    _tab,
    _upload,
    _wait_change,
    _wait_for,
)

pytestmark = pytest.mark.ui

RAIL = "0: rail (curve, NurbsCurve)"
HOOD = "2: hood (surface, NurbsSurface)"


def _download(page, tmp_path, name: str) -> bytes:
    with page.expect_download(timeout=60000) as info:
        page.get_by_role("button", name="Download faired shape").first.click()
    assert info.value.suggested_filename == "designer-faired.3dm"
    path = tmp_path / name
    info.value.save_as(path)
    return path.read_bytes()


def _fair_until_better(p, server) -> None:
    """Run (a slow cooling: minutes), wait until the best energy shown is below the original,
    Stop; returns once the page shows the run's last state (the server's word for it)."""
    page = p.page
    _click(page, "▶ Run")
    assert _wait_for(lambda: p.text(".best-value") != p.text(".original-value"),
                     timeout=60.0), "the best energy never fell below the original"
    _stop_and_measure(p, server, "fairing", lambda: f"iteration {p.text('.iteration-value')}")


def test_upload_a_3dm_pick_fair_and_download_it(app_page, server, tmp_path):
    data = designer_3dm()
    original = kl.io.read(data, format="3dm")  # the shapes as the dashboard reads them
    p = app_page()
    p.open()
    page = p.page
    _slow_cooling(page)
    page.get_by_role("combobox").first.select_option(label="Own shape (upload)")
    _upload(page, "designer.3dm", data, mime="application/octet-stream")
    page.get_by_text("designer.3dm: 3 object(s), 1 curve(s), 1 surface(s), 2 to fair").first \
        .wait_for(timeout=UPDATE_MS)
    pick = page.locator(".cad-pick select").first
    assert pick.locator("option").all_inner_texts() == [RAIL, HOOD]
    assert pick.input_value() == RAIL
    page.get_by_text("0.26, 0.38, 0.54, 0.69").first.wait_for(timeout=UPDATE_MS)  # its knots

    # -- the curve: fair it, watch the comb, download ----------------------------------
    _fair_until_better(p, server)
    best = p.text(".best-value")
    p.shot("cad_curve_comb")
    objects = read_back(_download(page, tmp_path, "curve.3dm"))
    assert [name for name, _ in objects] == ["rail", "", "hood"]
    assert [type(g).__name__ for _, g in objects] == ["NurbsCurve", "Point", "NurbsSurface"]
    rail = objects[0][1]
    points = np.array([[rail.Points[i].X, rail.Points[i].Y, rail.Points[i].Z, rail.Points[i].W]
                       for i in range(len(rail.Points))])
    np.testing.assert_array_equal(points[:, :2], CURVE_POINTS)  # control points unchanged
    assert np.all(points[:, 2] == 0) and np.all(points[:, 3] == 1)
    knots = np.array(list(rail.Knots.ToList()))  # OpenNURBS: the vector without its ends
    old = chord_knots(CURVE_POINTS)[1:-1]
    assert knots.shape == old.shape and knots[0] == 0.0 and knots[-1] == 1.0
    assert not np.array_equal(knots, old), "the download holds the original knots"
    new = knots[DEGREE:-DEGREE]  # the interior knots
    assert np.all(np.diff(new) >= 0)
    # the new knots are the best ones the page reports: their energy is its "Best"
    from knotlab.fairing.problem import FairingProblem

    assert f"{FairingProblem(original[0]).energy(new):.2f}" == best

    # -- the surface: shaded, rotatable, zebra; download --------------------------------
    pick.select_option(label=HOOD)
    page.get_by_text("Knot vectors").first.wait_for(timeout=UPDATE_MS)
    _patch_drawn(page)
    _fair_until_better(p, server)  # it returns once the page shows the run's last state
    _patch_drawn(page)  # redrawn once the run paused: that state
    page.get_by_role("button", name="zebra stripes").first.click(timeout=PLOTLY_MS)
    title = page.locator(".patch-view .cbtitle").first
    assert _wait_for(lambda: "zebra" in (title.text_content() or ""), timeout=PLOTLY_DEADLINE)
    _plotly_drawn(page, ".patch-view")
    box = page.locator(".patch-view .gl-container, .patch-view canvas").first.bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()  # rotate the first view a little
    page.mouse.move(box["x"] + box["width"] / 2 + 80, box["y"] + box["height"] / 2 + 30,
                    steps=8)
    page.mouse.up()
    p.shot("cad_patch_zebra")
    objects = read_back(_download(page, tmp_path, "surface.3dm"))
    assert [name for name, _ in objects] == ["rail", "", "hood"]
    hood = objects[2][1]
    nu, nv = hood.Points.CountU, hood.Points.CountV
    net = np.array([[[hood.Points[i, j].X, hood.Points[i, j].Y, hood.Points[i, j].Z]
                     for j in range(nv)] for i in range(nu)])
    np.testing.assert_array_equal(net, surface_points())
    ku, kv = np.array(list(hood.KnotsU.ToList())), np.array(list(hood.KnotsV.ToList()))
    pts = surface_points()
    assert not (np.array_equal(ku, chord_knots(pts[:, 0, :2])[1:-1])
                and np.array_equal(kv, chord_knots(pts[0, :, :2])[1:-1]))
    # the curve in this file is the file's own again (only the picked object changes)
    np.testing.assert_array_equal(np.array(list(objects[0][1].Knots.ToList())), old)
    assert p.errors == []


def test_an_unreadable_3dm_is_refused_in_the_page(app_page):
    p = app_page()
    p.open()
    page = p.page
    page.get_by_role("combobox").first.select_option(label="Own shape (upload)")
    name = "<b>broken</b>.3dm"
    _upload(page, name, b"\x00not a rhino file", mime="application/octet-stream")
    message = page.get_by_text("Could not use the file").first
    message.wait_for(timeout=UPDATE_MS)
    assert f"{name}: not a .3dm file" in message.inner_text()  # as text, tags and all
    assert page.locator(".message b").count() == 0
    assert p.errors == []


def test_the_surface_fit_mode_runs_and_stops(app_page, server):
    p = app_page()
    p.open()
    page = p.page
    _tab(page, "Free-knot fit").click()
    page.get_by_role("button", name="Surface").first.click()
    page.get_by_text("625 data points").first.wait_for(timeout=UPDATE_MS)  # Franke, 25 x 25
    _plotly_drawn(page, ".surface-fit-view")
    page.get_by_role("combobox").first.select_option(label="Franke (scattered)")
    page.get_by_text(re.compile(r"^Scattered points")).first.wait_for(timeout=UPDATE_MS)
    _max_sliders(page, which=(0, 2, 3))  # 5000 points, 15 x 15 knots: a long NURBS fit
    page.get_by_text("5000 data points").first.wait_for(timeout=UPDATE_MS)
    page.get_by_role("combobox").nth(1).select_option(label="slow")
    _click(page, "▶ Run")
    rss = _wait_change(lambda: p.text(".rss-value"), "–", timeout=UPDATE_DEADLINE)
    assert rss != "–"
    _stop_and_measure(p, server, "fit_surface", None)
    assert float(p.text(".rss-value")) > 0
    legend = page.locator(".surface-fit-view .legendtext")  # the run's result(), drawn
    assert _wait_for(lambda: sorted(legend.all_text_contents()) == ["data", "fit", "knot lines"],
                     timeout=PLOTLY_DEADLINE)
    _plotly_drawn(page, ".surface-fit-view")
    p.shot("surface_fit_stopped")
    assert p.errors == []
