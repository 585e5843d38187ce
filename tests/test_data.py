"""Bundled data sets and CSV input."""

from __future__ import annotations

import numpy as np
import pytest

import knotlab as kl
from knotlab.data import read_csv, titanium, w_form


def test_titanium_is_de_boors_data():
    x, y = titanium()
    assert x.shape == y.shape == (49,)
    np.testing.assert_array_equal(x, np.arange(595.0, 1076.0, 10.0))
    assert y[x == 695][0] == 0.644  # not the 0.664 of one public copy
    ref = np.loadtxt(__import__("importlib.resources").resources.files("knotlab")
                     .joinpath("datasets/titanium.csv"), delimiter=",", skiprows=1)
    np.testing.assert_array_equal(y, ref[:, 1])
    assert kl.data.titanium is titanium


def test_w_form_shape_noise_and_seed():
    t, p = w_form()
    assert t.shape == (75,) and p.shape == (75, 2)
    _, clean = w_form(noise=0.0)
    np.testing.assert_allclose(clean[:, 1], np.cos(np.pi * clean[:, 0]))
    _, a = w_form(rng=3)
    _, b = w_form(rng=3)
    np.testing.assert_array_equal(a, b)
    dev = np.abs(a - clean)
    assert dev.max() <= 0.1 and dev.max() > 0.05
    assert w_form(n=10, noise=0.5, rng=1)[1].shape == (10, 2)


@pytest.mark.parametrize(("kwargs", "exc", "match"), [
    ({"n": 1}, ValueError, "n must be >= 2, got 1"),
    ({"n": 5.0}, TypeError, "n must be an integer, got 5.0"),
    ({"n": True}, TypeError, "n must be an integer, got True"),
    ({"noise": -0.1}, ValueError, "noise must be >= 0, got -0.1"),
    ({"noise": float("nan")}, ValueError, "noise must be a number, got nan"),
    ({"noise": float("inf")}, ValueError, "noise must be finite, got inf"),
    ({"noise": "0.1"}, TypeError, "noise must be a number, got '0.1'"),
])
def test_w_form_bad_input(kwargs, exc, match):
    with pytest.raises(exc, match=match):
        w_form(**kwargs)


def test_read_csv_roundtrip(tmp_path):
    f = tmp_path / "d.csv"
    f.write_text("t,x,y\n0,1,2\n0.5, 3 ,4\n\n1,5,6e-1\n")
    t, p = read_csv(f)
    np.testing.assert_array_equal(t, [0, 0.5, 1])
    np.testing.assert_array_equal(p, [[1, 2], [3, 4], [5, 0.6]])
    t, p = read_csv(str(f))
    assert p.shape == (3, 2)


@pytest.mark.parametrize(("text", "match"), [
    ("", "empty file"),
    ("\n\n", "empty file"),
    ("t,x\n", r"no data rows after the header \(line 1\)"),
    ("t\n1\n", "line 1: the header must name at least 2 columns"),
    ("t,x\n0,1\n1,abc\n", r"line 3, column 2 \('x'\): not a number: 'abc'"),
    ("t,x\n0,1\nnan,2\n", r"line 3, column 1 \('t'\): not finite: 'nan'"),
    ("t,x\n0,1\n1,inf\n", r"line 3, column 2 \('x'\): not finite"),
    ("t,x\n0,1\n1,2,3\n", "line 3: expected 2 fields like the header, got 3"),
    ("t,x\n0,\n", r"line 2, column 2 \('x'\): not a number: ''"),
])
def test_read_csv_errors_name_row_and_column(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(ValueError, match=match):
        read_csv(f)


def test_read_csv_missing_file_and_binary(tmp_path):
    with pytest.raises(OSError):
        read_csv(tmp_path / "missing.csv")
    with pytest.raises(OSError):
        read_csv(tmp_path)
    f = tmp_path / "bin.csv"
    f.write_bytes(b"\xff\xfe\x00garbage\x00\x81")
    with pytest.raises(ValueError, match=r"not a readable CSV file|not a number|header"):
        read_csv(f)


def test_surface_rows_find_a_grid_in_any_row_order_and_else_keep_the_points():
    g = np.random.default_rng(4)
    uu, vv = np.meshgrid([0.0, 0.5, 1.0], [0.0, 0.3, 0.6, 1.0], indexing="ij")
    z = np.sin(uu + 2 * vv)
    order = g.permutation(uu.size)
    u, v, zr = uu.ravel()[order], vv.ravel()[order], z.ravel()[order, None]
    au, av, zg, grid = kl.data.surface_rows(u, v, zr)
    assert grid and np.array_equal(au, [0.0, 0.5, 1.0]) and np.array_equal(av, [0, .3, .6, 1])
    assert np.array_equal(zg, z)
    # two values per row: a grid of 2-vectors
    _, _, z2, grid = kl.data.surface_rows(u, v, np.c_[zr, 2 * zr])
    assert grid and z2.shape == (3, 4, 2) and np.array_equal(z2[..., 1], 2 * z)
    # a pair twice (and one missing): scattered points, as given
    u2 = u.copy()
    u2[u2 == 1.0] = 0.5
    su, sv, sz, grid = kl.data.surface_rows(u2, v, zr)
    assert not grid and su is u2 and sv is v and np.array_equal(sz, zr[:, 0])
