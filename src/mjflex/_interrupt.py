"""Ctrl-C and SIGTERM that are never lost.

Python raises KeyboardInterrupt where the main thread happens to be; when that is inside a
callback from C (numba's compiler calls back into Python while it caches machine code) the
exception is printed as "ignored" and the interrupt is gone. The command line installs
:func:`install`: the handler also records the request, and :func:`check`, called by the rollout
loop every few ticks, raises it again at a safe point.

SIGTERM (``kill PID``, a service manager stopping a job) is handled like SIGINT: it raises
:class:`Terminated`, a ``KeyboardInterrupt``, so every clean-up an interrupt runs (finished sweep
points kept, pool workers ended, temporaries and folder locks removed) runs for it too; the
command line then exits 143 (128 + 15) instead of 130 (:func:`exit_status`).

A Python handler runs only between bytecodes: a process stuck in native code that holds the GIL
(seen: rerun's stdout sink deadlocking when the reader goes away in the first bytes, ``--rrd - |
head -c 100``) would never take it, and SIGTERM, unlike its default action, would not end it. So
:func:`install` also forks a small watchdog (before the numerical stack is loaded): the signal's
C-level handler writes its number to a pipe (``signal.set_wakeup_fd``, no GIL needed) and the
handler, once it runs, a mark; a SIGTERM not taken within :data:`GRACE_S` ends the process with
SIGKILL. The watchdog leaves with its parent (end of the pipe, or a new parent process id).
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time

__all__ = ["install", "check", "requested", "Terminated", "exit_status", "signal_word",
           "HANDLED"]

HANDLED = (signal.SIGINT, signal.SIGTERM)
GRACE_S = 5.0
"""How long a SIGTERM may wait for its handler before the watchdog ends the process (SIGKILL)."""
_TAKEN = b"\xff"  # written by the handler when it runs (no signal has that number)
_requested = 0  # the signal number of the last request, 0: none
_watchdog_fd = -1  # the write end of the watchdog's pipe, -1: no watchdog


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised where SIGINT raises KeyboardInterrupt (handled the same way)."""


def _raise(signum: int) -> None:
    raise Terminated if signum == signal.SIGTERM else KeyboardInterrupt


def _handler(signum, frame):  # noqa: ANN001 - signal handler signature
    global _requested
    _requested = signum
    if _watchdog_fd >= 0:
        try:
            os.write(_watchdog_fd, _TAKEN)
        except OSError:
            pass
    _raise(signum)


def _watch(fd: int, parent: int) -> None:
    """The watchdog's loop (in the forked child): a SIGTERM of ``parent`` its handler has not
    taken within :data:`GRACE_S` ends ``parent`` with SIGKILL."""
    deadline: float | None = None
    while os.getppid() == parent:
        wait = 1.0 if deadline is None else max(0.0, min(1.0, deadline - time.monotonic()))
        ready, _, _ = select.select([fd], [], [], wait)
        if not ready:
            if deadline is not None and time.monotonic() >= deadline:
                os.kill(parent, signal.SIGKILL)
                return
            continue
        data = os.read(fd, 256)
        if not data:  # every writer has ended
            return
        for byte in data:
            if byte == _TAKEN[0]:
                deadline = None
            elif byte == signal.SIGTERM and deadline is None:
                deadline = time.monotonic() + GRACE_S


def _start_watchdog() -> None:
    """Fork the watchdog of :func:`_watch` and point the signals' wakeup fd at its pipe (where
    the platform has neither fork nor a wakeup fd, nothing)."""
    global _watchdog_fd
    if _watchdog_fd >= 0 or not hasattr(os, "fork"):
        return
    try:
        read, write = os.pipe()
        os.set_blocking(write, False)
        parent = os.getpid()
        pid = os.fork()
    except OSError:
        return
    if pid == 0:  # the watchdog: it leaves the signals to its parent
        try:
            os.close(write)
            for signum in HANDLED:
                signal.signal(signum, signal.SIG_IGN)
            _watch(read, parent)
        finally:
            os._exit(0)
    os.close(read)
    try:
        signal.set_wakeup_fd(write, warn_on_full_buffer=False)
    except (ValueError, OSError):
        os.close(write)
        return
    _watchdog_fd = write


def _unraisable(info) -> None:  # noqa: ANN001 - sys.unraisablehook's argument
    """An interrupt swallowed by a callback from C is recorded, not printed as a traceback; so
    is whatever a finalizer raises once an interrupt was requested. An interrupt that lands in a
    library's clean-up can leave its object half closed (llvmlite's ``ObjectRef.close``, cut
    between ``del self._as_parameter_`` and ``self._closed = True`` by a Ctrl-C during numba's
    compile, raises AttributeError from ``__del__`` later, at shutdown): noise after the
    command's one line, not a fault of the run."""
    if isinstance(info.exc_value, KeyboardInterrupt) or _requested:
        return
    sys.__unraisablehook__(info)


def install() -> None:
    """Route SIGINT and SIGTERM through the recording handler (main thread only; elsewhere a
    no-op), start the watchdog of a SIGTERM the handler cannot take, and keep an interrupt that a
    callback from C swallowed off the terminal."""
    global _requested
    _requested = 0
    if threading.current_thread() is threading.main_thread():
        _start_watchdog()
        for signum in HANDLED:
            signal.signal(signum, _handler)
        sys.unraisablehook = _unraisable


def requested() -> bool:
    return bool(_requested)


def check() -> None:
    """Raise KeyboardInterrupt (:class:`Terminated` for SIGTERM) if an interrupt was requested
    (and perhaps swallowed)."""
    if _requested:
        _raise(_requested)


def exit_status(exc: BaseException | None = None) -> int:
    """The exit status of a command ended by ``exc`` (an interrupt, or what a handler of one
    raised instead): 143 (128 + SIGTERM) if a :class:`Terminated` is in its chain or the last
    signal was SIGTERM, else 130 (SIGINT, also a KeyboardInterrupt raised without a signal)."""
    seen = 0
    while exc is not None and seen < 20:
        if isinstance(exc, Terminated):
            return 128 + signal.SIGTERM
        exc, seen = exc.__cause__ or exc.__context__, seen + 1
    return 128 + (signal.SIGTERM if _requested == signal.SIGTERM else signal.SIGINT)


def signal_word(status: int) -> str:
    """How the CLI's one line names the interrupt of exit status ``status``."""
    return "terminated" if status == 128 + signal.SIGTERM else "interrupted"
