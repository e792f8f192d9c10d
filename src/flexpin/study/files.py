"""Reading the files a study names: regular files only, under a size cap, errors naming the key.

A study, its URDF and a trajectory file are read once, whole, when the study is loaded. A name that
leads to a device (``/dev/zero``), a FIFO or a socket is refused before anything is read, and so is a
file larger than :data:`MAX_FILE_BYTES`; a name the system refuses (too long, a loop of links) is a
message, not a crash.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from flexpin.errors import StudyError, short_text

__all__ = ["MAX_FILE_BYTES", "read_file"]

#: The largest file a study may name (the study, its URDF, a trajectory file) [bytes].
MAX_FILE_BYTES = 64 * 2**20


def read_file(path: Path, what: str, key: str | None = None) -> bytes:
    """The bytes of a regular file the study needs (at most ``MAX_FILE_BYTES``), or why not.

    The file is opened without blocking (a FIFO would wait for a writer) and checked on the open
    descriptor: a device (``/dev/zero``), FIFO or socket is refused, and so is a file past the size cap,
    before anything is read.
    """
    name = short_text(str(path), 300)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise StudyError(f"{what} {name} does not exist", key=key) from None
    except IsADirectoryError:
        raise StudyError(f"{what} {name} is a directory, not a file", key=key) from None
    except (OSError, ValueError) as exc:  # ENAMETOOLONG, EACCES, ELOOP, ...; ValueError: a NUL byte
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else str(exc)
        raise StudyError(f"{what} {name} cannot be read: {reason}", key=key) from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise StudyError(f"{what} {name} is a directory, not a file", key=key)
        if not stat.S_ISREG(info.st_mode):
            raise StudyError(f"{what} {name} is not a regular file (a device, FIFO or socket)", key=key)
        if info.st_size > MAX_FILE_BYTES:
            raise StudyError(
                f"{what} {name} is {info.st_size / 2**20:.0f} MiB; at most {MAX_FILE_BYTES // 2**20} MiB "
                "are read",
                key=key,
            )
        with os.fdopen(fd, "rb", closefd=True) as stream:
            fd = -1
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise StudyError(f"{what} {name} cannot be read: {exc.strerror or exc}", key=key) from None
    finally:
        if fd >= 0:
            os.close(fd)
    if len(data) > MAX_FILE_BYTES:  # it grew while read
        raise StudyError(f"{what} {name} is larger than {MAX_FILE_BYTES // 2**20} MiB", key=key)
    return data
