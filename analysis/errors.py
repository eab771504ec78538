"""Errors every layer may raise (base layer: imports nothing of the package).

:class:`UsageError` is bad command-line or study input found after parsing: the CLI prints
its one-line message and exits with status 2, writing nothing. A bad parameter value is
:class:`pistones.models.ParameterError` (also exit 2).
"""
from __future__ import annotations


class UsageError(ValueError):
    """Bad command-line input detected after parsing (one-line message, exit 2)."""
