"""Mesh decimation for the animation page: a heavy visual mesh is cut to a face budget.

A robot's visual meshes can hold hundreds of thousands of triangles (a UR10's seven files: 9 MB), and
every byte lands in the self-contained page. A ghost drawn translucent needs far less, so a mesh above
:data:`FACE_BUDGET` triangles is simplified by vertex clustering (Rossignac and Borrel): the vertices
are snapped to a uniform grid of cell size ``h``, each cell's vertices merge into their mean, and
triangles that collapse are dropped; ``h`` grows until the mesh fits the budget. The result is a binary
STL (its face normals give meshcat its shading). Parsing the mesh needs ``trimesh`` (with ``pycollada``
for ``.dae``); without it, or for a mesh it cannot read, the mesh is kept as it is.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["FACE_BUDGET", "MIN_BYTES", "cluster_vertices", "decimated_stl", "stl_bytes"]

FACE_BUDGET = 3000
"""Most triangles a visual mesh keeps in the animation page."""

MIN_BYTES = 200_000
"""Mesh files below this size [bytes] are embedded as they are (parsing them would cost more)."""


def cluster_vertices(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], cell_m: float
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Merge the vertices that share a grid cell of side ``cell_m``; drop the triangles that collapse.

    Args:
        vertices: (n, 3) vertex positions [m].
        faces: (m, 3) vertex indices of the triangles.
        cell_m: Grid cell side [m], > 0.

    Returns:
        (vertices (n', 3), faces (m', 3)) with ``m' <= m``; each kept triangle appears once.
    """
    v = np.asarray(vertices, dtype=float)
    cells = np.floor((v - v.min(axis=0)) / cell_m).astype(np.int64)
    _, cluster, counts = np.unique(cells, axis=0, return_inverse=True, return_counts=True)
    cluster = cluster.reshape(-1)
    merged = np.zeros((counts.size, 3))
    np.add.at(merged, cluster, v)
    merged /= counts[:, None]
    f = cluster[np.asarray(faces, dtype=np.int64)]
    keep = (f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])
    f = f[keep]
    _, first = np.unique(np.sort(f, axis=1), axis=0, return_index=True)
    return merged, f[np.sort(first)]


def stl_bytes(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> bytes:
    """A binary STL of the triangles (80-byte header, count, then normal and corners per face)."""
    tri = np.asarray(vertices, dtype=float)[np.asarray(faces, dtype=np.int64)]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    size = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, size, out=np.zeros_like(normal), where=size > 0)
    record = np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")])
    rows = np.zeros(len(tri), dtype=record)
    rows["n"], rows["v"] = normal, tri
    header = b"flexpin decimated mesh".ljust(80, b" ")
    return header + np.uint32(len(tri)).tobytes() + rows.tobytes()


def _load(contents: str | bytes, file_type: str) -> Any:
    import trimesh  # optional: absent means no decimation

    data = contents.encode("utf-8") if isinstance(contents, str) else contents
    return trimesh.load(io.BytesIO(data), file_type=file_type, force="mesh", process=False)


def decimated_stl(contents: str | bytes, file_type: str, budget: int = FACE_BUDGET) -> bytes | None:
    """The mesh cut to at most ``budget`` triangles as a binary STL, or ``None`` to keep it as it is.

    Args:
        contents: The mesh file's contents (``.dae``/``.obj`` text, ``.stl`` bytes), references
            already removed (:func:`flexpin.viz.assets.embed_mesh`).
        file_type: ``"dae"``, ``"obj"`` or ``"stl"``.
        budget: Most triangles kept.

    Returns:
        The STL bytes; ``None`` when the file is small, fits the budget, or cannot be parsed here.
    """
    if len(contents) < MIN_BYTES:
        return None
    try:
        mesh = _load(contents, file_type)
        vertices = np.asarray(mesh.vertices, dtype=float)
        faces = np.asarray(mesh.faces, dtype=np.int64)
    except Exception:  # trimesh missing, or a mesh it cannot read: meshcat gets the original
        return None
    if faces.ndim != 2 or len(faces) <= budget or not np.all(np.isfinite(vertices)):
        return None
    span = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    if span <= 0.0:
        return None
    cell = span / np.sqrt(budget)
    for _ in range(12):
        v, f = cluster_vertices(vertices, faces, cell)
        if len(f) <= budget:
            return stl_bytes(v, f)
        cell *= max(1.2, float(np.sqrt(len(f) / budget)))
    return None
