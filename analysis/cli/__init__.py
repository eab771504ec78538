"""The ``pistones`` command line: argument parsing, one-line errors, one thin module per command.

:mod:`.main` builds the parser from the command modules listed in ``COMMANDS`` and turns bad
input (:class:`~pistones.models.ParameterError`, :class:`~pistones.analysis.errors.UsageError`) into one line on stderr
and exit status 2; each command module (``simulate``, ``friction``, ``speeds``, ``sweep``,
``select``, ``reproduce``, ``validate``, ``optimise``, ``nnm``, ``fep``) has ``register(subparsers)``
and the function it runs, which parses, makes one library call and prints; :mod:`.common`
holds the options several commands share. Command modules import numba, Exudyn and
matplotlib only inside their functions, so that ``pistones --help`` stays fast.
"""
from pistones.analysis.cli.main import COMMANDS, build_parser, main

__all__ = ["COMMANDS", "build_parser", "main"]
