"""Browser-test fixtures: a `panel serve` subprocess and Debian's chromium through playwright.

The tests never skip: without chromium (``apt-get install chromium``, as ``.ci/run`` does) they
fail with a message saying so.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SCREENSHOTS = Path(__file__).resolve().parent / "screenshots"
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
    "--headless=new",
]



def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _listening(port: int) -> bool:
    with socket.socket() as s:
        s.settimeout(0.2)
        return s.connect_ex(("127.0.0.1", port)) == 0


@pytest.fixture(scope="session")
def server():
    """The dashboard's ``panel serve`` (:func:`dashboard.serve.command`, as ``make run``) on a
    free port; yields its url, origin, start time and log file."""
    from dashboard.serve import command, environment

    port = _free_port()
    cmd = command(port)
    SCREENSHOTS.mkdir(exist_ok=True)
    # one log per test session: two suites in one tree (make test beside a loop of tests/ui)
    # would truncate and interleave each other's log, which the Stop tests read line by line
    path = SCREENSHOTS / f"server-{os.getpid()}.log"
    log = open(path, "w")  # closed below (screenshots/ is gitignored)
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT,
                            env=environment(dict(os.environ, PYTHONUNBUFFERED="1")))
    try:
        deadline = time.time() + 600  # a cold numba cache compiles in --setup: 112 s at load 6
        while not _listening(port):
            if proc.poll() is not None:
                pytest.fail(f"panel serve exited with {proc.returncode}; see {path}")
            if time.time() > deadline:
                pytest.fail("panel serve did not listen within 600 s")
            time.sleep(0.1)
        yield {"url": f"http://127.0.0.1:{port}/app", "origin": f"http://127.0.0.1:{port}/",
               "start": start,
               "listening": time.perf_counter() - start,
               "log": path}
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
        log.close()


@pytest.fixture(scope="session")
def browser():
    exe = shutil.which("chromium")
    if exe is None:
        pytest.fail("Debian's chromium is not installed (apt-get install -y chromium); "
                    "the browser tests need it")
    from playwright.sync_api import sync_playwright

    SCREENSHOTS.mkdir(exist_ok=True)
    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=exe, args=CHROMIUM_ARGS)
        yield b
        b.close()


class Page:
    """A page of the app in its own browser context.

    ``errors`` records console errors, page errors, failed requests and every request that
    leaves the app's own server (a CDN link fails offline even where it loads here).
    """

    def __init__(self, browser, url: str, origin: str) -> None:
        self.context = browser.new_context(viewport={"width": 1600, "height": 1000},
                                           accept_downloads=True)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.origin = origin
        self.page.on("console", self._console)
        self.page.on("pageerror", lambda exc: self.errors.append(f"pageerror: {exc}"))
        self.page.on("requestfailed", lambda r: self.errors.append(f"request failed: {r.url}"))
        self.page.on("request", self._request)
        self.url = url
        self.closed = False

    def _request(self, request) -> None:
        url = request.url
        if not (url.startswith(self.origin) or url.startswith(("data:", "blob:"))):
            self.errors.append(f"request outside the app's server: {url}")

    def _console(self, msg) -> None:
        if msg.type == "error":
            self.errors.append(f"console: {msg.text}")

    def open(self, timeout: float = 60_000) -> float:
        t = time.perf_counter()
        self.page.goto(self.url)
        self.page.locator(".energy-value").first.wait_for(timeout=timeout)
        self.page.locator(".bk-Canvas, canvas").first.wait_for(timeout=timeout)
        return time.perf_counter() - t

    def text(self, selector: str) -> str:
        return self.page.locator(selector).first.inner_text()

    def shot(self, name: str) -> None:
        self.page.screenshot(path=str(SCREENSHOTS / f"{name}.png"))

    def close(self) -> None:
        if not self.closed:
            self.context.close()
            self.closed = True


@pytest.fixture
def app_page(server, browser):
    pages: list[Page] = []

    def make() -> Page:
        p = Page(browser, server["url"], server["origin"])
        pages.append(p)
        return p

    yield make
    for p in pages:
        p.close()
