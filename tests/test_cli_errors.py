"""The ``knotlab`` command never prints a traceback: an unexpected exception (a bug) is one
line "internal error, please report" and exit status 1, and the test suite fails on it."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import knotlab.cli.fair
from knotlab import cli
from knotlab.cli._common import RAISE_INTERNAL_ERRORS


def _boom(exc):
    def run(args):
        raise exc
    return run


@pytest.mark.parametrize("exc", [ZeroDivisionError("float division by zero"),
                                 np.linalg.LinAlgError("Singular matrix"),
                                 KeyError("x")])
def test_an_unexpected_error_is_one_line_and_exit_1(monkeypatch, capsys, exc):
    monkeypatch.setattr(knotlab.cli.fair, "run", _boom(exc))
    monkeypatch.delenv(RAISE_INTERNAL_ERRORS)
    assert cli.main(["fair"]) == 1
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(f"knotlab fair: internal error, please report: {type(exc).__name__}")


def test_the_suite_fails_on_an_internal_error(monkeypatch, capsys):
    """conftest.py sets the variable: a test that hits the internal-error path raises."""
    assert os.environ.get(RAISE_INTERNAL_ERRORS) == "1"
    monkeypatch.setattr(knotlab.cli.fair, "run", _boom(ZeroDivisionError("boom")))
    with pytest.raises(ZeroDivisionError, match="boom"):
        cli.main(["fair"])
    assert "internal error, please report" in capsys.readouterr().err


_SCRIPT = ("import knotlab.cli as c, knotlab.cli.fair as f\n"
           "def run(args):\n    return 1 / 0\n"
           "f.run = run\nraise SystemExit(c.main(['fair']))\n")


@pytest.mark.parametrize("strict", [False, True])
def test_the_real_command(strict):
    env = {k: v for k, v in os.environ.items() if k != RAISE_INTERNAL_ERRORS}
    if strict:
        env[RAISE_INTERNAL_ERRORS] = "1"
    p = subprocess.run([sys.executable, "-c", _SCRIPT], capture_output=True, text=True,
                       env=env, timeout=120)
    assert p.returncode == 1 and p.stdout == ""
    first = p.stderr.splitlines()[0]
    assert first == ("knotlab fair: internal error, please report: ZeroDivisionError: "
                     "division by zero")
    if strict:  # what a subprocess test sees: a traceback, which the CLI tests refuse
        assert "Traceback" in p.stderr
    else:
        assert p.stderr.count("\n") == 1 and "Traceback" not in p.stderr
