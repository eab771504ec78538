"""Write a generated block into a docs page: the one way scripts put measured numbers in docs/.

A block is delimited by ``<!-- NAME:begin (written by scripts/SCRIPT; edit the script, not
this block) -->`` and ``<!-- NAME:end -->``; :func:`write_block` replaces it (or appends it to
the page) with a heading line naming the command, the commit and the time, then the
script's lines. tests/test_docs_blocks.py checks that every block names a script that exists
and calls this function for that block.
"""
from __future__ import annotations

import os
import re
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def git_commit() -> str:
    """Short hash of HEAD, with ``+local changes`` when tracked files differ from it."""
    try:
        rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=ROOT,
                               capture_output=True, text=True, check=True).stdout.strip()
        return rev + ("+local changes" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def write_block(doc: str | Path, name: str, script: str, command: str, lines: list[str], *,
                title: str | None = None) -> Path:
    """Replace (or append) block ``name`` of ``doc`` (relative to the repository) with ``lines``.

    ``script`` is the writing script's file name (``convergence_study.py``), ``command`` the
    command line that produced ``lines`` (Markdown, inserted as they are).
    """
    path = ROOT / doc
    text = path.read_text(encoding="utf-8") if path.exists() else ""
    load = " ".join(f"{x:.1f}" for x in os.getloadavg())
    head = (f"`{command}` at commit `{git_commit()}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
            f"load average {load} on {os.cpu_count()} cores:")
    body = "\n".join([f"<!-- {name}:begin (written by scripts/{script}; edit the script, not this block) -->",
                      *([f"### {title}", ""] if title else []), head, "", *lines, f"<!-- {name}:end -->"])
    pat = re.compile(rf"<!-- {re.escape(name)}:begin.*?<!-- {re.escape(name)}:end -->", re.S)
    text = pat.sub(lambda _: body, text) if pat.search(text) else text.rstrip("\n") + "\n\n" + body + "\n"
    path.write_text(text, encoding="utf-8")
    return path


# ---- the command-line frame of a check script that writes a block (exudyn_fill_balance.py, exudyn_content_check.py)

def parse_one_line(ap, argv, name: str):
    """``ap.parse_args(argv)`` with a usage error as one line ``name: message`` on stderr. Returns ``(args, None)``, or
    ``(None, code)``: 2 for bad input, 0 after ``--help``."""
    import sys

    def error(msg):
        print(f"{name}: {msg}", file=sys.stderr)
        raise SystemExit(2)

    ap.error = error
    try:
        return ap.parse_args(argv), None
    except SystemExit as e:
        return None, int(e.code or 0)


def run_check(name: str, compute, *, needs=("exudyn",)):
    """``compute(log)`` -> the block's lines, ``log`` printing a progress line to stderr. Returns ``(lines, 0)``, or
    ``(None, code)`` with one line on stderr: 1 when a module of ``needs`` is missing or the check raised
    RuntimeError (a run failed), 130 on Ctrl-C."""
    import importlib
    import sys

    for mod in needs:
        try:
            importlib.import_module(mod)
        except ImportError:
            print(f"{name}: {mod} is not installed", file=sys.stderr)
            return None, 1

    def log(line):
        print(line, file=sys.stderr, flush=True)

    try:
        return compute(log), 0
    except KeyboardInterrupt:
        print(f"{name}: interrupted", file=sys.stderr)
        return None, 130
    except RuntimeError as e:
        print(f"{name}: {e}", file=sys.stderr)
        return None, 1


def print_and_write(lines: list[str], write: bool, doc: str, block: str, script: str, command: str) -> None:
    """Print the block's lines to stdout and, with ``write``, replace block ``block`` of ``doc`` (:func:`write_block`)."""
    import sys

    print("\n".join(lines))
    if write:
        path = write_block(doc, block, script, command, lines)
        print(f"wrote block {block} of {path}", file=sys.stderr)
