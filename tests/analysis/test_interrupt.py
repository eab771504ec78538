"""Ctrl-C from the command line: never lost, never a traceback, and a sweep keeps its runs.

The CI failures of 446e24e and 6a75b5b: a KeyboardInterrupt raised while Python ran a weakref
callback was dropped ("Exception ignored in: WeakValueDictionary...remove", printed with a
traceback), so an interrupted two-worker sweep ran to its end and exited 0, or exited 130 with a
traceback on stderr."""
from __future__ import annotations

import gc
import signal
import sys
import time

import pytest

from pistones.analysis.interrupt import catch_interrupts, deferred_interrupts, interrupted, raise_if_interrupted
from pistones.analysis.study.executor import run_tasks


@pytest.fixture(autouse=True)
def terminal_sigint():
    """Python's own Ctrl-C, as in a terminal, whatever the test run inherited (a background job
    starts with SIGINT ignored)."""
    before = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, before)


class _InterruptedWhileCollected:
    """Delivers SIGINT while the interpreter runs its ``__del__``: the exception is dropped."""

    def __del__(self):
        signal.raise_signal(signal.SIGINT)
        sum(range(10))                             # bytecode, so the handler runs here


def _swallowed_interrupt() -> None:
    _InterruptedWhileCollected()                   # collected at once (refcount 0)
    gc.collect()


def test_a_swallowed_interrupt_is_remembered_and_not_printed(monkeypatch):
    seen = []
    monkeypatch.setattr(sys, "unraisablehook", lambda u: seen.append(u.exc_type))
    with catch_interrupts():
        _swallowed_interrupt()                     # no exception reaches this frame ...
        assert interrupted()                       # ... but the flag is set
        with pytest.raises(KeyboardInterrupt):
            raise_if_interrupted()
        assert seen == []                          # and Python printed nothing (no traceback)

        class Other:
            def __del__(self):
                raise ValueError("another unraisable error")
        Other()
        gc.collect()
        assert seen == [ValueError]                # other unraisable errors still reach the hook
    assert sys.unraisablehook is not None and signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_without_the_handler_python_drops_it():
    """The failure itself, so the test above is known to test something: outside
    catch_interrupts the interrupt is dropped and nothing remembers it."""
    seen = []
    old = sys.unraisablehook
    sys.unraisablehook = lambda u: seen.append(u.exc_type)
    try:
        _swallowed_interrupt()
    finally:
        sys.unraisablehook = old
    assert seen == [KeyboardInterrupt] and not interrupted()


def test_an_ignored_sigint_stays_ignored():
    """A background job (SIGINT ignored by its shell) keeps ignoring Ctrl-C under pistones."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with catch_interrupts(), deferred_interrupts("note"):
        assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
        signal.raise_signal(signal.SIGINT)         # ignored: nothing raised, nothing remembered
        assert not interrupted()


def test_default_handler_is_restored_and_flag_cleared():
    before = signal.getsignal(signal.SIGINT)
    with catch_interrupts():
        assert signal.getsignal(signal.SIGINT) is not before
    assert signal.getsignal(signal.SIGINT) is before
    with catch_interrupts():
        assert not interrupted()                   # a new command starts clean
        raise_if_interrupted()                     # and does not raise
    with deferred_interrupts("note"):              # without the handler: Python's own Ctrl-C
        with pytest.raises(KeyboardInterrupt):
            signal.raise_signal(signal.SIGINT)


def test_serial_sweep_finishes_the_run_in_progress_and_stops(capfd):
    ran, stored = [], []

    def runner(task):
        if task == 1:
            signal.raise_signal(signal.SIGINT)     # the user's Ctrl-C, in the middle of run 1
            time.sleep(0.01)
        ran.append(task)
        return {}

    with catch_interrupts(), pytest.raises(KeyboardInterrupt):
        run_tasks([0, 1, 2, 3], runner, lambda t, rec: stored.append(t), workers=1, progress=False)
    assert ran == stored == [0, 1]                 # run 1 finished and was stored; 2 and 3 never started
    assert "pistones: Ctrl-C: finishing the runs in progress" in capfd.readouterr().err


def test_a_second_ctrl_c_stops_at_once():
    stored = []

    def runner(task):
        if task == 1:
            signal.raise_signal(signal.SIGINT)
            signal.raise_signal(signal.SIGINT)     # raises here
        return {}

    with catch_interrupts(), pytest.raises(KeyboardInterrupt):
        run_tasks([0, 1, 2], runner, lambda t, rec: stored.append(t), workers=1, progress=False)
    assert stored == [0]


def _slow_runner(task):
    time.sleep(0.3)
    return {"task": task}


def test_pool_sweep_keeps_the_runs_in_progress_and_cancels_the_rest():
    stored = []

    def done(task, rec):
        assert rec == {"task": task}
        stored.append(task)
        if len(stored) == 1:
            signal.raise_signal(signal.SIGINT)     # Ctrl-C once the first run is stored

    todo = list(range(12))
    with catch_interrupts(), pytest.raises(KeyboardInterrupt):
        run_tasks(todo, _slow_runner, done, workers=2, progress=False)
    # the sweep hands the pool workers + 1 runs at a time: those finish and are kept (run 0,
    # whose result came with the Ctrl-C, and runs 1 and 2); the other nine never start
    assert sorted(stored) in ([0, 1], [0, 1, 2]) and stored[0] in (0, 1)
