"""The Plotly figures designers use: combs, curvature against arc length, shaded patches;
plotly.js inline, so that a page opens offline."""

from __future__ import annotations

from html.parser import HTMLParser

import numpy as np
import pytest

import knotlab as kl
from knotlab.geometry import curvature as C
from knotlab.report import cad_figures as F


class _Resources(HTMLParser):
    """Every URL a page would fetch: src/href of script, link, img, iframe, source, ..."""

    def __init__(self) -> None:
        super().__init__()
        self.urls: list[str] = []
        self.inline_scripts = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("src", "href", "data"):
            if key in a and not (tag == "a" and str(a[key]).startswith("#")):
                self.urls.append(f"{tag} {key}={a[key]}")
        if tag == "script" and "src" not in a:
            self.inline_scripts += 1


def network_resources(html: str) -> list[str]:
    p = _Resources()
    p.feed(html)
    return p.urls


@pytest.fixture(scope="module")
def faired():
    wave, helix = kl.shapes.curve("wave"), kl.shapes.curve("helix")
    gauss = kl.shapes.surface("gauss")
    return {
        "wave": (wave, kl.fair(wave, cooling=0.95, rng=0).shape),
        "helix": (helix, kl.fair(helix, cooling=0.95, rng=0).shape),
        "gauss": (gauss, kl.fair(gauss, cooling=0.95, rng=0).shape),
    }


def test_comb_figure_draws_both_combs_on_one_scale(faired):
    before, after = faired["wave"]
    fig = F.comb_figure(before, after, "wave")
    assert [t.type for t in fig.data] == ["scatter"] * 8
    assert fig.layout.title.text == "wave"
    curves = [t for t in fig.data if t.name == "curve"]
    np.testing.assert_allclose(np.column_stack([curves[1].x, curves[1].y]),
                               C.comb(after).points, atol=1e-12)
    # one tooth scale for both: the longest tooth of either is 20 % of the curve's size
    longest = 0.0
    for comb, curve in zip([t for t in fig.data if t.name == "comb"], curves, strict=True):
        tips = np.column_stack([comb.x, comb.y])
        pts = np.column_stack([curve.x, curve.y])
        longest = max(longest, np.max(np.linalg.norm(tips - pts, axis=1)))
    size = np.linalg.norm(np.ptp(before.control_points, axis=0))
    assert longest == pytest.approx(0.2 * size, rel=1e-12)
    knots = [t for t in fig.data if t.name == "knots"]
    assert len(knots[0].x) == np.unique(before.knots).size
    np.testing.assert_allclose(knots[1].x, after.evaluate(np.unique(after.knots))[:, 0])


def test_comb_figure_of_a_3d_curve_is_a_3d_scene(faired):
    fig = F.comb_figure(*faired["helix"])
    assert {t.type for t in fig.data} == {"scatter3d"}
    assert fig.layout.scene.aspectmode == "data" and fig.layout.scene2 is not None


def test_curvature_figure_is_curvature_against_arc_length(faired):
    before, after = faired["wave"]
    fig = F.curvature_figure(before, after)
    lines = [t for t in fig.data if t.mode == "lines"]
    for trace, shape in zip(lines, (before, after), strict=True):
        _, s, kappa = C.curvature_profile(shape, per_span=32)
        np.testing.assert_array_equal(trace.x, s)
        np.testing.assert_array_equal(trace.y, kappa)
    assert fig.layout.yaxis.title.text == "signed curvature κ"
    assert F.curvature_figure(*faired["helix"]).layout.yaxis.title.text == "curvature |κ|"


@pytest.mark.parametrize("color", ["mean", "gaussian", "zebra"])
def test_patch_figure_colours_by_curvature_or_zebra(faired, color):
    before, after = faired["gauss"]
    fig = F.patch_figure(before, after, "gauss", color=color, per_span=4)
    surfaces = [t for t in fig.data if t.type == "surface"]
    assert len(surfaces) == 2 and fig.layout.scene2 is not None
    for trace, shape in zip(surfaces, (before, after), strict=True):
        u = C.sample_params(shape.knots_u, shape.degree_u, 4)
        v = C.sample_params(shape.knots_v, shape.degree_v, 4)
        sc = C.surface_curvature(shape, u, v)
        np.testing.assert_allclose(trace.z, sc.points[..., 2], atol=1e-12)
        values = np.asarray(trace.surfacecolor, float)
        if color == "zebra":
            assert np.nanmin(values) >= -1 and np.nanmax(values) <= 1
            assert np.nanmin(values) < 0 < np.nanmax(values)
        else:
            want = sc.mean if color == "mean" else sc.gaussian
            np.testing.assert_allclose(values, want, rtol=1e-12, atol=1e-14)
        assert trace.cmin == -trace.cmax  # one symmetric scale about zero
    assert surfaces[0].cmax == surfaces[1].cmax
    buttons = fig.layout.updatemenus[0].buttons
    assert [b.label for b in buttons] == ["mean", "Gaussian", "zebra"]
    assert all(list(b.args[1]) == [0, 2] for b in buttons)  # restyle the two surfaces only


def test_figure_checks():
    c, s = kl.shapes.curve("wave"), kl.shapes.surface("gauss")
    with pytest.raises(TypeError, match="after must be a NurbsCurve"):
        F.comb_figure(c, s)
    with pytest.raises(TypeError, match="before must be a NurbsSurface"):
        F.patch_figure(c, s)
    with pytest.raises(ValueError, match="unknown color 'jet'; valid: mean, gaussian, zebra"):
        F.patch_figure(s, s, color="jet")


def test_pages_open_offline(faired, tmp_path):
    figs = [F.comb_figure(*faired["wave"]), F.patch_figure(*faired["gauss"], per_span=4)]
    fragment = F.figure_html(figs[1], div_id="patch")
    assert "Plotly.newPlot" in fragment and len(fragment) < 1_000_000  # no plotly.js here
    assert "scene2.camera" in fragment  # the two views turn together
    assert "scene2.camera" not in F.figure_html(figs[0])
    page = F.standalone_html(figs, "offline")
    assert network_resources(page) == []
    parser = _Resources()
    parser.feed(page)
    assert parser.inline_scripts >= 3  # plotly.js itself plus one per figure
    assert len(F.plotly_script()) > 1_000_000 and F.plotly_script() in page


def test_the_report_shows_combs_and_shaded_patches_offline(tmp_path):
    import re

    from knotlab.report.build import build_report

    gauss = kl.shapes.surface("gauss")
    state = {"fairing": kl.fair(gauss, cooling=0.9, rng=0), "shape": gauss}
    path = build_report(tmp_path / "r.html", quick=True, sections=("fairing",), state=state,
                        strict=True)
    text = path.read_text(encoding="utf-8")
    assert text.count(F.plotly_script()) == 1  # plotly.js inline, once
    assert network_resources(text) == []
    divs = re.findall(r'<div id="([^"]+)" class="plotly-graph-div"', text)
    n_curves, n_patches = 4, 5  # the paper's shapes: 2 figures per curve, 1 per patch
    assert len(divs) == 2 * n_curves + n_patches + 1  # + the dashboard patch
    assert text.count("curvature comb") >= n_curves and "zebra stripes" in text
    assert "isoparametric lines" not in text  # the oblique wireframe is gone
