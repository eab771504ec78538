"""Ctrl-C that is never lost, and that lets a sweep's runs in progress finish.

Python's default handler raises KeyboardInterrupt wherever the main thread happens to be.
When that is inside a weakref callback or a ``__del__`` (the process pool's bookkeeping,
xarray's caches), the interpreter prints "Exception ignored in ... Traceback" and *drops*
the exception: a sweep interrupted at that moment ran on to the end and exited 0, or
stopped with a traceback on stderr (both seen in CI). So the command line installs a
handler (:func:`catch_interrupts`) that remembers the interrupt as well as raising it (and
keeps Python from printing one it had to drop: the flag acts on it instead), and
the long loops (:func:`pistones.analysis.study.executor.run_tasks`) go one step further inside
:func:`deferred_interrupts`: the first Ctrl-C raises nothing, it only sets the flag and says
so; the loop sees it at its next check, cancels the runs not yet started, keeps those in
progress and stops with KeyboardInterrupt (exit status 130). A second Ctrl-C raises at once.
"""
from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager
from typing import Iterator

_pending = False
_deferring: str | None = None          # the note the first Ctrl-C prints while a loop defers it


def _on_sigint(signum, frame) -> None:
    global _pending
    first = not _pending
    _pending = True
    if _deferring is not None and first:
        # os.write, not print: a signal handler may run in the middle of another write to stderr
        os.write(2, f"\npistones: Ctrl-C: {_deferring} (Ctrl-C again to stop at once)\n".encode())
        return
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether a Ctrl-C arrived since :func:`catch_interrupts` was entered."""
    return _pending


def raise_if_interrupted() -> None:
    """Raise KeyboardInterrupt if a Ctrl-C arrived, even one whose exception was swallowed."""
    if _pending:
        raise KeyboardInterrupt


@contextmanager
def catch_interrupts() -> Iterator[None]:
    """Install the remembering SIGINT handler for the duration.

    A no-op outside the main thread, and where SIGINT is ignored: a shell starts background
    jobs that way so that the terminal's Ctrl-C leaves them alone, and pistones keeps it so.
    """
    global _pending
    _pending = False
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
        yield
        return
    previous = signal.signal(signal.SIGINT, _on_sigint)
    previous_hook = sys.unraisablehook

    def hook(unraisable):
        # a KeyboardInterrupt Python could not raise is remembered (the flag): acted on, not printed
        if not (issubclass(unraisable.exc_type, KeyboardInterrupt) and _pending):
            previous_hook(unraisable)
    sys.unraisablehook = hook
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        sys.unraisablehook = previous_hook
        _pending = False


@contextmanager
def deferred_interrupts(note: str) -> Iterator[None]:
    """Within, the first Ctrl-C only sets the flag and prints ``note``; the caller polls
    :func:`interrupted`. A no-op unless :func:`catch_interrupts` installed the handler (a
    library caller keeps Python's own Ctrl-C)."""
    global _deferring
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGINT) is not _on_sigint:
        yield
        return
    before, _deferring = _deferring, note
    try:
        yield
    finally:
        _deferring = before
