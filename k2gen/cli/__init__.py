"""``python -m k2gen ...``: what the Makefile calls. Errors are one line and exit 2."""

from __future__ import annotations

import sys

from k2gen.cli.commands import EXIT_POOR_FIT, EXIT_USAGE
from k2gen.cli.parser import make_parser
from k2gen.errors import K2GenError

__all__ = ["EXIT_POOR_FIT", "EXIT_USAGE", "main", "make_parser"]


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    args = make_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except K2GenError as exc:
        print(f"k2gen: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
