"""Stop on large problems (issue 11, item 5): a 20 000-point curve (a 1e5-row fit follows).

Stop must take effect within 0.5 s whatever the size: 0.5 s after the click the page shows
"paused" and no state arrives any more. The dashboard's side (status at once, never
"finished" after Stop) is the Runner's; the other side is the library's: a step of
``fit_states``/``fair_states`` bounded in time, not in iterations.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from .test_app import _click, _status, _upload, _wait_change

pytestmark = pytest.mark.ui


def _assert_stops_within_half_a_second(p, read, tab: str) -> None:
    t = time.perf_counter()
    _click(p.page, "■ Stop")
    time.sleep(max(0.0, 0.5 - (time.perf_counter() - t)))
    assert _status(p.page) == "paused", f"{tab}: not paused 0.5 s after Stop"
    at_half = read()
    time.sleep(3.0)
    assert read() == at_half, f"{tab}: a state arrived more than 0.5 s after Stop"
    assert _status(p.page) == "paused", f"{tab}: a stopped run changed its status"


def test_stop_on_a_20000_point_curve(app_page):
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
    _assert_stops_within_half_a_second(p, lambda: p.text(".iteration-value"), "fairing")
    assert p.errors == []
