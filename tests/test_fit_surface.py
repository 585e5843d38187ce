"""Free-knot surface fits (issue 15): exactness, knot recovery, FITPACK as a peer, the run
object (fit_surface == last result of fit_surface_states, seeds, chunks, bounded work) and the
checks at the boundary."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import knotlab as kl
from knotlab.fitting import _core as C
from knotlab.fitting import _surface_core as SC
from knotlab.fitting import surface as fs
from knotlab.fitting.fitpack import fitpack_lsq_surface


def clamped(interior, degree, lo=0.0, hi=1.0):
    return np.r_[[lo] * (degree + 1), interior, [hi] * (degree + 1)]


def random_surface(rng, ku, kv, degree=(3, 3), dim=1, rational=True):
    nu, nv = len(ku) + degree[0] + 1, len(kv) + degree[1] + 1
    w = rng.uniform(0.5, 2.0, (nu, nv)) if rational else None
    return kl.NurbsSurface(rng.normal(size=(nu, nv, dim)), w, clamped(ku, degree[0]),
                           clamped(kv, degree[1]), *degree)


def values_at(surface, u, v, grid):
    """The surface at the data: a grid, or point by point."""
    if grid:
        return surface.evaluate(u, v)
    return np.concatenate([surface.evaluate([a], [b])[0] for a, b in zip(u, v, strict=True)])


def sample(surface, grid, rng, mu=30, mv=26, m=900, noise=0.0):
    if grid:
        u, v = np.linspace(0, 1, mu), np.linspace(0, 1, mv)
    else:
        u, v = rng.uniform(0, 1, m), rng.uniform(0, 1, m)
        u[:2], v[:2] = (0.0, 1.0), (0.0, 1.0)  # the domain is the unit square
    z = values_at(surface, u, v, grid)
    return u, v, z + rng.normal(0, noise, z.shape)


def franke_data(grid, sigma=0.01, seed=0):
    return kl.data.franke(33 if grid else 1000, grid=grid, noise=sigma, rng=seed)


def fitpack_rss(u, v, z, n_knots, grid):
    """FITPACK's least-squares bicubic on equidistant interior knots (the same counts)."""
    return fitpack_lsq_surface(u, v, z, n_knots, grid=grid)["rss"]


# --------------------------------------------------------------------------------------------
# what the fit must show
# --------------------------------------------------------------------------------------------
@pytest.mark.parametrize("grid", [True, False], ids=["grid", "scattered"])
@pytest.mark.parametrize(("degree", "dim"), [((3, 3), 1), ((2, 3), 3)])
def test_sampled_nurbs_surface_is_reproduced_from_its_knots(grid, degree, dim):
    rng = np.random.default_rng(7)
    ku, kv = [0.3, 0.62], [0.45]
    s = random_surface(rng, ku, kv, degree, dim)
    u, v, z = sample(s, grid, rng)
    res = kl.fit_surface(u, v, z, n_knots=(2, 1), degree=degree, knots0=(ku, kv), rng=0)
    assert res.rss <= 1e-16
    assert (res.surface.degree_u, res.surface.degree_v) == degree
    np.testing.assert_allclose(values_at(res.surface, u, v, grid).reshape(z.shape), z,
                               atol=1e-8)


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "scattered"])
def test_interior_knots_of_a_bspline_surface_are_recovered(grid):
    rng = np.random.default_rng(3)
    ku, kv = [0.3, 0.55], [0.4]
    s = random_surface(rng, ku, kv, rational=False)
    u, v, z = sample(s, grid, rng, mu=40, mv=35, m=1400, noise=1e-3)
    res = kl.fit_surface(u, v, z, n_knots=(2, 1), rational=False, rng=0)
    np.testing.assert_allclose(res.free_knots_u, ku, atol=0.02)
    np.testing.assert_allclose(res.free_knots_v, kv, atol=0.02)
    # the fit reaches the noise: rss about m sigma^2
    assert res.rss < 1.2 * z.size * 1e-6


@pytest.mark.parametrize(("grid", "bound"), [(True, 0.7), (False, 0.8)],
                         ids=["grid", "scattered"])
@pytest.mark.parametrize("rational", [True, False], ids=["nurbs", "bspline"])
def test_franke_beats_fitpack_on_equidistant_knots(grid, bound, rational):
    u, v, z = franke_data(grid)
    ref = fitpack_rss(u, v, z, 4, grid)
    res = kl.fit_surface(u, v, z, n_knots=4, rational=rational, rng=0)
    assert res.rss <= bound * ref, (res.rss, ref)


@pytest.mark.parametrize("grid", [True, False], ids=["grid", "scattered"])
def test_rss_is_the_surface_on_the_data_and_states_carry_surfaces(grid):
    u, v, z = franke_data(grid, seed=2)
    run = kl.fit_surface_states(u, v, z, n_knots=(3, 2), rng=1, n_starts=2)
    states = list(run)
    res = run.result()
    pred = values_at(res.surface, u, v, grid).reshape(z.shape)
    assert res.rss == pytest.approx(np.sum((pred - z) ** 2), rel=1e-9)
    assert res.grid is grid and res.n_knots == (3, 2)
    last = states[-1]
    assert last.rss == res.rss and last.n_knots == (3, 2)
    np.testing.assert_array_equal(last.free_knots_u, res.free_knots_u)
    np.testing.assert_array_equal(last.free_knots_v, res.free_knots_v)
    np.testing.assert_array_equal(last.surface.control_points, res.surface.control_points)
    assert res.surface.domain == ((u.min(), u.max()), (v.min(), v.max()))
    some = states[len(states) // 2]
    assert isinstance(some.surface, kl.NurbsSurface) and some.free_knots.shape == (5,)
    assert res.trace["n_knots"].shape == (len(states), 2)
    assert np.all(np.diff(res.trace["work"]) >= 0)


def test_auto_finds_the_knot_counts_of_a_bspline_surface():
    rng = np.random.default_rng(11)
    s = random_surface(rng, [0.35, 0.6], [0.5], rational=False)
    u, v, z = sample(s, True, rng, mu=36, mv=30, noise=1e-3)
    res = kl.fit_surface(u, v, z, n_knots="auto", rational=False, rng=0)
    crit = res.criterion
    assert crit["name"] == "bic"
    assert res.n_knots == (2, 1)
    assert res.n_knots == tuple(crit["n_knots"][np.argmin(crit["bic"])])
    assert (0, 0) in map(tuple, crit["n_knots"])
    # the walk draws nothing at random: the same for another seed, bit for bit; the pair it
    # picks gets the default fit of that pair (or the walk's own fit, if better)
    other = kl.fit_surface(u, v, z, n_knots="auto", rational=False, rng=1)
    for key in ("n_knots", "rss", "bic"):
        assert np.array_equal(other.criterion[key], crit[key])
    fixed = kl.fit_surface(u, v, z, n_knots=(2, 1), rational=False, rng=1)
    walk = crit["rss"][[tuple(n) for n in crit["n_knots"]].index((2, 1))]
    assert other.rss == min(fixed.rss, walk)


# --------------------------------------------------------------------------------------------
# the run object
# --------------------------------------------------------------------------------------------
def _same(a, b) -> None:
    """Equal to the bit, recursively: dicts, lists, surfaces (their arrays), arrays, numbers."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            _same(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            _same(x, y)
    elif isinstance(a, kl.NurbsSurface):
        for attr in ("control_points", "weights", "knots_u", "knots_v"):
            np.testing.assert_array_equal(getattr(a, attr), getattr(b, attr))
    elif isinstance(a, np.ndarray):
        np.testing.assert_array_equal(a, b)
    else:
        assert a == b


def assert_same_result(a: fs.SurfaceFitResult, b: fs.SurfaceFitResult) -> None:
    """Every field but the wall time, bit for bit."""
    for f in dataclasses.fields(a):
        if f.name != "seconds":
            _same(getattr(a, f.name), getattr(b, f.name))


def _case(name):
    rng = np.random.default_rng(5)
    if name == "grid":
        return franke_data(True, seed=4)
    if name == "scattered":
        return franke_data(False, seed=4)
    s = random_surface(rng, [0.4], [0.3, 0.7], dim=3)
    return sample(s, False, rng, m=500, noise=1e-3)  # "space": points in 3-D


GRID = [
    ("grid", {"n_knots": (2, 3), "rng": 0}),
    ("grid", {"n_knots": 3, "rational": False, "rng": 1, "n_starts": 3}),
    ("grid", {"n_knots": (2, 2), "rng": 2, "knots0": ([0.2, 0.5], [0.4, 0.8]),
              "degree": (2, 3)}),
    ("grid", {"n_knots": "auto", "rational": False, "rng": 0, "max_knots": 2}),
    ("grid", {"n_knots": (0, 1), "rng": 0}),
    ("scattered", {"n_knots": (3, 2), "rng": 3, "max_evaluations": 200}),
    ("scattered", {"n_knots": 2, "rational": False, "rng": 4}),
    ("space", {"n_knots": (1, 2), "rng": 0, "n_starts": 2}),
]


@pytest.mark.parametrize(("name", "options"), GRID,
                         ids=[f"{n}-{i}" for i, (n, _) in enumerate(GRID)])
def test_fit_surface_is_the_last_result_of_fit_surface_states(name, options):
    u, v, z = _case(name)
    run = kl.fit_surface_states(u, v, z, **options)
    assert isinstance(run, fs.SurfaceFitRun) and iter(run) is run
    states = list(run)
    streamed = run.result()
    direct = kl.fit_surface(u, v, z, **options)
    assert_same_result(direct, streamed)
    assert len(states) == len(direct.trace["rss"])
    assert states[-1].rss == direct.rss
    # the same seed again: the same result, bit for bit
    assert_same_result(direct, kl.fit_surface(u, v, z, **options))


def test_result_of_a_partly_consumed_run_is_its_best_state():
    u, v, z = franke_data(True, seed=6)
    run = kl.fit_surface_states(u, v, z, n_knots=3, rational=False, rng=0)
    with pytest.raises(ValueError, match="no state yet"):
        run.result()
    seen = [next(run) for _ in range(15)]
    r = run.result()
    assert r.rss == min(s.rss for s in seen) and r.n_evaluations == seen[-1].n_evaluations
    pred = r.surface.evaluate(u, v)[..., 0]
    assert r.rss == pytest.approx(np.sum((pred - z) ** 2), rel=1e-9)
    for _ in run:
        pass
    assert_same_result(run.result(), kl.fit_surface(u, v, z, n_knots=3, rational=False, rng=0))


@pytest.mark.parametrize("rational", [True, False], ids=["nurbs", "bspline"])
def test_chunks_never_change_the_result(monkeypatch, rational):
    u, v, z = franke_data(False, seed=8)
    options = {"n_knots": (2, 3), "rational": rational, "rng": 2, "n_starts": 2}
    default = kl.fit_surface(u, v, z, **options)
    monkeypatch.setattr(C, "CHUNK_WORK", 200_000)
    run = kl.fit_surface_states(u, v, z, **options)
    states = list(run)
    chunked = run.result()
    assert chunked.rss == default.rss and chunked.n_evaluations == default.n_evaluations
    for attr in ("control_points", "weights", "knots_u", "knots_v"):
        np.testing.assert_array_equal(getattr(chunked.surface, attr),
                                      getattr(default.surface, attr))
    fresh = np.r_[True, np.diff(chunked.trace["iteration"]) > 0]
    fresh_default = np.r_[True, np.diff(default.trace["iteration"]) > 0]
    np.testing.assert_array_equal(chunked.trace["rss"][fresh],
                                  default.trace["rss"][fresh_default])
    assert len(states) > len(default.trace["rss"])


@pytest.mark.parametrize("rational", [True, False], ids=["nurbs-grid", "bspline-scattered"])
def test_states_come_after_bounded_work(rational):
    # a Stop must take effect soon: a state at least every CHUNK_WORK work units plus the
    # fixed-knot solves done back to back (B-spline, lambda0, Elsasser) and one step; above
    # 10 000 points the coarse stage (a thinned copy), then the fine one on all the points
    rng = np.random.default_rng(9)
    if rational:
        u = v = np.linspace(0, 1, 120)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        z = kl.data.franke_function(uu, vv) + rng.normal(0, 0.01, uu.shape)
    else:
        u, v = rng.uniform(0, 1, 60_000), rng.uniform(0, 1, 60_000)
        z = kl.data.franke_function(u, v) + rng.normal(0, 0.01, u.shape)
    n_knots = (5, 5)
    run = kl.fit_surface_states(u, v, z, n_knots=n_knots, rational=rational, rng=0,
                                n_starts=1)
    work = np.array([s.work for s in run])
    data = fs._prepare(u, v, z, None)
    w = SC.work(data, n_knots, (3, 3), rational, sum(n_knots))
    step = 3 * max(w.solve, SC.work(data, n_knots, (3, 3), False).solve) + \
        max(w.normal, w.true_normal)
    gaps = np.diff(np.r_[0, work])
    assert gaps.max() <= C.CHUNK_WORK + step, (gaps.max(), C.CHUNK_WORK + step)
    assert work[-1] > 3 * C.CHUNK_WORK  # the bound is not trivially met


# --------------------------------------------------------------------------------------------
# bad input: clear errors at the boundary, when the run is made
# --------------------------------------------------------------------------------------------
U5 = np.linspace(0, 1, 8)
U6 = np.linspace(0, 1, 9)


@pytest.mark.parametrize(("args", "kwargs", "error", "match"), [
    ((U5, U5, [[1.0] * 8] * 7 + [[1.0] * 7]), {}, ValueError, "z is ragged"),
    ((U5, U5, np.where(np.eye(8) > 0, np.nan, 1.0)), {}, ValueError,
     r"z must be finite; z\[0, 0\]=nan"),
    ((np.r_[U5[:3], np.nan, U5[4:]], U5, np.ones((8, 8))), {}, ValueError,
     r"u must be finite; u\[3\]=nan"),
    ((U5[::-1], U6, np.ones((8, 9))), {}, ValueError,
     r"u must increase strictly; u\[0\]=1.0 >= u\[1\]"),
    ((U5, np.r_[U6[:4], U6[3], U6[5:]], np.ones((8, 9))), {}, ValueError,
     r"v must increase strictly; v\[3\]=0.375 >= v\[4\]=0.375"),
    ((U5[::-1], U5, np.ones((8, 8))), {}, ValueError,
     r"ambiguous data: z of shape \(8, 8\) is a 8 x 8 grid, but u does not increase"),
    ((U5, U5[:6], np.ones((8, 7))), {}, ValueError, "do not fit together"),
    ((U5, U5[:6], np.ones(8)), {}, ValueError, "do not fit together"),
    ((U5, U5, np.ones((8, 6))), {"grid": True}, ValueError, "grid=True needs z of shape"),
    ((U5, U5[:6], np.ones((8, 6))), {"grid": False}, ValueError, "grid=False needs"),
    ((U5, U5, np.ones((8, 8))), {"n_knots": 5}, ValueError, "too few distinct u values"),
    ((U5, np.linspace(0, 1, 30), np.ones((8, 30))), {"n_knots": (3, 4), "degree": (5, 3)},
     ValueError, "too few distinct u values for the knots: 8 < n_basis"),
    ((np.linspace(0, 1, 20), np.linspace(0, 1, 20), np.ones(20)), {"n_knots": (2, 2)},
     ValueError, "too few points for the knots: 20 points < 36"),
    ((U5, U5, np.ones((8, 8))), {"n_knots": "many"}, ValueError, "n_knots must be"),
    ((U5, U5, np.ones((8, 8))), {"n_knots": (1, 2, 3)}, ValueError, "n_knots must be"),
    ((U5, U5, np.ones((8, 8))), {"n_knots": 1.5}, TypeError, "n_knots must be an integer"),
    ((U5, U5, np.ones((8, 8))), {"degree": (3, 0)}, ValueError, r"degree\[1\] must be >= 1"),
    ((U5, U5, np.ones((8, 8))), {"alpha": "1e9"}, TypeError, "alpha must be a number"),
    ((U5, U5, np.ones((8, 8))), {"rational": "no"}, TypeError, "rational must be True"),
    ((U5, U5, np.ones((8, 8))), {"grid": 1}, TypeError, "grid must be True or False"),
    ((U5, U5, [["a"] * 8] * 8), {}, TypeError, "z must be an array of numbers"),
    ((U5, U5, np.ones((8, 8))), {"knots0": 0.5}, TypeError, "knots0 must be a pair"),
    ((U5, U5, np.ones((8, 8))), {"knots0": [0.2, 0.5, 0.7]}, TypeError,
     "knots0 must be a pair"),
    ((U5, U5, np.ones((8, 8))), {"knots0": ([0.5], [0.2, 0.4])}, ValueError,
     r"knots0\[1\] must have n_knots\[1\]=1 values"),
    ((U5, U5, np.ones((8, 8))), {"knots0": ([1.5], [0.4])}, ValueError,
     r"knots0\[0\] must increase strictly inside the data's domain"),
    ((U5, U5, np.ones((8, 8))), {"n_knots": "auto", "knots0": ([0.5], [0.5])}, ValueError,
     "knots0 needs an integer n_knots"),
    ((np.zeros(8), U5, np.ones((8, 8))), {}, ValueError, "u values are all equal"),
    ((U5, U5, np.where(np.eye(8) > 0, 1e160, -1e160)), {}, ValueError, "z values are too large"),
])
def test_bad_input_is_refused_when_the_run_is_made(args, kwargs, error, match):
    options = {"n_knots": 1, **kwargs}
    with pytest.raises(error, match=match):
        kl.fit_surface_states(*args, **options)
    with pytest.raises(error, match=match):
        kl.fit_surface(*args, **options)


def test_square_grid_or_scattered_is_settled_by_grid():
    rng = np.random.default_rng(1)
    u = v = np.linspace(0, 1, 12)
    z = rng.normal(size=(12, 12))
    assert kl.fit_surface(u, v, z, n_knots=1, rng=0, n_starts=1).grid is True
    # the same arrays as 12 scattered points of dimension 12 (on the diagonal: too few
    # points for a 5 x 5 net)
    with pytest.raises(ValueError, match="too few points for the knots: 12 points"):
        kl.fit_surface(u, v, z, n_knots=1, grid=False)
    # unsorted u: no grid, so the shape needs grid=False
    with pytest.raises(ValueError, match="pass grid=False for 12 scattered points"):
        kl.fit_surface(u[::-1], v, z, n_knots=1)
    rng.shuffle(u := u.copy())
    assert kl.fit_surface(u, v, z[:, :3], n_knots=0, degree=2, grid=False, rng=0).grid is False


# --------------------------------------------------------------------------------------------
# knotlab fit DATA.csv --surface, and the graph surface a scalar fit goes into a .3dm as
# --------------------------------------------------------------------------------------------
def _csv(path, u, v, z, header="x,y,z"):
    np.savetxt(path, np.column_stack([u, v, np.reshape(z, (len(u), -1))]), delimiter=",",
               header=header, comments="")
    return str(path)


def _cli(capsys, *argv):
    from knotlab.cli import main

    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_surface_grid_json_is_fit_surface(tmp_path, capsys):
    import json

    u, v, z = franke_data(True, seed=3)
    uu, vv = np.meshgrid(u, v, indexing="ij")
    order = np.random.default_rng(0).permutation(uu.size)  # rows in any order: still a grid
    path = _csv(tmp_path / "franke.csv", uu.ravel()[order], vv.ravel()[order],
                z.ravel()[order])
    code, out, err = _cli(capsys, "fit", path, "--surface", "--knots", "3,2", "--json",
                          "--seed", "4", "--starts", "2")
    assert code == 0 and err == ""
    d = json.loads(out)
    res = kl.fit_surface(u, v, z, n_knots=(3, 2), rng=4, n_starts=2)
    assert d["grid"] is True and d["points"] == z.size and d["n_knots"] == [3, 2]
    assert d["rss"] == res.rss and d["evaluations"] == res.n_evaluations
    assert d["knots"] == list(res.free_knots) and d["knots_v"] == list(res.free_knots_v)
    assert np.array(d["control_points"]).shape == (7, 6, 1)
    assert np.array(d["weights"]).shape == (7, 6) and d["degree"] == [3, 3]
    assert {"iterations", "aic", "bic", "seconds", "full_knots_u"} <= set(d)


def test_cli_surface_scattered_to_3dm_is_the_graph(tmp_path, capsys):
    pytest.importorskip("rhino3dm")
    u, v, z = franke_data(False, seed=5)
    path = _csv(tmp_path / "pts.csv", u, v, z, header="u,v,z")
    out3dm = tmp_path / "fit.3dm"
    code, out, err = _cli(capsys, "fit", path, "--surface", "--knots", "2", "--bspline",
                          "--out", str(out3dm))
    assert code == 0 and err == ""
    assert out.startswith("B-spline surface degree (3, 3), 2 x 2 interior knots, 1000 points "
                          "(scattered)")
    (shape,) = kl.io.read(out3dm)
    assert shape.dim == 3 and shape.meta["name"] == "fit pts"
    fit = kl.fit_surface(u, v, z, n_knots=2, rational=False, rng=0).surface
    (a, b), (c, e) = fit.domain
    s, t = np.linspace(a, b, 7), np.linspace(c, e, 5)
    g = shape.evaluate(s, t)
    np.testing.assert_allclose(g[..., 2], fit.evaluate(s, t)[..., 0], atol=1e-12)
    np.testing.assert_allclose(g[..., 0], np.repeat(s[:, None], 5, 1), atol=1e-12)


@pytest.mark.parametrize(("rows", "argv", "match"), [
    (np.ones((10, 2)), ["--knots", "1"], "--surface needs at least 3 columns"),
    (None, ["--knots", "3,2,1"], "--knots must be N, NU,NV or 'auto' for --surface"),
    (None, ["--knots", "1", "--plot", "x.html"], "--plot does not apply to --surface"),
    (None, ["--knots", "1", "--params", "chord"], "--params does not apply"),
    (None, ["--knots", "9"], "too few points for the knots: 40 points < 169"),
    (None, ["--knots", "1", "--out", "fit.step"], "step"),
])
def test_cli_surface_bad_input_is_one_line_exit_2(tmp_path, capsys, rows, argv, match):
    if rows is None:
        u, v, z = franke_data(False, seed=1)
        rows = np.column_stack([u[:40], v[:40], z[:40]])
    path = tmp_path / "d.csv"
    np.savetxt(path, rows, delimiter=",", header=",".join("abc"[:rows.shape[1]]),
               comments="")
    code, out, err = _cli(capsys, "fit", str(path), "--surface", *argv)
    assert code == 2 and out == "" and err.count("\n") == 1 and match in err, err
    assert not list(tmp_path.glob("fit.*"))


@pytest.mark.parametrize("rational", [False, True])
def test_graph_surface_is_exact(rational):
    rng = np.random.default_rng(2)
    s = random_surface(rng, [0.3, 0.3, 0.7], [0.5], (3, 2), 1, rational)
    s = s.with_knots(s.knots_u * 2 + 1, s.knots_v * 3)
    g = kl.io.graph_surface(s.with_meta(name="f"))
    assert g.dim == 3 and g.meta["name"] == "f" and g.domain == s.domain
    assert (g.degree_u, g.degree_v) == ((4, 3) if rational else (3, 2))
    u, v = np.linspace(1, 3, 23), np.linspace(0, 3, 19)
    p = g.evaluate(u, v)
    np.testing.assert_allclose(p[..., 0], np.repeat(u[:, None], 19, 1), atol=1e-13)
    np.testing.assert_allclose(p[..., 1], np.repeat(v[None, :], 23, 0), atol=1e-13)
    np.testing.assert_allclose(p[..., 2], s.evaluate(u, v)[..., 0], atol=1e-12)
    with pytest.raises(ValueError, match="dim=1"):
        kl.io.graph_surface(g)
    with pytest.raises(TypeError, match="must be a NurbsSurface"):
        kl.io.graph_surface(kl.shapes.curve("wave"))


def test_report_section_franke_against_fitpack(tmp_path):
    import html
    import re

    from knotlab.report.build import build_report

    text = build_report(tmp_path / "r.html", quick=True, sections=["surfaces"],
                        strict=True).read_text(encoding="utf-8")
    m = re.search(r'<table class="data" id="table-5">(.*?)</table>', text, re.S)
    rows = [[html.unescape(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", r, re.S)]
            for r in re.findall(r"<tr>(.*?)</tr>", m.group(1).split("<tbody>", 1)[1], re.S)]
    ratio = {(r[0], r[1].split(" (")[0]): float(r[3]) for r in rows}
    assert ratio[("33 x 33 grid", "free knots, NURBS")] <= 0.7
    assert ratio[("1000 scattered points", "free knots, NURBS")] <= 0.8
    assert ratio[("33 x 33 grid", "free knots, B-spline")] <= 0.7
    assert "Figure 8:" in text and "Figure 8b:" in text and "FITPACK, equidistant knots" in text


def test_franke_data_and_the_fitpack_baseline():
    u, v, z = kl.data.franke(9, rng=0)
    assert u.shape == v.shape == (9,) and z.shape == (9, 9)
    np.testing.assert_array_equal(kl.data.franke(9, noise=0.0)[2],
                                  kl.data.franke_function(*np.meshgrid(u, v, indexing="ij")))
    us, vs, zs = kl.data.franke(50, grid=False, noise=0.0, rng=1)
    assert zs.shape == (50,) and 0 <= us.min() and us.max() <= 1
    np.testing.assert_allclose(zs, kl.data.franke_function(us, vs))
    assert kl.data.franke_function(2 / 9, 2 / 9) == pytest.approx(0.75 + 0.75 * np.exp(
        -(3**2) / 49 - 3 / 10) + 0.5 * np.exp(-(25 + 1) / 4) - 0.2 * np.exp(-4 - 25))
    with pytest.raises(ValueError, match="n must be >= 2"):
        kl.data.franke(1)
    with pytest.raises(TypeError, match="grid must be True or False"):
        kl.data.franke(5, grid="yes")
    ref = fitpack_lsq_surface(us, vs, zs, (1, 2), grid=False)
    s = ref["surface"]
    pred = values_at(s, us, vs, False)[:, 0]
    assert ref["rss"] == pytest.approx(np.sum((pred - zs) ** 2), rel=1e-9)
    np.testing.assert_allclose(ref["knots_v"], np.linspace(vs.min(), vs.max(), 4)[1:-1])
