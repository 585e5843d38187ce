"""``python -m dashboard.serve [--port N]``: the one ``panel serve`` command of the dashboard.

``make run`` and the browser tests both start the server through :func:`command`, so the
flags below have one home.

Why ``--unused-session-lifetime`` is long: Bokeh creates a session when it renders the page
(the HTTP request) and discards it when no websocket has connected within that lifetime. A
browser on a loaded machine can take several seconds between the page and its websocket
(it first loads BokehJS and Panel's bundle). If the session is gone by then, the websocket
builds a *new* session, and that one never passes through the page render where Panel points
its models' stylesheets at this server (``patch_model_css``; the page's ``dist_url``): its
models keep Panel's CDN URLs (``cdn.holoviz.org/panel/.../loading.css`` ...), which fail
offline. That was the flaky browser suite (issue 10). A tab that is closed does not wait for
this lifetime: the app pauses its runs as soon as its page disconnects
(:meth:`dashboard.application.KnotlabApp.tick`) and ends them when Bokeh discards the session.

The first start after an install finds numba's cache empty: compiling knotlab's kernels takes
one to two minutes of CPU. The server does not wait for that: :func:`main` then serves without
``--setup`` and compiles them in a child process meanwhile (:data:`PRELOAD_PID`), whose cache
files the server's own warm-up loads once the child is done. With the cache filled,
``--setup`` loads the kernels (a few seconds) before the server listens.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

__all__ = ["PRELOAD_PID", "SESSION_LIFETIME_MS", "WEBSOCKET_MAX_BYTES", "cache_is_warm",
           "command", "environment", "main"]

ROOT = Path(__file__).resolve().parents[1]
APP = ROOT / "dashboard" / "app.py"
SETUP = ROOT / "dashboard" / "warmup.py"

#: How long a session may wait for its page's websocket (Bokeh's own default, 15 s).
SESSION_LIFETIME_MS = 15_000
#: How often Bokeh looks for sessions to discard.
CHECK_SESSIONS_MS = 1_000
#: Largest websocket message the server accepts (Bokeh's default, 20 MB). Uploads never come
#: near it: the browser refuses files above :data:`dashboard.uploads.MAX_UPLOAD_BYTES` and
#: sends the others in chunks of :data:`dashboard.views.UPLOAD_CHUNK_BYTES`.
WEBSOCKET_MAX_BYTES = 20 * 1024 * 1024
#: Environment variable naming the child process that fills an empty numba cache.
PRELOAD_PID = "KNOTLAB_PRELOAD_PID"


#: One BLAS thread per process. OpenBLAS otherwise starts a thread per core for every small
#: solve of a fit; on this 2-core machine under load its spinning threads starved the event
#: loop (stalls of up to 1.2 s, 5.3 s in all during one 2000-point fit, Stop shown seconds
#: late) and made the fit 5x slower (15.1 s against 2.4-3.5 s).
BLAS_THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """The server's environment: ``base`` (default ``os.environ``) with :data:`BLAS_THREADS`
    (a value already set is kept)."""
    env = dict(os.environ if base is None else base)
    for key, value in BLAS_THREADS.items():
        env.setdefault(key, value)
    return env


def cache_is_warm(base: dict[str, str] | None = None) -> bool:
    """True when numba's cache holds knotlab's compiled kernels (not a fresh install)."""
    env = os.environ if base is None else base
    root = Path(env["NUMBA_CACHE_DIR"]) if env.get("NUMBA_CACHE_DIR") else ROOT / "knotlab"
    return root.is_dir() and next(root.rglob("*.nbi"), None) is not None


def command(port: int = 5006, address: str = "127.0.0.1", setup: bool = True) -> list[str]:
    """The argv of ``panel serve`` for the dashboard on ``address:port`` (``setup``: load the
    compiled kernels before listening)."""
    return [
        sys.executable, "-m", "panel", "serve", str(APP),
        "--address", address, "--port", str(port),
        f"--allow-websocket-origin={address}:{port}",
        f"--allow-websocket-origin=localhost:{port}",
        *(("--setup", str(SETUP)) if setup else ()),
        "--check-unused-sessions", str(CHECK_SESSIONS_MS),
        "--unused-session-lifetime", str(SESSION_LIFETIME_MS),
        "--websocket-max-message-size", str(WEBSOCKET_MAX_BYTES),
    ]


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m dashboard.serve",
                                     description="Serve the knotlab dashboard.")
    parser.add_argument("--port", type=int, default=5006)
    parser.add_argument("--address", default="127.0.0.1")
    args = parser.parse_args(argv)
    env = environment()
    warm = cache_is_warm(env)
    os.chdir(ROOT)
    if not warm:  # the server's warm-up waits for this child, then loads what it compiled
        child = subprocess.Popen([sys.executable, "-c", "from dashboard.application import "
                                  "preload; preload()"], cwd=ROOT, env=env)
        env[PRELOAD_PID] = str(child.pid)
        print("knotlab: first start: compiling the kernels in the background (a minute or "
              "two); the page is served meanwhile, and the first run waits for them",
              file=sys.stderr, flush=True)
    argv = command(args.port, args.address, setup=warm)
    os.execve(argv[0], argv, env)


if __name__ == "__main__":
    main()
