"""What every ``knotlab`` subcommand shares: the one-line argparse errors, the usage error,
the internal-error line, JSON output."""

from __future__ import annotations

import argparse
import json
import os
import sys
from typing import Any

import numpy as np


class _Parser(argparse.ArgumentParser):
    """argparse that reports errors as one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {message}\n")
        raise SystemExit(2)


class UsageError(ValueError):
    """Bad command-line input that the library would not see (a file, a flag's format)."""


#: Environment variable: when set (to anything but "" or "0"), an internal error re-raises
#: after its one line, so the test suite (``tests/conftest.py`` sets it) fails on it, in
#: process and in a subprocess (a traceback on stderr) alike.
RAISE_INTERNAL_ERRORS = "KNOTLAB_RAISE_INTERNAL_ERRORS"


def one_line(exc: BaseException) -> str:
    """The first line of an exception's message, or its type name if it has none."""
    text = str(exc)
    return text.splitlines()[0] if text.strip() else type(exc).__name__


def internal_error(command: str, exc: Exception) -> int:
    """Report an unexpected exception (a bug) as one line on stderr; exit status 1.

    Never a traceback for a user; with :data:`RAISE_INTERNAL_ERRORS` set the exception is
    re-raised after the line (call this inside the ``except`` block).
    """
    sys.stderr.write(f"knotlab {command}: internal error, please report: "
                     f"{type(exc).__name__}: {one_line(exc)}\n")
    if os.environ.get(RAISE_INTERNAL_ERRORS, "") not in ("", "0"):
        raise exc
    return 1


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_jsonable(v) for v in x]
    return x


def print_json(obj: dict) -> None:
    """One JSON object on stdout."""
    sys.stdout.write(json.dumps(_jsonable(obj)) + "\n")
