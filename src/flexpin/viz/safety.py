"""Inputs from others are data: file names read from a robot description stay inside their tree.

A URDF's mesh reference is resolved only inside the URDF's own folder tree (relative names, ``file://``
and absolute names) or inside the named package's folder (``package://pkg/rest`` under a package
directory ``DIR``: inside ``DIR/pkg``, or inside ``DIR`` for the ``DIR/rest`` fallback). A name whose
resolved path (``..`` removed, symbolic links followed) leaves that tree is refused with a
:class:`~flexpin.errors.RobotError`, whether or not the file exists: reading it would let a downloaded
robot description pull arbitrary files of the machine into an animation page.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

from flexpin.errors import RobotError, short_text

__all__ = ["is_inside", "contained", "resolve_mesh_path"]


def is_inside(path: Path, root: Path) -> bool:
    """Whether ``path`` (resolved) lies in the tree of ``root`` (resolved)."""
    p, r = path.resolve(), root.resolve()
    return p == r or r in p.parents


def contained(name: str, root: Path, where: str) -> Path:
    """``root / name`` resolved, refused when it leaves ``root``'s tree.

    Args:
        name: A relative (or absolute) file name read from a description.
        root: The folder that the name must stay in.
        where: What refers to the name (for the message), e.g. ``"mesh of link 'link3'"``.

    Returns:
        The resolved path (it may not exist).

    Raises:
        RobotError: The name resolves outside ``root``.
    """
    try:
        candidate = (root / name).resolve()
    except (OSError, ValueError) as exc:  # a NUL byte, a loop of links
        raise RobotError(f"{where}: {short_text(name)} is not a usable file name ({exc})") from None
    if not is_inside(candidate, root):
        raise RobotError(
            f"{where}: {name!r} resolves to {str(candidate)!r}, outside {str(root.resolve())!r}; "
            "mesh paths must stay inside the URDF's folder tree or the named package (path traversal refused)"
        )
    return candidate


def resolve_mesh_path(
    filename: str, base_dir: Path, package_dirs: Sequence[str | os.PathLike[str]], where: str = "mesh"
) -> Path | None:
    """Find a mesh file, refusing any name that escapes its allowed tree.

    Args:
        filename: The URDF ``<mesh filename=...>``: ``package://pkg/rest``, ``file://...`` or a path.
        base_dir: Folder of the URDF (the tree that relative, ``file://`` and absolute names must stay in).
        package_dirs: Folders holding packages (``DIR/pkg/rest``, also ``DIR/rest``).
        where: What refers to the mesh, for the message.

    Returns:
        The existing file inside its tree, or ``None`` when it does not exist there.

    Raises:
        RobotError: The name resolves outside the URDF's tree or the package's folder.
    """
    if filename.startswith("package://"):
        package, _, inner = filename[len("package://") :].partition("/")
        if not package or package in (".", "..") or "/" in package or "\\" in package:
            raise RobotError(f"{where}: {filename!r} does not name a package")
        for d in package_dirs:
            for root, rest in ((Path(d) / package, inner), (Path(d), inner)):
                candidate = contained(rest, root, where)
                if _is_file(candidate):
                    return candidate
        return None
    name = filename[len("file://") :] if filename.startswith("file://") else filename
    candidate = contained(name, base_dir, where)  # an absolute name replaces root: checked the same way
    return candidate if _is_file(candidate) else None


def _is_file(path: Path) -> bool:
    """Whether ``path`` is a file; a name the system refuses (too long, a NUL byte) is not one."""
    try:
        return path.is_file()
    except (OSError, ValueError):
        return False
