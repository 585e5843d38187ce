"""The ``knotlab`` command.

Each subcommand lives in its own module (:mod:`.fair`, :mod:`.fit`, :mod:`.sweep`,
:mod:`.report`) with ``add(sub)``, which registers its arguments, and ``run(args) -> int``.
Bad input (a ``ValueError``/``TypeError``/``OSError`` raised at the library's boundary, or an
argparse error) exits with status 2 and one line on stderr; never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from . import fair, fit, report, sweep
from ._common import UsageError, _Parser, print_json

__all__ = ["UsageError", "build_parser", "main", "print_json"]

_COMMANDS = (fair, fit, report, sweep)


def build_parser() -> argparse.ArgumentParser:
    """The ``knotlab`` argument parser with every subcommand."""
    parser = _Parser(prog="knotlab", description="Knot-vector optimisation for NURBS.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for command in _COMMANDS:
        command.add(sub)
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
