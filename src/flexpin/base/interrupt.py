"""SIGINT and SIGTERM of the flexpin process: recorded in one flag, raised, and checked before every commit.

A library may swallow the exception a signal handler raises (trimesh wraps its imports in ``except
BaseException``), so raising alone cannot stop a run. The handler installed by :func:`install`
therefore first records the signal in this module's flag (the one piece of process state flexpin
keeps: signals belong to the process), then raises ``KeyboardInterrupt`` (SIGINT) or
:class:`Terminated` (SIGTERM). Whoever is about to make work permanent calls :func:`check`, which
raises again while the flag is set; the output writer (:mod:`flexpin.io`) does so before it renames
anything, and inside :func:`deferred` (its renames) a signal is only recorded, so the commit can be
undone as a whole. The command line returns ``128 + signum`` (130, 143) whenever the flag is set.

The ``flexpin`` command installs the handler first (``flexpin.__main__``), before the heavy imports,
which run with signals recorded only. Before that (the interpreter's start and ``import flexpin``, a
few tens of milliseconds) the dispositions are Python's: SIGTERM kills the process, SIGINT raises
``KeyboardInterrupt``; either way nothing has been written yet.
"""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Iterator
from types import FrameType
from typing import Any

__all__ = [
    "Terminated",
    "install",
    "restore",
    "received",
    "reset",
    "check",
    "deferred",
    "arm_finish",
    "committed",
    "finished",
    "exit_code",
    "raise_for",
    "default_in_worker",
]

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Terminated(SystemExit):
    """Raised by the SIGTERM handler (a ``SystemExit``, so ``except Exception`` does not stop it)."""


class _State:
    """The process's signal state (class attributes: one per process, as signals are)."""

    signum: int | None = None  # the first SIGINT/SIGTERM received since :func:`reset`
    defer: int = 0  # > 0: inside :func:`deferred`, record only
    done: bool = False  # the command's outputs are committed: later signals do not change the exit code
    armed: bool = False  # the next commit is the command's last: it sets ``done``
    starting: bool = False  # the command's modules are being imported: record only


def raise_for(signum: int) -> None:
    """Raise the exception of a signal: ``KeyboardInterrupt`` for SIGINT, :class:`Terminated` else."""
    if signum == signal.SIGINT:
        raise KeyboardInterrupt
    raise Terminated(128 + signum)


def _handler(signum: int, frame: FrameType | None) -> None:
    if _State.signum is None:
        _State.signum = signum
    if _State.defer == 0 and not _State.starting:
        raise_for(signum)


def install(starting: bool = False) -> tuple[Any, ...] | None:
    """Install the recording handler for SIGINT and SIGTERM (in the main thread only).

    Args:
        starting: The command's modules are about to be imported: until the next ``install()`` a
            signal is only recorded (so that no import can swallow it and no traceback shows); the
            command raises it when it starts (:func:`check`).

    Returns:
        The previous handlers (for :func:`restore`), or ``None`` outside the main thread.
    """
    _State.starting = starting
    try:
        return tuple(signal.signal(s, _handler) for s in SIGNALS)
    except ValueError:  # not the main thread: signals are not ours to handle
        return None


def restore(previous: tuple[Any, ...] | None) -> None:
    """Put back the handlers :func:`install` returned."""
    if previous is not None:
        for s, handler in zip(SIGNALS, previous, strict=True):
            signal.signal(s, handler)


def received() -> int | None:
    """The signal number recorded since the last :func:`reset`, or ``None``."""
    return _State.signum


def reset() -> None:
    """Forget recorded signals (the start of a command)."""
    _State.signum, _State.defer, _State.done, _State.armed = None, 0, False, False


def check() -> None:
    """Raise the recorded signal's exception again (a library may have swallowed the first one)."""
    if _State.signum is not None and not _State.done:
        raise_for(_State.signum)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Inside, SIGINT and SIGTERM are only recorded; the caller checks :func:`received` before leaving."""
    _State.defer += 1
    try:
        yield
    finally:
        _State.defer -= 1


def arm_finish() -> None:
    """Declare the next commit the command's last one (see :func:`committed`)."""
    _State.armed = True


def committed() -> None:
    """Called by the output writer inside :func:`deferred`, once no signal is recorded and all is renamed.

    After the command's last commit (:func:`arm_finish`) a signal still stops the process (e.g. while it
    prints), but no longer changes the exit code: the work is complete, and no moment is left between
    the commit and the end of the command where a signal could report that nothing was written.
    """
    if _State.armed:
        _State.done = True


def finished() -> bool:
    """Whether the command's last commit is done (since the last :func:`reset`)."""
    return _State.done


def exit_code() -> int | None:
    """``128 + signum`` of a signal received before the work was committed, else ``None``.

    :func:`committed` ends the work only when no signal is recorded, so one recorded afterwards came late.
    """
    if _State.signum is None or _State.done:
        return None
    return 128 + _State.signum


def default_in_worker() -> None:
    """In a worker process: SIGINT and SIGTERM kill it at once (the parent collects the results)."""
    reset()
    for s in SIGNALS:
        signal.signal(s, signal.SIG_DFL)
