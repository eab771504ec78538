"""A Ctrl-C whose KeyboardInterrupt Python swallows (raised inside a ``__del__`` or a weakref
callback) must still stop a sweep: the CI failure of 446e24e, where an interrupted two-worker
sweep ran to the end and exited 0 after "Exception ignored in: WeakValueDictionary...remove"."""
from __future__ import annotations

import gc
import signal
import sys

import pytest

from pistones.analysis.interrupt import catch_interrupts, interrupted, raise_if_interrupted
from pistones.analysis.study.sweep import run_tasks


class _InterruptedWhileCollected:
    """Delivers SIGINT while the interpreter runs its ``__del__``: the exception is swallowed."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        sum(range(10))                             # bytecode, so the handler runs here


def _swallowed_interrupt() -> None:
    _InterruptedWhileCollected()                   # collected at once (refcount 0)
    gc.collect()


def test_a_swallowed_interrupt_is_remembered(monkeypatch):
    swallowed = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: swallowed.append(u.exc_type))
    with catch_interrupts():
        _swallowed_interrupt()                     # no exception reaches this frame ...
        assert interrupted()                       # ... but the flag is set
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
    assert swallowed == [KeyboardInterrupt]        # it really was swallowed


def test_default_handler_is_restored_and_flag_cleared():
    before = signal.getsignal(signal.SIGINT)
    with catch_interrupts():
        assert signal.getsignal(signal.SIGINT) is not before
    assert signal.getsignal(signal.SIGINT) is before
    with catch_interrupts():
        assert not interrupted()                   # a new command starts clean
        raise_if_interrupted()                     # and does not raise


def test_serial_sweep_stops_at_the_next_run_after_a_swallowed_interrupt(monkeypatch):
    swallowed = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: swallowed.append(u.exc_type))
    ran: list[int] = []

    def runner(task):
        if task == 1:
            _swallowed_interrupt()
        ran.append(task)
        return {}

    with catch_interrupts(), pytest.raises(KeyboardInterrupt):
        run_tasks([0, 1, 2, 3], runner, lambda t, rec: None, workers=1, progress=False)
    assert swallowed == [KeyboardInterrupt]
    assert ran == [0, 1]                           # run 1 finished and was stored; 2 and 3 never started
