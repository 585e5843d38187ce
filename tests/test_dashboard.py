"""The dashboard's model objects, driven without a browser or a server."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import knotlab as kl
from dashboard.experiments import CompareModel, SweepModel
from dashboard.models import OWN_SHAPE, FairingModel, FitModel
from dashboard.runner import Runner, Stopped
from dashboard.uploads import parse_shape_upload

# time-bounded waits below must not include compiling a clean clone's kernels
pytestmark = pytest.mark.usefixtures("compiled_kernels")


def _fast(**kw):
    """A fairing model that finishes quickly (fast cooling, high Tmin)."""
    params = dict(cooling=0.99, t_min_ratio=1e-2, every=10, seed=1)
    params.update(kw)
    return FairingModel(**params)


# -- fairing model ---------------------------------------------------------------------------
def test_fairing_step_grows_trace():
    m = _fast()
    assert m.status == "idle" and m.trace["energy"] == []
    got = m.step(3)
    assert len(got) == 3
    assert m.status == "paused"
    assert [len(v) for v in m.trace.values()] == [3] * len(m.TRACE_KEYS)
    assert m.trace["iteration"] == sorted(m.trace["iteration"])
    m.step(2)
    assert len(m.trace["energy"]) == 5
    # best energy never rises and never exceeds the current energy
    best = np.asarray(m.trace["best_energy"])
    assert np.all(np.diff(best) <= 0)
    assert np.all(best <= np.asarray(m.trace["energy"]) + 1e-12)
    assert m.latest is got[-1] or m.latest.iteration > got[-1].iteration


def _same_result(a, b) -> None:
    """Two FairingResults of the same run, field by field."""
    assert (a.energy, a.initial_energy, a.n_iterations, a.n_evaluations, a.t0) == \
        (b.energy, b.initial_energy, b.n_iterations, b.n_evaluations, b.t0)
    np.testing.assert_array_equal(a.free_knots, b.free_knots)
    np.testing.assert_array_equal(a.initial_free_knots, b.initial_free_knots)
    assert a.trace.keys() == b.trace.keys()
    for key in a.trace:
        np.testing.assert_array_equal(a.trace[key], b.trace[key])


def test_fairing_matches_kl_fair():
    """The dashboard's result is the run's own ``run.result()``: exactly kl.fair's."""
    m = _fast(seed=7)
    for _ in range(100):
        m.step(50)
        if m.status == "finished":
            break
    assert m.status == "finished"
    res = kl.fair(m.shape, cooling=0.99, t0="auto", t_min=m.t0_used * 1e-2, rng=7, every=10)
    assert res.t0 == m.t0_used
    _same_result(m.result(), res)


def test_auto_t0_preview_is_the_t0_used():
    m = _fast(seed=3)
    preview = m.preview_t0
    m.step(1)
    assert m.t0_used == preview
    m.t0_auto = False
    m.t0 = 5.0
    assert m.preview_t0 == 5.0
    m.step(1)
    assert m.t0_used == 5.0


def test_thread_run_and_stop():
    m = FairingModel(cooling=0.9999, every=10, seed=2)  # long run: stop must end it
    m.start()
    assert m.status == "running"
    deadline = time.time() + 10
    while not m.drain() and time.time() < deadline:
        time.sleep(0.02)
    assert m.n_states > 0
    m.stop()
    assert m.status == "paused"
    assert m.wait(timeout=2.0), "the worker must exit soon after stop()"
    m.drain()
    n = m.n_states
    time.sleep(0.3)
    assert m.drain() == [] and m.n_states == n, "no state may arrive after the worker exited"
    # resume continues the same run
    last = m.latest.iteration
    m.start()
    deadline = time.time() + 10
    while not m.drain() and time.time() < deadline:
        time.sleep(0.02)
    assert m.latest.iteration > last
    m.dispose()
    assert m.join(timeout=2.0), "the worker thread must exit after dispose()"


def test_run_to_the_end_in_thread():
    m = _fast()
    m.start()
    deadline = time.time() + 20
    while m.status == "running" and time.time() < deadline:
        m.drain()
        time.sleep(0.02)
    assert m.status == "finished"
    assert m.latest.best_energy <= m.initial_energy


def test_reset_clears_and_ignores_old_worker():
    m = FairingModel(cooling=0.9999, every=10)
    m.start()
    time.sleep(0.2)
    m.reset()
    assert m.status == "idle" and m.n_states == 0 and m.latest is None
    assert m.join(timeout=2.0)
    assert m.drain() == []
    assert m.trace["energy"] == []


def test_parameter_change_resets_a_paused_run():
    m = _fast()
    m.step(2)
    m.cooling = 0.995
    assert m.status == "idle" and m.n_states == 0
    m.problem = "Curve: helix"
    assert m.shape.dim == 3


def test_parameter_change_while_running_applies_next_run():
    m = FairingModel(cooling=0.9999, every=10)
    m.start()
    m.metric = "length"
    assert m.status == "running" and "next Run" in m.message
    m.stop()
    m.wait()
    m.start()  # stale: a new run with the new metric
    assert m.metric_label == "Length"
    m.dispose()


def test_two_models_do_not_share_state():
    a, b = _fast(seed=1), _fast(seed=1)
    a.step(4)
    assert b.trace["energy"] == [] and b.latest is None
    b.cooling = 0.98
    assert a.cooling == 0.99 and a.n_states == 4
    assert a._queue is not b._queue and a.trace is not b.trace


def test_bad_settings_show_a_message_not_a_traceback():
    m = _fast(t0_auto=False, t0=1e-6, t_min_ratio=0.5)
    m.metric = "elastic"
    m.problem = "Patch: gauss"  # elastic is a curve-only metric
    m.start()
    assert m.status == "error" and m.message


def test_patch_runs():
    m = _fast(problem="Patch: gauss")
    assert m.is_patch
    m.step(2)
    r = m.readout()
    assert r["knots"].startswith("u: [")
    assert float(r["energy"]) > 0


def test_emcee_sampler_runs():
    m = _fast(sampler="emcee")
    got = m.step(2)
    assert len(got) == 2 and got[-1].n_evaluations > 0


def test_emcee_ignores_metropolis_settings_and_view_disables_them():
    from dashboard.fairing_view import FairingView

    view = FairingView(model=_fast(sweeps=3, move="all"))
    assert not view.w_sweeps.disabled and not view.w_move.disabled
    view.model.sampler = "emcee"
    assert view.w_sweeps.disabled and view.w_move.disabled
    got = view.model.step(2)  # sweeps=3 would be a ValueError for emcee in kl.fair
    assert len(got) == 2 and view.model.status != "error"


def test_readout_has_paper_fields():
    m = _fast()
    r = m.readout()
    assert r["energy"] == r["original"]
    m.step(5)
    r = m.readout()
    assert r["knots"].startswith("[0.00, 0.00, 0.00, 0.00,")
    assert float(r["best"]) <= float(r["original"])


# -- uploads ---------------------------------------------------------------------------------
def test_parse_shape_csv_and_json():
    c = parse_shape_upload(b"x,y\n0,0\n1,1\n2,0\n3,1\n4,0\n", "mine.csv")
    assert isinstance(c, kl.NurbsCurve) and c.n_basis == 5
    j = parse_shape_upload(
        b'{"control_points": [[0,0],[1,2],[2,0],[3,2],[4,0]], "weights": [1,2,1,2,1]}',
        "mine.json")
    assert np.allclose(j.weights, [1, 2, 1, 2, 1])


@pytest.mark.parametrize(("data", "name", "match"), [
    (b"x,y\n0,0\n1\n", "bad.csv", "row 3 has 1 columns"),
    (b"x,y\n0,0\n1,a\n", "bad.csv", "row 3"),
    (b"{", "bad.json", "invalid JSON"),
    (b"[1, 2]", "bad.json", "control_points"),
    (b"x" * (5 * 1024 * 1024 + 1), "big.csv", "5 MB"),
    (b"hello", "shape.txt", ".json or .csv"),
])
def test_parse_shape_rejects(data, name, match):
    with pytest.raises(ValueError, match=match):
        parse_shape_upload(data, name)


def test_own_shape_selected_after_upload():
    m = _fast()
    m.load_own_shape(b"x,y\n0,0\n1,1\n2,0\n3,1\n4,0\n5,1\n", "mine.csv")
    assert m.problem == OWN_SHAPE and m.shape.n_basis == 6
    assert len(m.step(2)) == 2


# -- fit model -------------------------------------------------------------------------------
def test_fit_model_streams_and_improves():
    m = FitModel(dataset="synthetic", n_points=60, n_knots=3, strategy="equidistant", seed=0)
    got = m.step(4)
    assert got and len(m.trace["rss"]) == len(got)
    assert m.chosen.rss == min(m.trace["rss"])
    assert isinstance(m.latest.curve, kl.NurbsCurve)


def test_fit_model_result_is_kl_fit_and_best_is_its_curve():
    """Issue 10.1: the tab's result is the run's own result, and the curve it draws as the
    fit is that result's, while running too (titanium, auto knots, seed 3: the lowest-rss
    state streamed has 11 knots, the fit 7)."""
    m = FitModel(dataset="titanium", auto_knots=True, rational=False, seed=3)
    m.start()
    assert _run_until(m, lambda: m.n_states >= 5)
    m.stop()
    assert m.wait()
    m.drain()  # every state the run made is in; its partial result is what the tab draws
    assert m.result().curve == m.chosen.curve
    m.start()
    assert _run_until(m, lambda: m.status == "finished", timeout=120)
    t, y = m.data
    res = kl.fit(t, y, n_knots="auto", degree=int(m.degree), rational=False, alpha=m.alpha,
                 eps=m.eps, rng=3, strategy=m.strategy)
    got = m.result()
    assert isinstance(got, kl.FitResult)
    assert got.rss == res.rss and got.curve == res.curve and got.n_knots == res.n_knots
    assert m.chosen.curve == res.curve and m.latest.curve == res.curve
    assert min(m.trace["rss"]) < res.rss  # the lowest streamed rss is not the fit's
    assert m.states == []


def test_fit_csv_upload_validation(tmp_path):
    m = FitModel()
    with pytest.raises(ValueError, match="5 MB"):
        m.load_csv(b"0" * (5 * 1024 * 1024 + 10), "big.csv")
    with pytest.raises(ValueError):
        m.load_csv(b"t,y\n0,1\n1,x\n", "bad.csv")
    t = np.linspace(0, 1, 40)
    text = "t,y\n" + "\n".join(f"{a},{np.sin(6 * a)}" for a in t)
    m.load_csv(text.encode(), "good.csv")
    assert m.dataset == "upload" and len(m.data[0]) == 40


def test_fit_models_independent():
    a, b = FitModel(dataset="synthetic", n_points=40), FitModel(dataset="titanium")
    a.step(1)
    assert b.latest is None and len(b.data[0]) != 40


# -- runner machinery ------------------------------------------------------------------------
class _Ints(Runner):
    """A run of plain integers (its trace column ``i``)."""

    TRACE_KEYS = ("i",)

    def _record(self, state):
        return {"i": state}


class _Counter(_Ints):
    def _build(self):
        def gen():
            i = 0
            while True:
                time.sleep(0.01)
                i += 1
                yield i
        return gen()


def test_runner_stops_between_states():
    r = _Counter()
    r.start()
    time.sleep(0.2)
    r.stop()
    assert r.wait(1.0)
    assert r.stop_latency is not None  # measured (figures in the report, never asserted)
    r.drain()
    assert r.trace["i"] == list(range(1, len(r.trace["i"]) + 1))


def test_compare_model_runs():
    m = CompareModel(budget=500, n_seeds=1)
    m.start()
    assert m.wait(timeout=60)
    m.drain()
    assert m.status == "finished", m.message
    assert set(m.table["sampler"]) == {"metropolis", "emcee"}


def test_compare_view_draws_median_and_quartiles_per_sampler():
    import holoviews as hv

    from dashboard.compare_view import CompareView

    view = CompareView(model=CompareModel(budget=500, n_seeds=2))
    view.model.start()
    assert view.model.wait(timeout=60)
    assert view.tick()
    bands = [e for e in view._traces_plot() if isinstance(e, hv.Area)]
    assert sorted(b.label for b in bands) == ["emcee: quartiles", "metropolis: quartiles"]
    lo, hi = bands[0].dimension_values(1), bands[0].dimension_values(2)
    ok = np.isfinite(lo) & np.isfinite(hi)  # NaN before a run's first state
    assert ok.sum() > 10 and (lo[ok] <= hi[ok]).all()


# -- the views, built without a server -------------------------------------------------------
def test_app_builds_and_ticks_without_a_server():
    from dashboard.application import KnotlabApp

    app = KnotlabApp()
    app.__panel__()
    fm = app.fairing.model
    fm.param.update(cooling=0.99, t_min_ratio=1e-2)
    fm.step(3)  # states go to the trace directly; tick() drains the (empty) queue
    fm.start()
    assert fm.wait(20)
    assert app.fairing.tick()
    assert "Knot vector" in app.fairing.readout.object
    assert len(app.fairing.trace_plots.source.data["iteration"]) > 0
    app.fit.model.param.update(dataset="synthetic", n_points=40, n_knots=2,
                               strategy="equidistant")
    app.fit.model.start()
    assert app.fit.model.wait(30)
    assert app.fit.tick()
    assert "RSS" in app.fit.readout.object
    state = app.report_state()
    assert state["fairing"].energy <= state["fairing"].initial_energy
    assert state["fit"].rss > 0 and "fairing.cooling" in state["parameters"]
    app.close()


def test_report_of_the_state_is_self_contained(tmp_path):
    from dashboard.application import write_report
    from dashboard.models import report_state

    fm = _fast()
    fm.step(5)
    fit = FitModel(dataset="synthetic", n_points=40, n_knots=2, strategy="equidistant")
    fit.step(2)
    path = write_report(report_state(fm, fit, CompareModel()))
    text = open(path, encoding="utf-8").read()
    assert "Dashboard" in text and "fairing.cooling" in text
    assert "src=\"static/" not in text and "href=\"static/" not in text


def test_sweep_model_runs_a_grid_and_pivots():
    m = SweepModel(seeds=1)
    with pytest.raises(ValueError, match="two different"):
        m.x = m.y = "k"
        m.grid()
    m.x, m.y = "cooling", "bound"
    m.axes["cooling"], m.axes["bound"] = [0.98, 0.99], [0.25, 0.5]  # a quick 2x2 grid
    m.start()
    assert m.wait(120)
    m.drain()
    assert m.status == "finished", m.message
    piv = m.pivot()
    assert piv.shape == (2, 2) and np.isfinite(piv.to_numpy()).all()


# -- one Runner for every tab (issue 10, item 3; issue 11, item 5) ----------------------------
def _run_until(model, predicate, timeout=30.0):
    deadline = time.time() + timeout
    while not predicate() and time.time() < deadline:
        model.drain()
        time.sleep(0.01)
    model.drain()
    return predicate()


def test_step_right_after_stop_continues_the_same_run():
    """Was: 'generator already executing' (the worker was still inside next())."""
    m = FairingModel(cooling=0.999, every=10, seed=4)
    m.start()
    assert _run_until(m, lambda: m.n_states >= 3)
    m.stop()
    got = m.step(2)  # at once: the state in flight counts as the first
    assert len(got) >= 2 and m.status == "paused"
    m.start()
    assert _run_until(m, lambda: m.status == "finished", timeout=60)
    res = kl.fair(m.shape, cooling=0.999, t0="auto", t_min=m.t0_used * 1e-4, rng=4, every=10)
    # start, stop, step, resume: exactly the result of one uninterrupted run
    _same_result(m.result(), res)
    assert m.latest.iteration == res.n_iterations
    assert m.states == []  # a fairing model keeps the first and latest state only


class _Gated(_Ints):
    """Yields 0 and 1; computing state 1, and the end of the run, waits for ``gate``."""

    def __init__(self, **params):
        super().__init__(**params)
        self.gate = threading.Semaphore(0)
        self.entered = threading.Semaphore(0)  # released when a gated step begins

    def _build(self):
        def gen():
            yield 0
            self.entered.release()
            self.gate.acquire()
            yield 1
            self.entered.release()
            self.gate.acquire()
        return gen()


def test_status_is_paused_at_once_and_a_stopped_run_never_finishes_by_itself():
    m = _Gated()
    m.start()
    assert m.entered.acquire(timeout=10)  # state 1 is in flight
    m.stop()
    assert m.status == "paused"  # at once, while the state is computed
    m.gate.release()
    assert m.wait(10.0)
    m.drain()
    assert m.n_states == 2 and m.latest == 1, "the state in flight at Stop is kept"
    assert m.states_after_stop == 1 and m.states_produced == 2
    assert m.status == "paused"
    m.start()
    assert m.entered.acquire(timeout=10)  # the end of the run is in flight
    m.stop()
    m.gate.release()
    assert m.wait(10.0)
    m.drain()
    assert m.status == "paused", "a stopped run must not turn 'finished' on its own"
    m.start()  # nothing left: Run says so
    assert m.status == "finished" and m.n_states == 2


def test_stop_on_every_tab_and_close_ends_every_thread():
    from dashboard.application import KnotlabApp

    app = KnotlabApp()
    app.fairing.model.param.update(cooling=0.99999, every=10)
    app.fit.model.param.update(dataset="synthetic", n_points=2000, n_knots=20)
    app.compare.model.param.update(budget=50_000, n_seeds=10)
    app.sweep.model.param.update(seeds=5)
    app.fit_surface.model.param.update(dataset="Franke (scattered)", n_scattered=5000,
                                       n_knots_u=15, n_knots_v=15)
    models = app.models
    assert len(models) == 5
    for model in models.values():
        model.start()
        assert model.status == "running", model.message
    time.sleep(0.5)
    assert app.pause_all() == 5
    for tab, model in models.items():
        assert model.status == ("stopped" if tab == "compare" else "paused"), tab
        assert model.wait(30.0), f"{tab}: the state in flight did not end"
        model.drain()
        assert model.status == ("stopped" if tab == "compare" else "paused"), tab
    assert app.compare.model.join(5.0), "a stopped comparison ends its thread"
    n = {tab: m.n_states for tab, m in models.items()}
    time.sleep(0.3)
    for tab, model in models.items():
        model.drain()
        assert model.n_states == n[tab], f"{tab}: a state arrived after Stop"
    for model in (app.fairing.model, app.sweep.model):
        model.start()  # resumable: the same run goes on
    assert _run_until(app.sweep.model, lambda: app.sweep.model.n_states > n["sweep"])
    app.close()
    for tab, model in models.items():
        assert model.join(30.0), f"{tab}: a worker thread outlived close()"
        assert not model.worker_alive


def test_compare_stop_is_honoured_within_a_sampler_state():
    m = CompareModel(budget=50_000, n_seeds=10)  # minutes of work if not stopped
    m.start()
    time.sleep(0.5)
    m.stop()
    assert m.status == "stopped"
    assert m.join(10.0), "the comparison kept running after Stop"
    m.drain()
    assert m.status == "stopped" and m.table is None
    m.budget = 500
    m.n_seeds = 1
    m.start()  # a stopped comparison starts afresh
    assert m.wait(60)
    m.drain()
    assert m.status == "finished" and len(m.table) == 2


def test_interruptible_sampler_is_the_same_sampler():
    from dashboard.experiments import interruptible
    from knotlab.experiments.compare import SAMPLERS, compare_samplers

    shape = kl.shapes.curve("wave")
    plain = compare_samplers(shape, ["metropolis", "emcee"], [0], 600)
    wrapped = compare_samplers(
        shape, {name: interruptible(SAMPLERS[name](), lambda: False)
                for name in ("metropolis", "emcee")}, [0], 600)
    for col in ("best_energy", "n_evaluations", "iterations"):
        np.testing.assert_array_equal(plain[col].to_numpy(), wrapped[col].to_numpy())
    with pytest.raises(Stopped):
        compare_samplers(shape, {"m": interruptible(SAMPLERS["metropolis"](), lambda: True)},
                         [0], 600)


def test_sweep_stops_between_rows_and_resumes_without_loss():
    from knotlab.experiments.sweep import sweep

    m = SweepModel(seeds=2)
    m.axes["cooling"], m.axes["bound"] = [0.98, 0.99], [0.25, 0.5]
    got = m.step(2)  # two rows, then the worker parks between rows
    assert len(got) == 2 and m.status == "paused" and len(m.table) == 2
    m.start()
    assert _run_until(m, lambda: m.status == "finished", timeout=60)
    full = sweep(m.grid(), task="fair", seeds=2, workers=0)
    assert len(m.table) == 8
    np.testing.assert_array_equal(m.table["energy"].to_numpy(), full["energy"].to_numpy())


# -- uploads (issue 11, low items: checked on upload, with knotlab's own checks) --------------
@pytest.mark.parametrize(("data", "name", "error", "match"), [
    (b'{"control_points": ' + b"[" * 100_000 + b"]" * 100_000 + b"}", "deep.json",
     ValueError, "nested too deeply"),
    (b'{"control_points": ' + b"[" * 80 + b"1" + b"]" * 80 + b"}", "deep.json",
     ValueError, "control_points"),
    (b"x,y,z,u\n" + b"".join(b"%d,%d,0,1\n" % (i, i % 2) for i in range(6)), "dim4.csv",
     ValueError, "1 to 3 coordinates"),
    (b"x,y\n0,0\n1,1\n2,0\n3,1\n", "four.csv", ValueError, "no interior knots"),
    (b'{"control_points": [[0,0],[1,2],[2,0],[3,2],[4,0]], "degree": 2.7}', "d.json",
     TypeError, "degree must be an integer, got 2.7"),
    (b'{"control_points": [[0,0],[1,2],[2,0],[3,2],[4,0]], "degree": true}', "d.json",
     TypeError, "degree must be an integer, got True"),
    (b'{"control_points": [[[0,0,0]]], "degree_u": 1.5}', "p.json", TypeError, "degree_u"),
])
def test_shape_upload_refused_at_once(data, name, error, match):
    with pytest.raises(error, match=match) as info:
        parse_shape_upload(data, name)
    assert str(info.value).startswith(f"{name}: ")


def test_refused_shape_upload_leaves_the_model_as_it_was():
    m = _fast()
    with pytest.raises(ValueError, match="no interior knots"):
        m.load_own_shape(b"x,y\n0,0\n1,1\n2,0\n3,1\n", "four.csv")
    assert m.problem == "Curve: wave" and m.status == "idle"


def test_messages_quoting_user_data_are_escaped():
    from dashboard.fit_view import FitView
    from dashboard.views import text

    view = FitView()
    view.model.dataset = "upload"
    name = "script<img src=x onerror=alert(1)>.csv"
    event = type("E", (), {"new": {name: "t,y\n0,1\n1,<b>bold</b><script>alert(2)</script>\n"}})
    view._upload(event)
    shown = view.message.object
    assert "<b>" not in shown and "<img" not in shown and "<script>" not in shown
    assert text(name) in shown and "&lt;b&gt;bold&lt;/b&gt;" in shown


def test_one_projection_for_the_app_and_its_report():
    """Issue 10: 3-D shapes were drawn at 30° in the app and 40° in the report."""
    from dashboard import plots
    from knotlab.report.figures import project

    helix = kl.shapes.curve("helix")
    pts = helix.evaluate(np.linspace(*helix.domain, 50))
    x, y = plots.project(pts)
    np.testing.assert_array_equal(np.column_stack([x, y]), project(pts))
    frame = plots.curve_frame(helix, helix)
    np.testing.assert_array_equal(np.column_stack(frame["control"]),
                                  project(helix.control_points))


def test_a_long_knot_vector_is_shown_by_its_ends():
    from dashboard.models import vector_text

    assert vector_text([0, 1, 2], "{:.1f}") == "[0.0, 1.0, 2.0]"
    text = vector_text(np.arange(20_004), "{:.0f}")
    assert text.startswith("[0, 1, 2,") and text.endswith("20002, 20003]")
    assert "(19980 more)" in text and len(text) < 300


# -- the server's command ----------------------------------------------------------------------
def test_a_fresh_install_is_served_at_once_and_compiles_in_a_child(tmp_path):
    """An empty numba cache: no --setup (the page does not wait a minute or two for the
    kernels); a filled cache: --setup loads them before the server listens."""
    from dashboard import serve

    empty, filled = tmp_path / "empty", tmp_path / "filled"
    empty.mkdir()
    (filled / "knotlab" / "fairing").mkdir(parents=True)
    assert not serve.cache_is_warm({"NUMBA_CACHE_DIR": str(empty)})
    assert not serve.cache_is_warm({"NUMBA_CACHE_DIR": str(tmp_path / "none")})
    assert not serve.cache_is_warm({"NUMBA_CACHE_DIR": str(filled)})
    (filled / "knotlab" / "fairing" / "_kernels.full_energy-1.py311.nbi").write_bytes(b"")
    assert serve.cache_is_warm({"NUMBA_CACHE_DIR": str(filled)})
    assert "--setup" in serve.command(5006) and "--setup" not in serve.command(5006, setup=False)
    assert serve.command(5006, setup=False) == [a for a in serve.command(5006)
                                                 if a not in ("--setup", str(serve.SETUP))]


def test_the_warm_up_waits_for_the_preload_child(monkeypatch):
    import subprocess
    import sys

    from dashboard import application, serve

    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(0.5)"])
    monkeypatch.setenv(serve.PRELOAD_PID, str(child.pid))
    t = time.perf_counter()
    application._wait_for_preload_child()
    assert time.perf_counter() - t >= 0.3 and child.poll() is not None
    monkeypatch.setenv(serve.PRELOAD_PID, str(child.pid))  # reaped already: no wait, no error
    application._wait_for_preload_child()
