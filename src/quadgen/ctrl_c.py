"""Ctrl-C (SIGINT) in the `quadgen` command, in the main thread: delivered where it can stop the
command cleanly from the command's first line (`quadgen.cli_entry`, before NumPy or the CLI is
imported), held back while a Dask cluster starts or closes, and once the command has ended left
to end the process, so that every Ctrl-C stops a command the same way (`quadgen study`: one line,
exit 130).

Python raises KeyboardInterrupt wherever its handler runs. In a LocalCluster that is starting or
closing, that leaves a cluster no one can close (Dask's exit handler then fails with a traceback):
`held` defers it to the end of the block. In the start of a C extension (NumPy's, matplotlib's),
it can leave Python to crash as it exits; in a weak reference's callback (importlib's module
locks) or a `__del__`, Python prints it and goes on as if it had not come: `installed` sends
those again.

This module imports nothing of quadgen and of the standard library only `signal`, `threading`
and what Python's own start has imported, so that the entry point takes Ctrl-C in hand a
millisecond or two after the process's Python starts running its script.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Iterator


def _in_main_thread() -> bool:
    return threading.current_thread() is threading.main_thread()  # where Python handles signals


@contextlib.contextmanager
def held() -> Iterator[list]:
    """Hold back Ctrl-C for the block; the list it gives is not empty if one came."""
    pressed: list[int] = []
    if not _in_main_thread():
        yield pressed
        return
    previous = signal.signal(signal.SIGINT, lambda number, frame: pressed.append(number))
    try:
        yield pressed
    finally:
        signal.signal(signal.SIGINT, previous)


AGAIN = 0.05  # s


def installed() -> tuple | None:
    """From now on every Ctrl-C raises KeyboardInterrupt as Python's own handler does, once it
    can: one that lands in an import, or that Python would report as unraisable and drop (in a
    weak reference's callback, a `__del__`, or the report's own hook), comes again AGAIN seconds
    later. Returns what it replaced, for `restore`; None (nothing done) outside the main thread or
    where SIGINT is ignored (a background job's: the user asked for it)."""
    if not _in_main_thread() or signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        return None

    def again() -> None:
        # Never at once: a signal the timer's thread sent before its start() returned would land
        # in this module's own frames, inside the unraisable hook, where what it raises is lost.
        threading.Timer(AGAIN, os.kill, (os.getpid(), signal.SIGINT)).start()

    def interrupt(number, frame):
        if _importing(frame) or _within(frame, unraisable.__code__):
            again()
            return
        raise KeyboardInterrupt

    def unraisable(report, default=sys.unraisablehook):
        if isinstance(report.exc_value, KeyboardInterrupt):
            again()
        else:
            default(report)

    previous = signal.signal(signal.SIGINT, interrupt), sys.unraisablehook
    sys.unraisablehook = unraisable
    return previous


def restore(previous: tuple | None) -> None:
    """Put back what `installed` replaced."""
    if previous is not None:
        signal.signal(signal.SIGINT, previous[0])
        sys.unraisablehook = previous[1]


@contextlib.contextmanager
def delivered() -> Iterator[None]:
    """`installed` for the block (a command called in a process of its own: `quadgen.cli.main`)."""
    previous = installed()
    try:
        yield
    finally:
        restore(previous)


def ended() -> None:
    """Once a command has ended, done or stopped, as its process ends: a Ctrl-C ends the process
    at once, without a handler (a handler's KeyboardInterrupt would print a traceback of whatever
    it lands in: an exit handler, Dask's threads)."""
    if _in_main_thread() and signal.getsignal(signal.SIGINT) is not signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.SIG_DFL)


def ending() -> None:
    """`ended`, and what the objects a Ctrl-C left half made say as they are collected (a study's
    Dask client and cluster) is not printed."""
    ended()
    if _in_main_thread():
        sys.unraisablehook = lambda report: None


def _importing(frame) -> bool:
    while frame is not None:
        if frame.f_code.co_filename.startswith("<frozen importlib._bootstrap"):
            return True
        frame = frame.f_back
    return False


def _within(frame, code) -> bool:
    """Whether a frame of `code` is on the stack."""
    while frame is not None:
        if frame.f_code is code:
            return True
        frame = frame.f_back
    return False
