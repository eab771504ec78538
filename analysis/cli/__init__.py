"""The ``pistones`` command line (:func:`main`); one thin module per command."""
from pistones.analysis.cli.main import UsageError, build_parser, main

__all__ = ["UsageError", "build_parser", "main"]
