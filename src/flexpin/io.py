"""Output files: checked before the work, staged to temporary files, committed all together; JSON.

Every file flexpin writes goes through an :class:`OutputSet` (one file alone through
:func:`atomic_write`, a set of one):

1. **Declare** every output before the work (:meth:`OutputSet.file`, :meth:`OutputSet.folder`). A path
   must be absent or a regular file: a directory, a symbolic link, a FIFO, a device node or a socket is
   refused, since the rename would replace it by a regular file. It must not be one of the command's
   input files, nor declared twice; its names must fit the file system (255 bytes a name, 4095 a path);
   its folder must exist and be writable (probed by creating and removing a file there, so a read-only
   file system is caught even for the superuser).
2. **Stage** each one (:meth:`OutputSet.stage`): its bytes go to a temporary file ``.flexpin-XXXXXXXX.tmp``
   in the target's folder (a short name whatever the target's length), flushed and synced.
3. **Commit** (:meth:`OutputSet.commit`): with SIGINT and SIGTERM deferred
   (:func:`flexpin.base.interrupt.deferred`), each temporary file takes the permission bits (and,
   where permitted, the owner) of the file it replaces and is renamed over it (``os.replace``, atomic
   on POSIX). The old files are kept as hard links until every rename has succeeded; a failure or a
   signal in between puts them back, so the set changes all together or not at all.

Before the commit, any failure or interruption removes every temporary file (and a folder the set
created, when still empty): the old files stay byte-identical and no new file appears. ``-`` names
standard output where a command allows it; its bytes are written at the commit, before the renames.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import secrets
import shutil
import stat
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from flexpin.base import interrupt
from flexpin.errors import OutputError

__all__ = [
    "OutputSet",
    "STDOUT",
    "atomic_write",
    "write_json",
    "write_text",
    "json_text",
    "check_output_path",
    "to_plain",
]

#: The output name that means standard output (where the command allows it).
STDOUT = "-"
#: Longest path [bytes] the checks accept (Linux ``PATH_MAX`` less the final NUL).
PATH_MAX = 4095
#: Longest file name [bytes] when the file system does not say (``NAME_MAX`` of most file systems).
NAME_MAX = 255
_PREFIX = ".flexpin-"

Content = str | bytes | Callable[[IO[bytes]], None]

_KINDS = (
    (stat.S_ISLNK, "a symbolic link"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def to_plain(x: Any, where: str = "") -> Any:
    """Turn numpy arrays and scalars into lists and floats; refuse NaN and infinity.

    Raises:
        OutputError: A value is not finite (naming where it sits).
    """
    if isinstance(x, dict):
        return {str(k): to_plain(v, f"{where}.{k}" if where else str(k)) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [to_plain(v, where) for v in x]
    if isinstance(x, np.ndarray):
        return to_plain(x.tolist(), where)
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        if not math.isfinite(float(x)):
            raise OutputError(f"refusing to write a non-finite number at {where or 'top level'}")
        return float(x)
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, Path):
        return str(x)
    raise OutputError(f"cannot write a {type(x).__name__} at {where or 'top level'} as JSON")


def _short(path: str | os.PathLike[str], limit: int = 160) -> str:
    """The path quoted for a message, shortened in the middle when very long."""
    text = os.fspath(path)
    if len(text) > limit:
        text = text[: limit // 2] + "..." + text[-limit // 2 :]
    return repr(text)


def _name_max(folder: Path) -> int:
    """The longest file name [bytes] of the file system of ``folder`` (or of its nearest ancestor)."""
    for place in (folder, *folder.parents):
        try:
            return int(os.pathconf(place, "PC_NAME_MAX"))
        except (OSError, ValueError):
            continue
    return NAME_MAX


def _check_names(path: Path, flag: str) -> None:
    """Refuse a NUL character, a path longer than :data:`PATH_MAX`, or a name longer than the limit."""
    text = os.fspath(path)
    if "\0" in text:
        raise OutputError(f"{flag} {_short(text)}: a path cannot contain a NUL character", key=flag)
    size = len(os.fsencode(text))
    if size > PATH_MAX:
        raise OutputError(
            f"{flag} {_short(text)}: the path has {size} bytes, more than the system's limit of {PATH_MAX}",
            key=flag,
        )
    limit = _name_max(Path(os.path.abspath(text)).parent)
    for part in path.parts:
        n = len(os.fsencode(part))
        if n > limit:
            raise OutputError(
                f"{flag} {_short(text)}: the name {_short(part, 40)} has {n} bytes, more than the file "
                f"system's limit of {limit}",
                key=flag,
            )


def _kind(mode: int) -> str | None:
    """What a file of ``mode`` is when it is neither a regular file nor a directory."""
    for test, name in _KINDS:
        if test(mode):
            return name
    return None


def _lstat(path: Path, flag: str) -> os.stat_result | None:
    """``os.lstat`` of a declared output, ``None`` when absent; refuses what is not a regular file."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return None
    except NotADirectoryError:
        raise OutputError(f"{flag} {_short(path)}: a folder on the path is a file", key=flag) from None
    except OSError as exc:
        raise OutputError(f"{flag} {_short(path)}: {exc.strerror or exc}", key=flag) from None
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{flag} {_short(path)} is a directory; give a file name", key=flag)
    kind = _kind(st.st_mode)
    if kind is not None:
        raise OutputError(
            f"{flag} {_short(path)} is {kind}, not a regular file; flexpin replaces only regular files"
            + (" (name the file the link points to)" if kind == "a symbolic link" else ""),
            key=flag,
        )
    return st


def _probe(folder: Path, flag: str, path: Path) -> None:
    """Refuse a missing or unwritable folder (probed by creating and removing a file in it)."""
    if not folder.is_dir():
        what = "does not exist" if not folder.exists() else "is not a directory"
        raise OutputError(f"{flag}: output directory {_short(folder)} of {_short(path)} {what}", key=flag)
    if not os.access(folder, os.W_OK):
        raise OutputError(
            f"{flag}: output directory {_short(folder)} of {_short(path)} is not writable", key=flag
        )
    try:
        fd, name = tempfile.mkstemp(prefix=_PREFIX, suffix=".probe", dir=folder)
    except OSError as exc:
        raise OutputError(
            f"{flag}: output directory {_short(folder)} of {_short(path)} is not writable: "
            f"{exc.strerror or exc}",
            key=flag,
        ) from None
    os.close(fd)
    os.unlink(name)


def _default_mode() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _take_mode(tmp: str, old: os.stat_result | None) -> None:
    """Give the staged file the mode (and, where permitted, the owner) of the file it replaces."""
    if old is None:
        os.chmod(tmp, _default_mode())
        return
    mine = os.stat(tmp)
    if (mine.st_uid, mine.st_gid) != (old.st_uid, old.st_gid):
        with contextlib.suppress(PermissionError):  # only the superuser gives a file away
            os.chown(tmp, old.st_uid, old.st_gid)
    os.chmod(tmp, stat.S_IMODE(old.st_mode))


def _keep_old(target: Path) -> str:
    """A second name of the file ``target`` (a hard link; a copy where links are not possible)."""
    folder = target.parent
    for _ in range(100):
        name = str(folder / f"{_PREFIX}{secrets.token_hex(4)}.old")
        try:
            os.link(target, name, follow_symlinks=False)
            return name
        except FileExistsError:
            continue
        except OSError:
            break
    fd, name = tempfile.mkstemp(prefix=_PREFIX, suffix=".old", dir=folder)
    os.close(fd)
    try:
        shutil.copy2(target, name)
    except BaseException:
        os.unlink(name)
        raise
    return name


def _unlink(name: str | None) -> None:
    if name is not None:
        with contextlib.suppress(OSError):
            os.unlink(name)


@dataclass
class _Output:
    """One declared output file: where it goes, which flag named it, its staged and kept files."""

    path: Path
    flag: str
    tmp: str | None = None
    old: str | None = None
    replaced: bool = False


class OutputSet:
    """The output files of one command: declared and checked first, staged, then committed together.

    Args:
        inputs: The files the command reads (e.g. ``Study.files``): an output may not be one of them.
        stdout: Where ``-`` goes (a binary stream; default ``sys.stdout.buffer`` at the commit).

    Used as a context manager, every file still staged when the block ends (by an exception, or
    without a commit) is removed.
    """

    def __init__(
        self, inputs: Iterable[str | os.PathLike[str]] = (), stdout: IO[bytes] | None = None
    ) -> None:
        self._inputs = [Path(p) for p in inputs]
        self._outputs: dict[str, _Output] = {}
        self._planned: dict[str, Path] = {}  # folders to create at staging
        self._created: list[Path] = []
        self._probed: set[str] = set()
        self._stdout_flag: str | None = None
        self._stdout_data: io.BytesIO | None = None
        self._stdout = stdout

    # -- declaring -------------------------------------------------------------------------------
    @property
    def stdout_flag(self) -> str | None:
        """The flag whose output goes to standard output, or ``None``."""
        return self._stdout_flag

    def file(self, path: str | os.PathLike[str], flag: str = "output", stdout: bool = False) -> Path | None:
        """Declare and check one output file.

        Args:
            path: The file, or ``-`` for standard output (only with ``stdout``).
            flag: The option that named it, for the messages (``--json``).
            stdout: Whether ``-`` (standard output) is allowed for this output.

        Returns:
            The path, or ``None`` for standard output.

        Raises:
            OutputError: The path cannot be written, or must not be (see the module docstring).
        """
        if os.fspath(path) == STDOUT:
            if not stdout:
                raise OutputError(
                    f"{flag} -: this output cannot go to standard output; give a file name", key=flag
                )
            if self._stdout_flag is not None:
                raise OutputError(
                    f"{flag} -: only one output can go to standard output "
                    f"({self._stdout_flag} - does already)",
                    key=flag,
                )
            self._stdout_flag = flag
            self._stdout_data = io.BytesIO()
            return None
        target = Path(path)
        _check_names(target, flag)
        folder = target.parent
        if os.path.abspath(folder) not in self._planned:
            if os.path.abspath(folder) not in self._probed:
                _probe(folder, flag, target)
                self._probed.add(os.path.abspath(folder))
            st = _lstat(target, flag)
        else:
            st = None
        key = os.path.realpath(target)
        if key in self._outputs:
            other = self._outputs[key].flag
            raise OutputError(f"{flag} {_short(target)} names the same file as {other}", key=flag)
        for source in self._inputs:
            same = os.path.realpath(source) == key
            if not same and st is not None:
                with contextlib.suppress(OSError):
                    same = os.path.samefile(source, target)
            if same:
                raise OutputError(
                    f"{flag} {_short(target)} is one of the command's input files; "
                    "give another name (the input would be overwritten)",
                    key=flag,
                )
        self._outputs[key] = _Output(target, flag)
        return target

    def folder(self, path: str | os.PathLike[str], flag: str, names: Iterable[str]) -> Path:
        """Declare an output folder (created at staging if missing) and the files it will hold.

        Args:
            path: The folder; an existing one (or a link to one) is kept, a missing one is created in
                its existing parent.
            flag: The option that named it (``--plots``).
            names: The file names that will be written in it; each is checked as by :meth:`file`.

        Returns:
            The folder.

        Raises:
            OutputError: The folder is a file, its parent is missing or unwritable, or a name is refused.
        """
        folder = Path(path)
        if os.fspath(path) == STDOUT:
            raise OutputError(f"{flag} -: give a folder, not standard output", key=flag)
        _check_names(folder, flag)
        if folder.exists() and not folder.is_dir():
            raise OutputError(f"{flag}: output directory {_short(folder)} is a file, not a folder", key=flag)
        if not folder.exists():
            if folder.is_symlink():
                raise OutputError(
                    f"{flag}: output directory {_short(folder)} is a dangling symbolic link", key=flag
                )
            parent = folder.parent
            if not parent.is_dir():
                raise OutputError(f"{flag}: output directory {_short(parent)} does not exist", key=flag)
            _probe(parent, flag, folder)
            self._planned[os.path.abspath(folder)] = folder
        for name in names:
            self.file(folder / name, flag)
        return folder

    # -- staging ---------------------------------------------------------------------------------
    def stage(self, path: str | os.PathLike[str] | None, content: Content) -> None:
        """Write one declared output's bytes to its temporary file (or buffer them for standard output).

        Args:
            path: A path given to :meth:`file` or inside a :meth:`folder` (``None`` or ``-``: standard
                output); a path not declared yet is declared (flag ``output``) first.
            content: Text (written as UTF-8), bytes, or a function that writes into a binary stream
                (e.g. ``lambda f: fig.savefig(f, format="png")``).

        Raises:
            OutputError: The write fails (disk full, ...); the temporary file is removed.
        """
        if path is None or os.fspath(path) == STDOUT:
            if self._stdout_data is None:
                raise OutputError("standard output was not declared as an output")
            self._stdout_data.seek(0)
            self._stdout_data.truncate()
            _write_into(self._stdout_data, content)
            return
        key = os.path.realpath(path)
        if key not in self._outputs:
            self.file(path)
            key = os.path.realpath(path)
        out = self._outputs[key]
        self._make_folder(out.path.parent)
        _unlink(out.tmp)
        out.tmp = None
        try:
            fd, tmp = tempfile.mkstemp(prefix=_PREFIX, suffix=".tmp", dir=out.path.parent)
        except OSError as exc:
            raise OutputError(
                f"cannot write {_short(out.path)}: {exc.strerror or exc}", key=out.flag
            ) from None
        try:
            with os.fdopen(fd, "wb") as stream:
                _write_into(stream, content)
                stream.flush()
                os.fsync(stream.fileno())
        except BaseException as exc:
            _unlink(tmp)
            if isinstance(exc, OSError):
                raise OutputError(
                    f"cannot write {_short(out.path)}: {exc.strerror or exc}", key=out.flag
                ) from None
            raise
        out.tmp = tmp

    def _make_folder(self, folder: Path) -> None:
        planned = self._planned.get(os.path.abspath(folder))
        if planned is None or planned.is_dir():
            return
        try:
            planned.mkdir()
        except OSError as exc:
            raise OutputError(f"cannot create the folder {_short(planned)}: {exc.strerror or exc}") from None
        self._created.append(planned)

    # -- committing ------------------------------------------------------------------------------
    def commit(self) -> list[Path]:
        """Write standard output, then rename every staged file over its target, all or none.

        A signal recorded earlier (even one a library swallowed) is raised again first. The renames
        run with SIGINT and SIGTERM deferred; a signal that lands meanwhile, or a failure, puts every
        old file back and is raised afterwards.

        Returns:
            The files written.

        Raises:
            OutputError: A rename failed, or a target stopped being a regular file since it was declared.
            KeyboardInterrupt, flexpin.base.interrupt.Terminated: A signal arrived before or during it.
        """
        staged = [o for o in self._outputs.values() if o.tmp is not None]
        try:
            interrupt.check()
            if self._stdout_data is not None:
                stream = self._stdout if self._stdout is not None else sys.stdout.buffer
                stream.write(self._stdout_data.getvalue())
                stream.flush()
            signum = self._rename(staged)
        except BaseException:
            self.discard()
            raise
        if signum is not None:
            self.discard()
            interrupt.raise_for(signum)
        self.discard()  # removes the kept old files and any unstaged leftovers
        self._created.clear()
        return [o.path for o in staged]

    def _rename(self, staged: list[_Output]) -> int | None:
        """The renames, signals deferred; returns the signal that landed meanwhile (all undone), else None."""
        with interrupt.deferred():
            try:
                for out in staged:
                    old = _lstat(out.path, out.flag)
                    assert out.tmp is not None
                    _take_mode(out.tmp, old)
                    if old is not None:
                        out.old = _keep_old(out.path)
                for out in staged:
                    assert out.tmp is not None
                    os.replace(out.tmp, out.path)
                    out.tmp, out.replaced = None, True
                _sync_folders({o.path.parent for o in staged})
                signum = interrupt.received()
                if signum is None:
                    interrupt.committed()
                    return None
            except BaseException as exc:
                self._undo(staged)
                if isinstance(exc, OSError):
                    raise OutputError(f"cannot write the outputs: {exc.strerror or exc}") from None
                raise
            self._undo(staged)
            return signum

    def _undo(self, staged: list[_Output]) -> None:
        """Put the old files back (or remove the new ones where there was none)."""
        for out in staged:
            if not out.replaced:
                continue
            with contextlib.suppress(OSError):
                if out.old is not None:
                    os.replace(out.old, out.path)
                    out.old = None
                else:
                    os.unlink(out.path)
            out.replaced = False

    def discard(self) -> None:
        """Remove every temporary and kept file, and the folders this set created when still empty."""
        for out in self._outputs.values():
            _unlink(out.tmp)
            _unlink(out.old)
            out.tmp = out.old = None
        for folder in reversed(self._created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self._created.clear()

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.discard()


def _write_into(stream: IO[bytes], content: Content) -> None:
    if callable(content):
        content(stream)
    else:
        stream.write(content.encode("utf-8") if isinstance(content, str) else content)


def _sync_folders(folders: Iterable[Path]) -> None:
    """Make the renames durable (``fsync`` of each folder; skipped where not supported)."""
    for folder in folders:
        try:
            fd = os.open(folder, os.O_RDONLY)
        except OSError:
            continue
        try:
            os.fsync(fd)
        except OSError:
            pass
        finally:
            os.close(fd)


def check_output_path(
    path: str | os.PathLike[str],
    flag: str = "output",
    inputs: Iterable[str | os.PathLike[str]] = (),
    stdout: bool = False,
) -> Path | None:
    """Check one output path as :meth:`OutputSet.file` does (nothing is written).

    Returns:
        The path, or ``None`` for ``-`` (standard output) when ``stdout`` allows it.

    Raises:
        OutputError: See :meth:`OutputSet.file`.
    """
    return OutputSet(inputs).file(path, flag, stdout)


def atomic_write(path: str | os.PathLike[str], content: Content) -> Path:
    """Write ``content`` to ``path`` atomically (an :class:`OutputSet` of one file).

    A new file gets the usual permissions (``0o666`` minus the umask), a replaced one keeps its own. On
    any exception, including ``KeyboardInterrupt`` and ``SystemExit``, the temporary file is removed and
    an existing ``path`` is left untouched.

    Args:
        path: The destination (absent or a regular file).
        content: Text (written as UTF-8), bytes, or a function that writes into a binary stream
            (e.g. ``lambda f: fig.savefig(f, format="png")``).

    Returns:
        The path written.

    Raises:
        OutputError: The path is refused (see :meth:`OutputSet.file`) or the write fails (disk full, ...).
    """
    with OutputSet() as outputs:
        target = outputs.file(path)
        assert target is not None
        outputs.stage(target, content)
        outputs.commit()
    return target


def write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write text (UTF-8) atomically; see :func:`atomic_write`."""
    return atomic_write(path, text)


def json_text(data: Mapping[str, Any]) -> str:
    """The JSON text flexpin writes: keys in insertion order, full float precision, no NaN, one newline.

    The same data always gives the same text (``json`` writes floats with ``repr``, the shortest
    round-tripping form), so a deterministic producer gives byte-identical files.
    """
    return json.dumps(to_plain(dict(data)), indent=1, allow_nan=False) + "\n"


def write_json(path: str | os.PathLike[str], data: dict[str, Any]) -> Path:
    """Write ``data`` as JSON atomically (:func:`json_text`, :func:`atomic_write`).

    NaN and infinity are refused before anything is written.

    Args:
        path: The output file.
        data: JSON-able data (numpy arrays allowed).

    Returns:
        The path written.
    """
    text = json_text(data)
    return atomic_write(path, text)
