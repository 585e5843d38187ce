"""Stop on large problems (issue 11, item 5): a 20 000-point curve and a 100 000-row fit.

Stop must take effect within 0.5 s whatever the size: the run's state in flight at Stop ends
within 0.5 s (the server's log; the library bounds a step by time: 0.2 s), at most that one
state follows, and the page then shows the run's last state and stays there. (An explicit
time bound, asked for by the issue; the page's own latency depends on the browser's load and
is printed, not asserted: see UPDATE_DEADLINE.)
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from .test_app import UPDATE_MS, _click, _stop_and_measure, _tab, _upload, _wait_change

pytestmark = pytest.mark.ui


def test_stop_on_a_20000_point_curve(app_page, server):
    g = np.random.default_rng(1)
    rows = "\n".join(f"{i},{v:.4f}" for i, v in enumerate(g.normal(size=20_000)))
    p = app_page()
    p.open()
    page = p.page
    page.get_by_role("combobox").first.select_option(label="Own shape (upload)")
    _upload(page, "long.csv", f"x,y\n{rows}\n".encode())
    page.get_by_text("more) …").first.wait_for(timeout=30000)
    _click(page, "▶ Run")
    _wait_change(lambda: p.text(".iteration-value"), "0", timeout=30.0)
    time.sleep(1.0)
    seconds, _, latency = _stop_and_measure(
        p, server, "fairing", lambda: f"iteration {p.text('.iteration-value')}")
    print(f"\n20 000-point curve: the run stopped {latency:.3f} s after Stop (server), the "
          f"page showed it after {seconds:.3f} s")
    assert latency <= 0.5, f"the state in flight took {latency:.3f} s to end after Stop"
    assert p.errors == []


def test_stop_on_a_100000_row_fit(app_page, server):
    g = np.random.default_rng(2)
    t = np.sort(g.uniform(0.0, 10.0, 100_000))
    y = np.sin(t) + 0.3 * np.sin(3.1 * t) + g.normal(0.0, 0.05, t.size)
    rows = "\n".join(f"{a:.6f},{b:.5f}" for a, b in zip(t, y, strict=True))
    p = app_page()
    p.open()
    page = p.page
    _tab(page, "Free-knot fit").click()
    page.locator(".rss-value").first.wait_for(timeout=UPDATE_MS)
    page.get_by_role("combobox").first.select_option(label="upload")
    _upload(page, "big_fit.csv", f"t,y\n{rows}\n".encode())
    page.get_by_text("100000 data points").first.wait_for(timeout=60000)
    _click(page, "▶ Run")  # NURBS, the default: the costlier fit
    _wait_change(lambda: p.text(".rss-value"), "–", timeout=60.0)
    time.sleep(1.0)
    seconds, _, latency = _stop_and_measure(p, server, "fit", lambda: f"rss {p.text('.rss-value')}")
    print(f"\n100 000-row fit: the run stopped {latency:.3f} s after Stop (server), the page "
          f"showed it after {seconds:.3f} s")
    assert latency <= 0.5, f"the state in flight took {latency:.3f} s to end after Stop"
    assert p.errors == []
