"""Stand-in sweep tasks for tests/test_sweep.py: importable by spawned workers, and light
(a worker that unpickles one imports this module, not the test module)."""

from __future__ import annotations

import os
import time

import numpy as np

CALLS: list[tuple] = []


def standin(rng=None, a=1.0, b="x", fail=False):
    """A cheap run: energy depends on the parameters and the seed."""
    CALLS.append((a, b, rng))
    if fail:
        raise RuntimeError("boom\nsecond line")
    g = np.random.default_rng(rng)
    return {"energy": a + g.random(), "initial_energy": a + 1.0, "iterations": 7,
            "evaluations": 11, "knots": g.random(3)}


LIMIT = [10**6]


def standin_interrupt_after(rng=None, a=1.0, b="x"):
    if len(CALLS) >= LIMIT[0]:
        raise KeyboardInterrupt  # like Ctrl-C in the middle of a sweep
    return standin(rng=rng, a=a, b=b)


def standin_dies(rng=None, a=1.0, b="x"):
    if a == 3.0:
        os._exit(1)  # the worker process dies (like an out-of-memory kill)
    return standin(rng=rng, a=a, b=b)


def standin_pid(rng=None, a=1.0, delay=0.0):
    time.sleep(delay)
    return {"energy": float(os.getpid())}
