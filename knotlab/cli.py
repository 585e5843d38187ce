"""The ``knotlab`` command.

Every subcommand is a function ``_cmd_NAME(args) -> int`` registered by ``_add_NAME(sub)``.
Bad input (a ``ValueError``/``TypeError``/``OSError`` raised at the library's boundary, or an
argparse error) exits with status 2 and one line on stderr; never a traceback.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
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


# --------------------------------------------------------------------------------------------
# subcommands
# --------------------------------------------------------------------------------------------
# (each subcommand: _add_NAME registers its arguments, _cmd_NAME runs it)


def build_parser() -> argparse.ArgumentParser:
    """The ``knotlab`` argument parser with every subcommand."""
    parser = _Parser(prog="knotlab", description="Knot-vector optimisation for NURBS.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, obj in sorted(globals().items()):
        if name.startswith("_add_") and callable(obj):
            obj(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``knotlab`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (ValueError, TypeError, OSError, UsageError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        sys.stderr.write(f"knotlab {args.command}: error: {msg}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"knotlab {args.command}: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
