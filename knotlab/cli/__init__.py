"""The ``knotlab`` command.

Each subcommand lives in its own module (:mod:`.fair`, :mod:`.fit`, :mod:`.sweep`,
:mod:`.report`) with ``add(sub)``, which registers its arguments, and ``run(args) -> int``.
Bad input (a ``ValueError``/``TypeError``/``OSError`` raised at the library's boundary, or an
argparse error) exits with status 2 and one line on stderr; never a traceback. Any other
exception is a bug: one line "knotlab CMD: internal error, please report: ..." and status 1
(:func:`._common.internal_error`; the test suite makes it raise).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from . import fair, fit, report, sweep
from ._common import UsageError, _Parser, internal_error, one_line, print_json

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
    except np.linalg.LinAlgError as exc:  # a ValueError, but never the input's fault: a bug
        return internal_error(args.command, exc)
    except (ValueError, TypeError, OSError, UsageError) as exc:
        sys.stderr.write(f"knotlab {args.command}: error: {one_line(exc)}\n")
        return 2
    except KeyboardInterrupt:
        sys.stderr.write(f"knotlab {args.command}: interrupted\n")
        return 130
    except Exception as exc:  # a bug: still one line for the user, never a traceback
        return internal_error(args.command, exc)


if __name__ == "__main__":
    raise SystemExit(main())
