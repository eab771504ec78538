"""The ``pistones`` command line: a thin layer over the library.

Each sub-command lives in ``analysis/cli/<name>.py`` with two functions,
``register(subparsers)`` (adds its parser and sets ``func``) and the function it sets.
Command modules import heavy libraries (numba, exudyn, matplotlib) inside their
functions so that ``pistones --help`` stays fast.

Errors: bad input (:class:`~pistones.models.ParameterError`, :class:`UsageError`) prints
one line ``pistones: error: ...`` and exits with status 2, before anything is written.
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from pistones.models.params import ParameterError

#: sub-command modules, in the order ``--help`` lists them
COMMANDS = [
    "simulate",
    "friction", "speeds",
    "sweep", "select", "sensitivity",
    "reproduce",
    "validate",
    "optimise",
    "nnm", "fep",
]


class UsageError(ValueError):
    """Bad command-line input detected after parsing (one-line message, exit 2)."""


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own usage errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pistones", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"pistones.analysis.cli.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except (ParameterError, UsageError) as exc:
        print(f"pistones: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pistones: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # unexpected: one line unless debugging is asked for
        if os.environ.get("PISTONES_DEBUG"):
            raise
        print(f"pistones: {args.command} failed: {type(exc).__name__}: {exc} (set PISTONES_DEBUG=1 for the traceback)",
              file=sys.stderr)
        return 1
    return int(rc or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
