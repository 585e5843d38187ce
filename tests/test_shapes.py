"""The paper's test shapes: sizes, determinism, the modeller's jitter, flatness."""

from __future__ import annotations

import numpy as np
import pytest

import knotlab as kl
from knotlab import shapes

SIZES = {"gauss": (7, 7), "rugby": (7, 5), "terrain": (7, 7), "cloth": (7, 7),
         "question-mark": (7, 4)}


def test_names():
    assert shapes.CURVES == ("wave", "helix", "gauss", "circle")
    assert shapes.SURFACES == ("gauss", "rugby", "terrain", "cloth", "question-mark")
    assert kl.shapes is shapes


@pytest.mark.parametrize("name", shapes.CURVES)
def test_curves(name):
    c = shapes.curve(name)
    assert isinstance(c, kl.NurbsCurve) and c.degree == 3
    assert c.dim == (3 if name == "helix" else 2)
    assert np.array_equal(c.knots, kl.default_knots(c.n_basis, 3))
    assert c == shapes.curve(name) == shapes.curve(name, rng=None)  # deterministic default
    other = shapes.curve(name, rng=1)
    assert not np.array_equal(other.control_points, c.control_points)
    # the jitter is a modeller's: small against the net spacing
    spacing = np.median(np.linalg.norm(np.diff(c.control_points, axis=0), axis=1))
    assert np.max(np.abs(other.control_points - c.control_points)) < 0.5 * spacing
    assert 150.0 < kl.energy(c) < 1000.0  # the paper's Table 1 range (204-841 degrees)


@pytest.mark.parametrize("name", shapes.SURFACES)
def test_surfaces(name):
    s = shapes.surface(name)
    assert isinstance(s, kl.NurbsSurface) and s.dim == 3
    assert s.shape == SIZES[name]
    assert (s.degree_u, s.degree_v) == (3, 3)
    a = shapes.surface(name, rng=np.random.default_rng(3))
    b = shapes.surface(name, rng=3)
    assert np.array_equal(a.control_points, b.control_points)
    assert not np.array_equal(a.control_points, s.control_points)
    assert np.array_equal(s.control_points, shapes.surface(name).control_points)
    assert np.isfinite(kl.energy(s)) and kl.energy(s) > 100.0


def test_question_mark_is_flat_in_v():
    q = shapes.surface("question-mark").control_points
    # every v-row of the net is a straight line (collinear points)
    for i in range(q.shape[0]):
        d = q[i, 1:] - q[i, :1]
        assert np.linalg.norm(np.cross(d, d[-1]), axis=1).max() < 1e-12


def test_unknown_names_list_the_valid_ones():
    with pytest.raises(ValueError, match="valid curves: wave, helix, gauss, circle"):
        shapes.curve("spiral")
    with pytest.raises(ValueError, match="valid surfaces: gauss, rugby, terrain, cloth"):
        shapes.surface("wave")


def test_named_finds_the_kind_and_prefers_the_curve():
    kind, shape = shapes.named("wave")
    assert kind == "curve" and shape == shapes.curve("wave")
    assert shapes.named("rugby", rng=3) == ("surface", shapes.surface("rugby", rng=3))
    assert shapes.named("gauss")[0] == "curve"
    assert shapes.named("gauss", "surface")[1] == shapes.surface("gauss")


def test_named_refuses_unknown_names_and_kinds():
    with pytest.raises(ValueError, match="unknown shape 'blob'; valid curves: wave"):
        shapes.named("blob")
    with pytest.raises(ValueError, match="unknown kind 'solid'"):
        shapes.named("wave", "solid")
