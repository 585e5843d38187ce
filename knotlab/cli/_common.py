"""What every ``knotlab`` subcommand shares: the one-line argparse errors, the usage error,
JSON output."""

from __future__ import annotations

import argparse
import json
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
