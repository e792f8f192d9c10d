"""Keep freed memory in flexpin's own processes (the CLI, sweep workers) instead of returning it.

An analysis allocates and frees a few MB of (N, nf, nf) stacks. glibc's malloc hands blocks above
its mmap threshold back to the system on free, and trims the top of the heap once more than its trim
threshold is free there; the next analysis then touches fresh pages, each a page fault. Raising both
thresholds keeps the freed memory for the next run (``docs/performance.md`` gives the effect).

Only processes flexpin owns call :func:`retain_freed_memory`: a library should not retune the
allocator of a user's process. In your own process, call it, or set glibc's environment variables
``MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=134217728`` before Python starts.
"""

from __future__ import annotations

import ctypes

__all__ = ["MMAP_THRESHOLD_BYTES", "TRIM_THRESHOLD_BYTES", "retain_freed_memory"]

#: Blocks from this size on are still mapped per allocation (e.g. the 600 MB stacks of 32768 samples),
#: and go back to the system when freed.
MMAP_THRESHOLD_BYTES = 32 << 20
#: Free memory kept at the top of the heap before it is trimmed.
TRIM_THRESHOLD_BYTES = 128 << 20

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # glibc's mallopt parameters (malloc.h)


def retain_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds for this process; ``False`` where not glibc.

    Setting them again is harmless, so a process may call this more than once.
    """
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library the interpreter runs on
    except (OSError, AttributeError, TypeError):  # no mallopt (macOS), no CDLL(None) (Windows)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD_BYTES)
    )
