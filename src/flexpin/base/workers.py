"""Worker processes that never outlive their parent and stop at once on Ctrl-C or SIGTERM.

A ``concurrent.futures.ProcessPoolExecutor`` left to itself keeps its workers busy after the parent
is interrupted (each worker catches the signal's exception per task and takes the next one, and the
interpreter's exit joins the running tasks), and workers of a parent killed with SIGKILL live on
under PID 1. The pool of :func:`process_pool` differs in three ways:

- in each worker SIGINT and SIGTERM have their default action (the process ends at once: a signal to
  the process group stops the workers, the parent handles it alone);
- each worker runs a daemon thread that ends the worker (``os._exit``) within
  :data:`WATCH_INTERVAL_S` once its parent is gone (its parent process id changes);
- :func:`stop_pool` cancels the pending tasks and terminates the workers, for a parent that was
  interrupted.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import threading
import time
from collections.abc import Callable
from concurrent.futures import Executor, ProcessPoolExecutor
from typing import Any

from flexpin.base import interrupt

__all__ = ["WATCH_INTERVAL_S", "process_pool", "stop_pool"]

#: How often a worker looks whether its parent is still alive [s].
WATCH_INTERVAL_S = 0.2


def _watch_parent(parent: int) -> None:
    while True:
        time.sleep(WATCH_INTERVAL_S)
        if os.getppid() != parent:
            os._exit(1)  # the parent is gone: nobody collects this worker's results


def _start_worker(setup: Callable[[], Any] | None) -> None:
    interrupt.default_in_worker()
    threading.Thread(target=_watch_parent, args=(os.getppid(),), daemon=True, name="flexpin-parent").start()
    if setup is not None:
        setup()


def process_pool(workers: int, setup: Callable[[], Any] | None = None) -> ProcessPoolExecutor:
    """A process pool of ``workers`` processes as described above.

    Args:
        workers: Number of processes (>= 1).
        setup: Called once in each worker after the signal set-up (a picklable module-level function).
    """
    return ProcessPoolExecutor(max_workers=workers, initializer=_start_worker, initargs=(setup,))


def _quiet_wakeup(executor: Executor) -> None:
    """Let the pool's wake-up pipe fail quietly once its manager has closed it.

    Python 3.11's exit hook of ``concurrent.futures`` writes to every pool's wake-up pipe; a pool stopped
    without waiting may have closed it already, and the hook then prints an ignored ``OSError`` with a
    traceback after flexpin's own one-line message. The write is made to suppress that error.
    """
    wakeup = getattr(executor, "_executor_manager_thread_wakeup", None)
    send = getattr(wakeup, "wakeup", None)
    if send is None:
        return

    def quiet() -> None:
        with contextlib.suppress(OSError, ValueError):
            send()

    with contextlib.suppress(Exception):
        wakeup.wakeup = quiet  # type: ignore[union-attr]


def stop_pool(executor: Executor) -> None:
    """Cancel the pending tasks and end the worker processes now (the parent was interrupted).

    A ``ProcessPoolExecutor``'s workers are terminated (SIGTERM, then SIGKILL after half a second);
    other executors are shut down without waiting.
    """
    procs: list[Any] = []
    if isinstance(executor, ProcessPoolExecutor):
        procs = list((getattr(executor, "_processes", None) or {}).values())
        if not procs:
            procs = multiprocessing.active_children()
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.terminate()
    _quiet_wakeup(executor)
    with contextlib.suppress(Exception):
        executor.shutdown(wait=False, cancel_futures=True)
    deadline = time.monotonic() + 0.5
    for proc in procs:
        with contextlib.suppress(Exception):
            proc.join(max(0.0, deadline - time.monotonic()))
            if proc.is_alive():
                proc.kill()
                proc.join(0.5)
