"""The ``sphastro`` command: one module per subcommand.

Each command module has ``add_parser(subparsers)`` (its options, most of them generated
from declared parameters, see :mod:`sphastro.cli.common`) and ``run(args) -> int``.
:func:`build_parser` assembles them; the docs render it (``docs/_ext/clidoc.py``), so the
reference cannot drift from the code.
"""

from __future__ import annotations

import argparse
import sys

from . import analyse, bench, collide, impact, planet, resume, run, sod, sweep
from .common import logging_to_stderr

__all__ = ["build_parser", "main", "COMMANDS"]

#: The subcommands, in the order of ``sphastro --help``.
COMMANDS = (sod, planet, collide, impact, sweep, resume, run, analyse, bench)


def _verbosity_options(parser, default) -> None:
    group = parser.add_mutually_exclusive_group()
    group.add_argument("-q", "--quiet", dest="verbosity", action="store_const", const="quiet",
                       default=default, help="print warnings and errors only")  # fmt: skip
    group.add_argument("-v", "--verbose", dest="verbosity", action="store_const",
                       const="verbose", default=default,
                       help="print debugging messages too")  # fmt: skip


def build_parser() -> argparse.ArgumentParser:
    """The parser of the ``sphastro`` command with all its subcommands."""
    from .. import __version__

    parser = argparse.ArgumentParser(
        prog="sphastro",
        description="Smoothed Particle Hydrodynamics with self-gravity for astronomy. "
        "Progress and information go to stderr (--quiet: warnings only); results that a "
        "command prints go to stdout.",
    )
    parser.add_argument("--version", action="version", version=f"sphastro {__version__}")
    _verbosity_options(parser, "normal")
    sub = parser.add_subparsers(title="commands", dest="command", required=True,
                                metavar="COMMAND")  # fmt: skip
    for command in COMMANDS:
        p = command.add_parser(sub)
        # Also after the command (sphastro sod --quiet); the global value stands otherwise.
        _verbosity_options(p, argparse.SUPPRESS)
        p.set_defaults(func=command.run, parser=p)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sphastro`` console script."""
    args = build_parser().parse_args(argv)
    with logging_to_stderr(args.verbosity):
        return args.func(args)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
