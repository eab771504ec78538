"""Ctrl-C that is never lost: a SIGINT handler that remembers the interrupt.

Python's default handler raises KeyboardInterrupt wherever the main thread happens to be.
When that is inside a weakref callback or a ``__del__`` (the process pool's bookkeeping,
xarray's caches), the interpreter prints "Exception ignored in ..." and *drops* the
exception, so a sweep interrupted at that moment ran on to the end and exited 0 (seen in CI).
The handler here raises as before but also sets a flag; the long loops call
:func:`raise_if_interrupted` between runs, and the command line checks it once more on the
way out, so a swallowed interrupt still stops the job with exit status 130.
"""
from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Iterator

_pending = False


def _on_sigint(signum, frame) -> None:
    global _pending
    _pending = True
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
    """Install the remembering SIGINT handler for the duration (main thread only; elsewhere a no-op)."""
    global _pending
    _pending = False
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, _on_sigint)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
