"""The dashboard in a real browser (playwright + Debian's chromium, see conftest.py).

Measured figures (first page, updates per second, stop latency as seen in the page) are
printed, never asserted; run with ``-s`` to see them.
"""

from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from playwright.sync_api import TimeoutError as PlaywrightTimeout

pytestmark = pytest.mark.ui

# How long the page may take to show what the server sent: a headless chromium beside other
# jobs on this 2-core machine has been seen drawing updates seconds late (a deadline for the
# page, never for the server: the server's own timings are checked in its log).
UPDATE_DEADLINE = 20.0
UPDATE_MS = 1000 * UPDATE_DEADLINE
# The same for a Plotly 3-D view (the shaded patch, the fitted surface): its WebGL render runs
# on software GL here and took 6-33 s per figure at load 5-8 (measured with Plotly.react alone).
PLOTLY_DEADLINE = 120.0
PLOTLY_MS = 1000 * PLOTLY_DEADLINE


def _wait_change(read, old: str, timeout: float, poll: float = 0.1) -> str:
    """Poll (gently: every query walks the page's shadow roots) until ``read()`` changes."""
    deadline = time.perf_counter() + timeout
    while time.perf_counter() < deadline:
        new = read()
        if new != old:
            return new
        time.sleep(poll)
    return read()


# counts, inside the page, how often the readout's text changes in 2 s (sampled every 40 ms,
# so at most 25 per second are seen). Each update re-renders the readout pane (a new element),
# so every sample searches the page again, through the shadow roots.
COUNT_UPDATES = """() => new Promise(resolve => {
    const deep = node => {
        const hit = node.querySelector('.iteration-value');
        if (hit) return hit;
        for (const child of node.querySelectorAll('*')) {
            if (child.shadowRoot) { const h = deep(child.shadowRoot); if (h) return h; }
        }
        return null;
    };
    const read = () => { const e = deep(document); return e ? e.textContent : ''; };
    let last = read(), n = 0;
    const id = setInterval(() => { const v = read(); if (v !== last) { n += 1; last = v; } }, 40);
    setTimeout(() => { clearInterval(id); resolve(n); }, 2000);
})"""


def _plotly_drawn(page, selector: str) -> None:
    """Wait until a Plotly view has rendered: its svg is there (PLOTLY_DEADLINE), then two
    animation frames have passed (its WebGL frame is drawn in one; until then the page's main
    thread is busy and every other query of the page would wait for it)."""
    page.locator(f"{selector} .main-svg").first.wait_for(timeout=PLOTLY_MS)
    page.evaluate("() => new Promise(r => requestAnimationFrame(() => requestAnimationFrame(r)))")


def _patch_drawn(page) -> None:
    """Wait until the shaded patch shows the state the readout shows (its title names the
    iteration), and has rendered (:func:`_plotly_drawn`)."""
    readout = page.locator(".iteration-value").first
    title = page.locator(".patch-view .gtitle").first

    def same() -> bool:  # both read afresh: a state still in flight reaches both
        return f"iteration {readout.inner_text()}:" in (title.text_content() or "")

    assert _wait_for(same, timeout=PLOTLY_DEADLINE), (
        f"the patch view shows {title.text_content()!r}, the readout iteration "
        f"{readout.inner_text()}")
    _plotly_drawn(page, ".patch-view")


def _wait_for(predicate, timeout: float, poll: float = 0.1) -> bool:
    """Poll until ``predicate()`` is true; returns its last value."""
    deadline = time.perf_counter() + timeout
    while not predicate():
        if time.perf_counter() > deadline:
            return False
        time.sleep(poll)
    return True


def _tab(page, title: str):
    return page.locator(".bk-tab", has_text=title).first


def _click(page, name: str) -> None:
    page.get_by_role("button", name=name).first.click()


def _stop(page) -> None:
    """Make sure the run is not running: press Stop unless it ended; the page must say so."""
    button = page.get_by_role("button", name="■ Stop").first
    if button.is_enabled():
        try:
            button.click(timeout=5000)
        except PlaywrightTimeout:  # it ended meanwhile: Stop is disabled when not running
            pass
    status = page.locator(".run-status").first
    _wait_change(lambda: status.inner_text(), "running", timeout=UPDATE_DEADLINE)
    assert status.inner_text() in ("paused", "finished")


def test_first_page_has_no_console_errors(app_page, server):
    p = app_page()
    seconds = p.open()
    since_start = time.perf_counter() - server["start"]
    print(f"\nfirst page: {seconds:.2f} s after the request, {since_start:.2f} s after "
          f"`panel serve` started (listening after {server['listening']:.2f} s)")
    time.sleep(1.0)  # late errors (websocket, rendering)
    p.shot("fairing_idle")
    assert p.errors == []
    assert "Knot vector" in p.text(".readout")
    assert p.text(".energy-value") == p.text(".original-value")
    assert p.page.locator(".run-status").first.inner_text() == "idle"


def test_sliders_found_by_label(app_page):
    p = app_page()
    p.open()
    page = p.page
    cooling = page.get_by_text(re.compile(r"^Cooling rate:")).first
    assert cooling.inner_text().strip() == "Cooling rate: 0.99900"
    assert page.get_by_text(re.compile(r"^Final temperature Tmin")).first.is_visible()
    assert page.get_by_text(re.compile(r"^Boltzmann constant k")).first.is_visible()
    # auto T0 shows the value it picked
    note = p.text(".t0-value")
    assert float(note) > 0
    # the manual T0 slider appears when auto is switched off
    assert page.get_by_text("auto: 80 % acceptance").first.is_visible()
    page.get_by_role("checkbox").first.click()  # the first checkbox: auto T0
    t0 = page.get_by_text(re.compile(r"^Initial temperature T0:")).first
    t0.wait_for(timeout=UPDATE_MS)
    # cooling: 0.999 and 0.9999 display differently (keyboard: 20 steps of 0.05 in -log10(1-r))
    _slow_cooling(page)
    # alpha on the fit tab
    _tab(page, "Free-knot fit").click()
    alpha = page.get_by_text(re.compile(r"^Alpha \(order penalty α\):")).first
    alpha.wait_for(timeout=UPDATE_MS)
    assert "1.0e+9" in alpha.inner_text()
    p.shot("fit_idle")


def _slow_cooling(page) -> None:
    """Cooling rate 0.9999 (a run of about 90 000 iterations, so Stop comes first)."""
    handle = page.locator(".noUi-handle").first
    handle.focus()
    for _ in range(20):
        handle.press("ArrowRight")
    page.get_by_text("Cooling rate: 0.99990").first.wait_for(timeout=UPDATE_MS)


def test_run_changes_energy_stop_freezes(app_page, server):
    p = app_page()
    p.open()
    _slow_cooling(p.page)
    before = p.text(".energy-value")
    t = time.perf_counter()
    _click(p.page, "▶ Run")
    after = _wait_change(lambda: p.text(".energy-value"), before, timeout=UPDATE_DEADLINE)
    first_change = time.perf_counter() - t
    assert after != before, "the energy readout did not change after Run"
    # update rate: changes of the readout seen by the page itself in 2 s
    rate = p.page.evaluate(COUNT_UPDATES) / 2.0
    p.shot("fairing_running")
    # "paused" shows at once; the state in flight still comes after it: the page must come to
    # show the run's last state (the server's log) and stay there
    confirmed, _, _ = _stop_and_measure(
        p, server, "fairing", lambda: f"iteration {p.text('.iteration-value')}")
    frozen = p.text(".energy-value"), p.text(".iteration-value")
    time.sleep(1.0)
    print(f"\nfirst energy change {first_change:.2f} s after Run; {rate:.1f} readout "
          f"updates/s while running; Stop confirmed in the page {confirmed:.3f} s after "
          f"the click")
    assert (p.text(".energy-value"), p.text(".iteration-value")) == frozen
    assert p.errors == []


def test_second_session_is_independent(app_page, server):
    a, b = app_page(), app_page()
    a.open()
    b.open()
    _slow_cooling(a.page)
    _click(a.page, "▶ Run")
    _wait_change(lambda: a.text(".iteration-value"), "0", timeout=UPDATE_DEADLINE)
    time.sleep(0.5)
    assert a.text(".iteration-value") != "0"
    assert b.text(".iteration-value") == "0"
    assert b.page.locator(".run-status").first.inner_text() == "idle"
    _stop_and_measure(a, server, "fairing", lambda: f"iteration {a.text('.iteration-value')}")
    # a change in b leaves a alone (a shows its run's last state: Stop's state in flight came)
    knots_a, knots_b = a.text(".knots-value"), b.text(".knots-value")
    b.page.get_by_role("combobox").first.select_option(label="Curve: helix")
    new_b = _wait_change(lambda: b.text(".knots-value"), knots_b, timeout=UPDATE_DEADLINE)
    assert new_b.count(",") > knots_b.count(",")  # helix: 13 control points, wave: 9
    assert a.text(".knots-value") == knots_a
    assert a.page.get_by_role("combobox").first.input_value() == "Curve: wave"
    b.shot("second_session_helix")
    assert a.errors == [] and b.errors == []


def test_patch_and_fit_and_compare_render(app_page):
    p = app_page()
    p.open()
    p.page.get_by_role("combobox").first.select_option(label="Patch: gauss")
    p.page.get_by_text("Knot vectors").first.wait_for(timeout=UPDATE_MS)
    _patch_drawn(p.page)  # shaded
    _click(p.page, "▶ Run")
    _wait_change(lambda: p.text(".iteration-value"), "0", timeout=UPDATE_DEADLINE)
    time.sleep(1.0)
    _stop(p.page)
    _patch_drawn(p.page)  # redrawn once the run paused
    p.shot("fairing_patch")
    _tab(p.page, "Free-knot fit").click()
    # the fit's controls first: a finished fairing's "▶ Run" is in the sidebar until then
    p.page.get_by_text(re.compile(r"^Interior knots:")).first.wait_for(timeout=UPDATE_MS)
    p.page.locator(".rss-value").first.wait_for(timeout=UPDATE_MS)
    _click(p.page, "▶ Run")
    _wait_change(lambda: p.text(".rss-value"), "–", timeout=UPDATE_DEADLINE)
    time.sleep(2.0)
    _stop(p.page)
    assert p.text(".rss-value") != "–"
    p.shot("fit_running")
    # an uploaded CSV is validated with a message in the page
    p.page.get_by_role("combobox").first.select_option(label="upload")
    p.page.locator("input[type=file]").first.set_input_files(files=[{
        "name": "bad.csv", "mimeType": "text/csv", "buffer": b"t,y\n0,1\n1,oops\n"}])
    p.page.get_by_text("Could not use the file").first.wait_for(timeout=UPDATE_MS)
    assert "bad.csv" in p.page.get_by_text("Could not use the file").first.inner_text()
    rows = "\n".join(f"{i / 49:.4f},{(i / 49) ** 2:.5f}" for i in range(50))
    p.page.locator("input[type=file]").first.set_input_files(files=[{
        "name": "good.csv", "mimeType": "text/csv", "buffer": f"t,y\n{rows}\n".encode()}])
    p.page.get_by_text("50 data points").first.wait_for(timeout=UPDATE_MS)
    _tab(p.page, "Compare samplers").click()
    _click(p.page, "▶ Compare")
    p.page.get_by_text("evaluations to within").first.wait_for(timeout=60000)
    time.sleep(0.5)
    p.shot("compare")
    assert p.errors == []


def test_report_download_opens_offline(app_page, tmp_path: Path, browser):
    p = app_page()
    p.open()
    _click(p.page, "▶ Run")
    _wait_change(lambda: p.text(".iteration-value"), "0", timeout=UPDATE_DEADLINE)
    time.sleep(0.5)
    _stop(p.page)
    with p.page.expect_download(timeout=60000) as info:
        p.page.get_by_role("button", name="Download report").first.click()
    path = tmp_path / "report.html"
    info.value.save_as(path)
    text = path.read_text(encoding="utf-8")
    assert "Dashboard" in text
    assert not re.search(r"<script[^>]+src=[\"']https?:", text), "report loads a remote script"
    assert not re.search(r"<link[^>]+href=[\"']https?:", text), "report loads a remote style"
    # open it with the network switched off: no errors, the figures render
    ctx = browser.new_context()
    ctx.set_offline(True)
    page = ctx.new_page()
    errors: list[str] = []
    page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
    page.on("requestfailed", lambda r: errors.append(f"request failed: {r.url}"))
    page.goto(path.as_uri())
    page.locator("canvas").first.wait_for(timeout=20000)
    ctx.close()
    assert errors == []
    assert p.errors == []


def _log_lines(server) -> list[str]:
    return server["log"].read_text(errors="replace").splitlines()


def _log_line(server, text: str, timeout: float, since: int = 0) -> str:
    """The first line of the server log after line ``since`` containing ``text``; waits up to
    ``timeout`` s."""
    deadline = time.time() + timeout
    while True:
        line = next((ln for ln in _log_lines(server)[since:] if text in ln), "")
        if line or time.time() > deadline:
            return line
        time.sleep(0.2)


def _status(page) -> str:
    return page.locator(".run-status:visible").first.inner_text()


def _max_sliders(page, which=None) -> None:
    """Sliders of the sidebar (all, or the indices ``which``) to their maximum (key End)."""
    handles = page.locator(".noUi-handle:visible")
    for i in range(handles.count()) if which is None else which:
        handles.nth(i).focus()
        handles.nth(i).press("End")


def _stop_and_measure(p, server, tab: str, read, expect: str = "paused"):
    """Press Stop; returns the seconds until the page shows ``expect``, the states the run
    produced in all, and the seconds the server's run took to stop (its log).

    Then: the server says at most the state in flight at Stop came after it, and names the
    last state; the page comes to show exactly that state (``read()``, in the server's words)
    and stays there.
    """
    since = len(_log_lines(server))
    t = time.perf_counter()
    _click(p.page, "■ Stop")
    shown = _wait_change(lambda: _status(p.page), "running", timeout=UPDATE_DEADLINE,
                         poll=0.02)
    seconds = time.perf_counter() - t
    assert shown == expect, f"{tab}: the page shows {shown!r} after Stop, not {expect!r}"
    line = _log_line(server, f"knotlab {tab}: the run stopped", timeout=10.0, since=since)
    got = re.search(r"stopped ([0-9.]+) s after Stop \((\d+) state\(s\) after it, (\d+) in "
                    r"all; the last: (.*)\)$", line)
    assert got, f"{tab}: the server did not report the stop: {line!r}"
    latency, after, total, last = (float(got.group(1)), int(got.group(2)), int(got.group(3)),
                                   got.group(4))
    assert after <= 1, f"{tab}: {after} states came after Stop (at most the one in flight)"
    if read is not None:
        _wait_for(lambda: read() == last, timeout=UPDATE_DEADLINE)
        assert read() == last, f"{tab}: the page shows {read()!r}, the run ended at {last!r}"
        time.sleep(2.0)
        assert read() == last, f"{tab}: the page kept changing after Stop"
    assert _status(p.page) == expect, f"{tab}: a stopped run changed its status"
    return seconds, total, latency


def test_stop_works_on_every_tab(app_page, server):
    """Issue 10, item 3: every tab has Run/Stop, one Runner; printed: Stop as seen in the
    page (click to badge) and in the server (the state in flight ended)."""
    p = app_page()
    p.open()
    page = p.page
    seen = {}
    _slow_cooling(page)
    t = time.perf_counter()
    _click(page, "▶ Run")
    _wait_change(lambda: p.text(".iteration-value"), "0", timeout=UPDATE_DEADLINE, poll=0.02)
    first = time.perf_counter() - t
    time.sleep(1.0)
    seen["fairing"], _, _ = _stop_and_measure(
        p, server, "fairing", lambda: f"iteration {p.text('.iteration-value')}")

    _tab(page, "Free-knot fit").click()
    page.locator(".rss-value").first.wait_for(timeout=UPDATE_MS)
    page.get_by_role("combobox").first.select_option(label="synthetic")
    page.get_by_text(re.compile(r"^Samples \(synthetic data\)")).first.wait_for(timeout=UPDATE_MS)
    _max_sliders(page, which=(1, 2))  # 2000 samples, 30 knots
    page.get_by_text("2000 data points").first.wait_for(timeout=UPDATE_MS)
    page.get_by_role("combobox").nth(1).select_option(label="slow")  # 30 ms a state: ~5 s
    _click(page, "▶ Run")
    _wait_change(lambda: p.text(".rss-value"), "–", timeout=UPDATE_DEADLINE)
    time.sleep(1.0)
    seen["fit"], _, _ = _stop_and_measure(p, server, "fit", lambda: f"rss {p.text('.rss-value')}")

    _tab(page, "Compare samplers").click()
    page.get_by_role("button", name="▶ Compare").first.wait_for(timeout=UPDATE_MS)
    _max_sliders(page)  # 50 000 evaluations x 10 seeds: minutes, unless stopped
    page.get_by_text("50000").first.wait_for(timeout=UPDATE_MS)
    _click(page, "▶ Compare")
    _wait_change(lambda: _status(page), "idle", timeout=UPDATE_DEADLINE)
    time.sleep(1.0)
    seen["compare"], _, _ = _stop_and_measure(p, server, "compare", None, "stopped")
    assert page.get_by_text("evaluations to within").count() == 0

    _tab(page, "Sweep explorer").click()
    page.get_by_role("button", name="▶ Sweep").first.wait_for(timeout=UPDATE_MS)
    _max_sliders(page)  # 5 seeds per cell: 100 runs
    page.get_by_text(re.compile(r"^Seeds per cell: 5")).first.wait_for(timeout=UPDATE_MS)
    _click(page, "▶ Sweep")
    done = page.locator(".runs-done").first
    done.wait_for(timeout=20000)
    _wait_change(lambda: done.inner_text(), "0", timeout=20.0)
    seen["sweep"], total, _ = _stop_and_measure(p, server, "sweep",
                                             lambda: f"runs {done.inner_text()}")
    assert int(done.inner_text()) == total < 100, "the page shows every row the run made"
    _click(page, "▶ Resume")  # a sweep resumes where it stopped
    n = done.inner_text()
    _wait_change(lambda: done.inner_text(), n, timeout=20.0)
    _click(page, "■ Stop")
    _wait_change(lambda: _status(page), "running", timeout=UPDATE_DEADLINE)
    p.shot("sweep_stopped")
    log = server["log"].read_text(errors="replace")
    in_server = {tab: re.findall(rf"knotlab {tab}: the run stopped ([0-9.]+) s", log)
                 for tab in seen}
    print(f"\nfirst readout {first:.2f} s after Run; Stop shown in the page after "
          + ", ".join(f"{tab} {s:.3f} s" for tab, s in seen.items())
          + "; the state in flight ended after (server) "
          + ", ".join(f"{tab} {v[-1] if v else '?'} s" for tab, v in in_server.items()))
    assert all(in_server.values()), f"a run did not report its stop: {in_server}"
    assert p.errors == []


def test_closing_the_tab_ends_its_runs(app_page, server):
    p = app_page()
    p.open()
    page = p.page
    _slow_cooling(page)
    _click(page, "▶ Run")
    _wait_change(lambda: p.text(".iteration-value"), "0", timeout=UPDATE_DEADLINE)
    _tab(page, "Compare samplers").click()
    page.get_by_role("button", name="▶ Compare").first.wait_for(timeout=UPDATE_MS)
    _max_sliders(page)
    _click(page, "▶ Compare")
    _wait_change(lambda: _status(page), "idle", timeout=UPDATE_DEADLINE)
    assert _status(page) == "running"
    since = len(_log_lines(server))
    p.close()
    line = _log_line(server, "its page disconnected; paused 2 running run", timeout=10.0,
                     since=since)
    assert line, "the closed page's runs were not paused within 10 s"
    session = re.search(r"knotlab session (\S+):", line).group(1)
    # Bokeh discards the session after dashboard.serve.SESSION_LIFETIME_MS; then every
    # thread of it ends
    ended = _log_line(server, f"knotlab session {session}: every worker thread has exited",
                      timeout=60.0)
    assert ended, "the closed session's worker threads did not all exit"


def test_page_with_a_slow_websocket_loads_everything_from_the_server(app_page):
    """Regression (issue 10): a browser that connects its websocket seconds after the page
    (a loaded machine) got a second session whose models linked Panel's CDN."""
    p = app_page()

    def slow(route) -> None:
        time.sleep(3.0)  # BokehJS arrives 3 s late: the websocket opens after that
        route.continue_()

    p.page.route(re.compile(r"/static/js/bokeh\.min\.js"), slow)
    p.open()
    _tab(p.page, "Free-knot fit").click()  # a lazily rendered tab: its models are new
    p.page.locator(".rss-value").first.wait_for(timeout=20000)
    time.sleep(1.0)
    assert p.errors == []


def _upload(page, name: str, data: bytes, mime: str = "text/csv") -> None:
    page.locator("input[type=file]").first.set_input_files(
        files=[{"name": name, "mimeType": mime, "buffer": data}])


def test_uploads_are_shown_as_text_never_run(app_page):
    """Issue 11, item 1: file names and cells of uploaded files used to run as HTML/JS."""
    p = app_page()
    page = p.page
    dialogs: list[str] = []
    probes: list[str] = []
    page.on("dialog", lambda d: (dialogs.append(d.message), d.dismiss()))
    page.on("request", lambda r: probes.append(r.url) if re.search(r"/(x|y)$", r.url) else None)
    p.open()
    message = page.locator(".message").first
    # a fairing shape CSV with markup in a cell
    page.get_by_role("combobox").first.select_option(label="Own shape (upload)")
    cell = "<img src=y onerror=alert(7)>"
    _upload(page, "shape.csv", f"x,y\n0,{cell}\n".encode())
    page.get_by_text("Could not use the file").first.wait_for(timeout=UPDATE_MS)
    assert cell in message.inner_text()
    # the fit tab: markup in a cell, then in the file name
    _tab(page, "Free-knot fit").click()
    page.get_by_role("combobox").first.select_option(label="upload")
    bold = "<b>bold</b><script>alert(2)</script>"
    _upload(page, "data.csv", f"t,y\n0,1\n1,{bold}\n".encode())
    page.get_by_text(bold).first.wait_for(timeout=UPDATE_MS)  # literally, tags and all
    name = "script<img src=x onerror=alert(1)>.csv"
    _upload(page, name, b"t,y\n0,1\n1,oops\n")
    page.get_by_text(name).first.wait_for(timeout=UPDATE_MS)
    message = page.locator(".message").first
    assert message.locator("b, script, img").count() == 0
    time.sleep(1.0)  # an onerror handler or a script would have run by now
    p.shot("upload_markup_as_text")
    assert dialogs == [], f"a script ran: {dialogs}"
    assert probes == [], f"markup loaded {probes}"
    assert p.errors == []


def test_oversize_upload_is_refused_in_the_browser_and_the_session_lives(app_page, server):
    """Issue 11, item 4: 25 MB used to hit the websocket limit and kill the session."""
    p = app_page()
    page = p.page
    p.open()
    _tab(page, "Free-knot fit").click()
    page.get_by_role("combobox").first.select_option(label="upload")
    before = server["log"].read_text(errors="replace").count("WebSocket connection closed")
    _upload(page, "big.csv", b"0" * (25 * 1024 * 1024))
    page.get_by_text("File is too large").first.wait_for(timeout=20000)
    assert page.get_by_text("Maximum file size is 5 MB").first.is_visible()
    p.shot("upload_too_large")
    # the session is alive: a valid file is taken, and a run streams
    rows = "\n".join(f"{i / 39:.4f},{(i / 39) ** 3:.5f}" for i in range(40))
    _upload(page, "small.csv", f"t,y\n{rows}\n".encode())
    page.get_by_text("40 data points").first.wait_for(timeout=UPDATE_MS)
    _click(page, "▶ Run")
    _wait_change(lambda: p.text(".rss-value"), "–", timeout=UPDATE_DEADLINE)
    assert p.text(".rss-value") != "–"
    _stop(page)
    log = server["log"].read_text(errors="replace")
    assert log.count("WebSocket connection closed") == before
    assert p.errors == []
