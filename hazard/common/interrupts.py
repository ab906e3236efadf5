"""Ctrl-C and SIGTERM: a run or an ensemble ends in one line, with exit code 130, and loses nothing kept.

:func:`handled` installs handlers for SIGINT and SIGTERM that raise :class:`RunInterrupted` (a
``KeyboardInterrupt``, so ``except Exception`` never swallows it). When the signal lands while the compiled core
is running, CPython reports it as a ``SystemError`` raised *from* the interrupt once the kernel returns;
:func:`interruption` finds the interrupt behind either form, so the command line can print one line instead of a
traceback. A second signal while the first is being handled ends the process at once (exit 130).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
from contextlib import contextmanager

EXIT_CODE = 130  # 128 + SIGINT, what shells report for an interrupted command


class RunInterrupted(KeyboardInterrupt):
    """The user (SIGINT) or the system (SIGTERM) asked the run to stop.

    signal_name : ``"SIGINT"`` or ``"SIGTERM"``; committed : the outputs had been written completely just before.
    """

    def __init__(self, signal_name: str = "SIGINT", committed: bool = False):
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.committed = committed


def interruption(exc: BaseException | None) -> RunInterrupted | None:
    """The :class:`RunInterrupted` (or plain ``KeyboardInterrupt``) behind ``exc``, following its causes."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, RunInterrupted):
            return exc
        if isinstance(exc, KeyboardInterrupt):
            return RunInterrupted("SIGINT")
        exc = exc.__cause__ or exc.__context__
    return None


@contextmanager
def handled():
    """SIGINT and SIGTERM raise :class:`RunInterrupted` inside the block (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    state = {"count": 0}

    def handler(signum, frame):
        state["count"] += 1
        if state["count"] > 1:  # a second Ctrl-C: the user wants out now
            print("\ninterrupted again: exiting at once", file=sys.stderr, flush=True)
            os._exit(EXIT_CODE)
        raise RunInterrupted(signal.Signals(signum).name)

    old = _install(handler)
    try:
        yield
    finally:
        _restore(old)


@contextmanager
def held():
    """Hold SIGINT/SIGTERM off inside the block (a few renames that must not stop half-way), then raise
    :class:`RunInterrupted` with ``committed=True`` if one came: the block's work is complete."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    old = _install(lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        _restore(old)
    if caught:
        raise RunInterrupted(signal.Signals(caught[0]).name, committed=True)


def _install(handler) -> dict:
    old = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        try:
            old[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # not settable here (an embedding application's own handlers)
            pass
    return old


def _restore(old: dict) -> None:
    for sig, handler in old.items():
        signal.signal(sig, handler)


__all__ = ["EXIT_CODE", "RunInterrupted", "handled", "held", "interruption"]
