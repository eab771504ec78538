"""The ``pistones`` command line: a thin layer over the library.

Each sub-command lives in ``analysis/cli/<name>.py`` with two functions,
``register(subparsers)`` (adds its parser and sets ``func``) and the function it sets.
Command modules import heavy libraries (numba, exudyn, matplotlib) inside their
functions so that ``pistones --help`` stays fast.

Errors: bad input (:class:`~pistones.models.ParameterError`, :class:`~pistones.analysis.errors.UsageError`) prints
one line ``pistones: error: ...`` and exits with status 2, before anything is written; a
fault while writing (disk full: :class:`~pistones.analysis.guards.WriteFault`) one line and
status 1, with nothing half-written (docs/robustness.md).
"""
from __future__ import annotations

import argparse
import importlib
import os
import sys

from pistones.analysis.errors import UsageError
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
    "stability",
    "lubrication",
    "orbits",
    "alternatives",
]


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Help that states each option's default once and shows docstring markup as plain text."""

    def _get_help_string(self, action):
        text = (action.help or "").replace("``", "")
        if ("default" in text or not action.option_strings or action.default in (None, False, argparse.SUPPRESS)
                or isinstance(action, (argparse._HelpAction, argparse._VersionAction))):
            return text
        return text + " (default: %(default)s)"

    def _format_text(self, text):
        return super()._format_text(text.replace("``", ""))


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs["formatter_class"] = _Formatter          # one help style for every command
        super().__init__(*args, **kwargs)

    def error(self, message):  # argparse's own usage errors: one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _version() -> str:
    from importlib import metadata

    try:
        return metadata.version("pistones")
    except metadata.PackageNotFoundError:  # pragma: no cover - always installed
        return "unknown"


def build_parser() -> argparse.ArgumentParser:
    """The ``pistones`` argument parser with every sub-command of ``COMMANDS`` registered."""
    parser = _Parser(prog="pistones", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"pistones {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name in COMMANDS:
        importlib.import_module(f"pistones.analysis.cli.{name}").register(sub)
    return parser


def main(argv=None) -> int:
    """Run the ``pistones`` command line.

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        The exit status: 0 on success, 1 if a run failed or an unexpected error occurred (one
        line on stderr; ``PISTONES_DEBUG=1`` shows the traceback), 2 for bad input, 130 when
        interrupted.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    from pistones.analysis import lock
    from pistones.analysis.guards import WriteFault, is_disk_full
    from pistones.analysis.interrupt import catch_interrupts, raise_if_interrupted
    from pistones.analysis.outputs import tracking

    from pistones.analysis.cli.common import NOTES

    NOTES.clear()
    held = lock.held_count()
    try:
        out = _out_folder(args)
        with catch_interrupts(), tracking(out, args.command):
            rc = args.func(args)
            raise_if_interrupted()  # a Ctrl-C whose exception Python swallowed still stops the job
        for text in NOTES:
            print(f"pistones: note: {text}", file=sys.stderr)
    except (ParameterError, UsageError) as exc:
        print(f"pistones: error: {one_line(exc)}", file=sys.stderr)
        return 2
    except WriteFault as exc:
        print(f"pistones: error: {one_line(exc)}", file=sys.stderr)
        return 1
    except SystemExit as exc:  # raised by user code (a model script), not by pistones itself
        print(f"pistones: error: {args.command}: SystemExit({exc.code!r}) raised inside the command "
              f"(a model script calling sys.exit?)", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pistones: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # unexpected: one line unless debugging is asked for
        if os.environ.get("PISTONES_DEBUG"):
            raise
        if is_disk_full(exc):
            print(f"pistones: error: {args.command}: disk full ({exc}); nothing was left half-written, "
                  f"rerun the same command to resume", file=sys.stderr)
            return 1
        print(f"pistones: {args.command} failed: {type(exc).__name__}: {one_line(exc)} (set PISTONES_DEBUG=1 for the "
              f"traceback)", file=sys.stderr)
        return 1
    finally:
        lock.release_held(held)
    return int(rc or 0)


#: longest error line printed (a 10 MB value quoted in a message came back as a 10-million-character line)
MAX_MESSAGE = 600


def one_line(exc) -> str:
    """An exception's message as one line of at most about :data:`MAX_MESSAGE` characters.

    Newlines (a library's multi-line message) become spaces; an overlong message keeps its
    start and its end (which usually name the value and the file) around a count of what was cut.
    """
    text = " ".join(str(exc).split())
    if len(text) <= MAX_MESSAGE:
        return text
    return f"{text[:400]} ...[{len(text) - 550:,} characters cut]... {text[-150:]}"


def _out_folder(args):
    """The command's output folder (``--out``; ``select`` defaults to ``--results``), checked
    before any work: a file there or a folder that cannot be created is refused (exit 2).
    Temp files that killed writes left in it are removed."""
    from pistones.analysis.guards import remove_stale_temps

    from pistones.analysis.cli.common import prepare_out_dir

    out, option = getattr(args, "out", None), "--out"
    if out is None and args.command == "select":
        out, option = getattr(args, "results", None), "--results"
    if out is None:
        return None
    path = prepare_out_dir(out, option)          # a file in the way or an unwritable parent: exit 2
    from pistones.analysis import outputs
    from pistones.analysis.lock import check_free

    # another process writing there (or into the folder of the command running this one, as
    # reproduce runs its stages): refused now, not after the computation (docs/robustness.md)
    for folder in [path, *outputs.tracked_folders()]:
        check_free(folder)
    remove_stale_temps(path)
    return path


if __name__ == "__main__":  # pragma: no cover
    # ``python -m pistones.analysis.cli``: run the imported module's main, so that the
    # UsageError the commands raise (pistones.analysis.errors.UsageError) is the one caught
    from pistones.analysis.cli import main as _main

    sys.exit(_main())
