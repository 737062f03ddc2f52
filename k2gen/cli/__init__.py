"""``python -m k2gen ...``: what the Makefile calls.

Bad input is one line on stderr and exit 2 (a refused fit 3, a failed check 1): the
arguments are checked by the parser, a file's content by its reader (K2GenError), and a
file that cannot be read or written (OSError) is named by the operating system's reason.
"""

from __future__ import annotations

import sys

from k2gen.cli.commands import EXIT_POOR_FIT, EXIT_USAGE
from k2gen.cli.parser import make_parser
from k2gen.errors import K2GenError, RefusedFitError

__all__ = ["EXIT_POOR_FIT", "EXIT_USAGE", "main", "make_parser"]


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    try:
        args = make_parser().parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error, already printed on one line
        return exc.code if isinstance(exc.code, int) else EXIT_USAGE
    try:
        return int(args.func(args))
    except RefusedFitError as exc:  # the fit ran but cannot be trusted: nothing written
        print(f"k2gen {args.command}: refused: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_POOR_FIT
    except K2GenError as exc:
        print(f"k2gen {args.command}: error: {_one_line(str(exc))}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a file or folder that cannot be read or written
        where = exc.filename if exc.filename is not None else ""
        print(f"k2gen {args.command}: error: {where!s}: {exc.strerror or exc}",
              file=sys.stderr)
        return EXIT_USAGE


def _one_line(text: str, limit: int = 400) -> str:
    """``text`` on one line, cut at ``limit`` characters (a value may be a whole file)."""
    flat = " ".join(text.split())
    return flat if len(flat) <= limit else flat[:limit] + " ..."
