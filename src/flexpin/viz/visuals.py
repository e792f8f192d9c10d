"""URDF visuals for :mod:`flexpin.viz`: a Pinocchio visual model that survives missing meshes, and shapes.

A visual's world pose at configuration q is ``oMg = oMi[parentJoint] * placement`` (Pinocchio's
``updateGeometryPlacements``); the meshcat object under it carries the shape's intrinsic transform
(mesh scale, or the turn from Pinocchio's z-axis cylinders to meshcat's y-axis ones).
"""

from __future__ import annotations

import io
import os
import warnings
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.errors import RobotError, UsageError, short_text
from flexpin.viz.assets import embed_mesh
from flexpin.viz.decimate import decimated_stl
from flexpin.viz.safety import resolve_mesh_path

__all__ = [
    "MissingMeshWarning",
    "DroppedReferenceWarning",
    "load_visual_model",
    "visual_shape",
    "MISSING_MESH_BOX_M",
]

MISSING_MESH_BOX_M = 0.05
"""Side [m] of the box drawn in place of a mesh file that cannot be found (times the mesh scale)."""

_MESH_SUFFIXES = (".dae", ".stl", ".obj")


class MissingMeshWarning(UserWarning):
    """A visual's mesh file cannot be found or read by meshcat; a box is drawn instead."""


class DroppedReferenceWarning(UserWarning):
    """A mesh named files or URLs outside the page (a texture URL, an OBJ ``mtllib``); they were removed.

    The offline page fetches nothing, so such references are dropped (a texture inside the package is
    embedded instead); the warning lists them, one warning per mesh (:mod:`flexpin.viz.assets`).
    """


def resolve_mesh(
    filename: str, base_dir: Path, package_dirs: Sequence[str | os.PathLike[str]], where: str = "mesh"
) -> Path | None:
    """Find a URDF mesh file: ``package://pkg/rest`` in ``package_dirs``, ``file://``, or relative paths.

    Args:
        filename: The URDF ``<mesh filename=...>``.
        base_dir: Directory of the URDF file (relative names are relative to it).
        package_dirs: Directories that hold ROS packages (``DIR/pkg/rest``), also tried as ``DIR/rest``.
        where: What refers to the mesh (for messages).

    Returns:
        The existing file, or ``None``.

    Raises:
        RobotError: The name resolves outside the URDF's folder tree or the named package
            (path traversal; see :mod:`flexpin.viz.safety`).
    """
    return resolve_mesh_path(filename, base_dir, package_dirs, where)


def load_visual_model(
    model: Any,
    urdf: str | os.PathLike[str],
    package_dirs: Sequence[str | os.PathLike[str]] = (),
    base_dir: str | os.PathLike[str] | None = None,
) -> Any:
    """Build the Pinocchio visual ``GeometryModel`` of a URDF, replacing missing meshes by boxes.

    Pinocchio refuses a URDF whose mesh file is absent; here each mesh is resolved first, a missing one
    gives a :class:`MissingMeshWarning` and becomes a box of side :data:`MISSING_MESH_BOX_M` (times its
    scale) in an in-memory copy of the XML. The user's file is not modified.

    Args:
        model: The ``pin.Model`` built from the same URDF.
        urdf: Path of the URDF file, or its XML text.
        package_dirs: Directories searched for ``package://`` meshes.
        base_dir: Folder that relative mesh paths of XML text are relative to (default: the cwd).

    Returns:
        A ``pin.GeometryModel`` of the visuals.

    Raises:
        RobotError: The URDF cannot be read or does not match the model.
    """
    import pinocchio as pin

    if not hasattr(model, "njoints") or not hasattr(model, "nq"):
        raise UsageError(f"load_visual_model: model must be a pin.Model, got {type(model).__name__}")
    if not isinstance(urdf, str | os.PathLike):
        raise UsageError(f"load_visual_model: urdf must be a path or XML text, got {type(urdf).__name__}")
    if isinstance(package_dirs, str | os.PathLike) or not all(
        isinstance(d, str | os.PathLike) for d in package_dirs
    ):
        raise UsageError("load_visual_model: package_dirs must be a sequence of folders (a list of paths)")
    if base_dir is not None and not isinstance(base_dir, str | os.PathLike):
        raise UsageError(f"load_visual_model: base_dir must be a path, got {type(base_dir).__name__}")
    text = str(urdf)
    if text.lstrip().startswith("<"):
        xml, base_dir = text, Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(text)
        try:
            xml = path.read_text(encoding="utf-8")
        except (OSError, ValueError) as exc:  # ValueError: not UTF-8 text
            raise RobotError(f"cannot read URDF {path}: {exc}") from None
        base_dir = path.resolve().parent
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise RobotError(f"malformed URDF XML: {exc}") from exc
    for link in root.iter("link"):
        for geometry in link.iterfind("visual/geometry"):
            mesh = geometry.find("mesh")
            if mesh is None:
                continue
            filename = mesh.get("filename", "")
            found = resolve_mesh(filename, base_dir, package_dirs, f"mesh of link {link.get('name')!r}")
            if found is not None and found.suffix.lower() in _MESH_SUFFIXES:
                mesh.set("filename", str(found))
                continue
            why = (
                "not found" if found is None else f"format {found.suffix!r} not drawable (use .dae/.stl/.obj)"
            )
            scale = _mesh_scale(mesh.get("scale", "1 1 1"), link.get("name"))
            side = MISSING_MESH_BOX_M * np.abs(scale)
            warnings.warn(
                f"mesh {filename!r} of link {link.get('name')!r} {why} (searched {base_dir} and "
                f"package dirs {[str(d) for d in package_dirs]}); drawing a {MISSING_MESH_BOX_M} m box",
                MissingMeshWarning,
                stacklevel=2,
            )
            geometry.remove(mesh)
            ET.SubElement(geometry, "box", size=" ".join(f"{s:g}" for s in side))
    try:
        patched = ET.tostring(root, encoding="unicode")
    except RecursionError:
        raise RobotError("URDF XML nested too deeply") from None
    try:
        return pin.buildGeomFromUrdfString(
            model, patched, pin.GeometryType.VISUAL, package_dirs=[str(d) for d in package_dirs]
        )
    except (ValueError, RuntimeError) as exc:
        raise RobotError(f"cannot build the visual model of the URDF: {exc}") from exc


def _mesh_scale(text: str, link: str | None) -> NDArray[np.float64]:
    """The ``scale`` attribute of a URDF mesh: three finite numbers (one is taken for all three)."""
    try:
        scale = np.array([float(x) for x in text.split()])
    except ValueError:
        scale = np.array([])
    if scale.size == 1:
        scale = np.repeat(scale, 3)
    if scale.size != 3 or not np.all(np.isfinite(scale)):
        raise RobotError(f"mesh of link {link!r}: scale {short_text(text)} must be three finite numbers")
    return scale


def visual_shape(geometry_object: Any, asset_dirs: Sequence[Path] = ()) -> tuple[Any, NDArray[np.float64]]:
    """Meshcat geometry and intrinsic (4, 4) transform of one Pinocchio ``GeometryObject``.

    Boxes, cylinders (and capsules, drawn as cylinders) and spheres map to meshcat primitives; meshes
    ``.dae/.stl/.obj`` are embedded from their file with ``meshScale`` (a heavy one cut to a face budget,
    :mod:`flexpin.viz.decimate`), without the references that
    would make the page fetch anything (:func:`flexpin.viz.assets.embed_mesh`; a
    :class:`DroppedReferenceWarning` lists what was removed); anything else, or a mesh file that is gone
    or cannot be parsed, warns and becomes a box.

    Args:
        geometry_object: A ``pin.GeometryObject``.
        asset_dirs: Folders (besides the mesh's own) that a mesh's textures may lie in.

    Returns:
        (meshcat geometry, intrinsic transform from the shape to the geometry frame).
    """
    import meshcat.geometry as mg

    shape = geometry_object.geometry
    kind = type(shape).__name__
    intrinsic = np.eye(4)
    mesh_path = str(getattr(geometry_object, "meshPath", "") or "")
    scale = np.asarray(getattr(geometry_object, "meshScale", np.ones(3)), float).reshape(3)
    if mesh_path.lower().endswith(_MESH_SUFFIXES):
        why = "is missing"
        if os.path.isfile(mesh_path):
            try:
                mesh = embed_mesh(Path(mesh_path), asset_dirs)
            except RobotError as exc:
                why = str(exc)
            else:
                if mesh.dropped:
                    _warn_dropped(mesh_path, geometry_object.name, mesh.dropped, mesh.embedded)
                intrinsic[:3, :3] = np.diag(scale)
                light = decimated_stl(mesh.contents, mesh.format)
                if light is not None:  # a heavy mesh: cut to the face budget
                    return mg.StlMeshGeometry.from_stream(io.BytesIO(light)), intrinsic
                if isinstance(mesh.contents, bytes):  # STL
                    return mg.StlMeshGeometry.from_stream(io.BytesIO(mesh.contents)), intrinsic
                return mg.MeshGeometry(mesh.contents, mesh.format), intrinsic
        warnings.warn(
            f"mesh file {mesh_path!r} of visual {geometry_object.name!r} {why}; drawing a box",
            MissingMeshWarning,
            stacklevel=2,
        )
        return mg.Box(list(MISSING_MESH_BOX_M * np.abs(scale))), intrinsic
    if kind == "Box":
        return mg.Box(list(2.0 * np.asarray(shape.halfSide, float))), intrinsic
    if kind in ("Cylinder", "Capsule"):
        intrinsic[:3, :3] = [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]  # y (meshcat) -> z
        return mg.Cylinder(2.0 * float(shape.halfLength), float(shape.radius)), intrinsic
    if kind == "Sphere":
        return mg.Sphere(float(shape.radius)), intrinsic
    warnings.warn(
        f"visual {geometry_object.name!r} has shape {kind} that flexpin does not draw; drawing a box",
        MissingMeshWarning,
        stacklevel=2,
    )
    return mg.Box([MISSING_MESH_BOX_M] * 3), intrinsic


def _warn_dropped(mesh_path: str, visual: str, dropped: Sequence[str], embedded: Sequence[str]) -> None:
    """One :class:`DroppedReferenceWarning` for a mesh: what was removed, what was embedded."""
    shown = ", ".join(dropped[:5]) + (f" and {len(dropped) - 5} more" if len(dropped) > 5 else "")
    kept = f"; embedded {len(embedded)} texture(s) of the package as data" if embedded else ""
    warnings.warn(
        f"mesh {Path(mesh_path).name!r} of visual {visual!r}: the offline page fetches nothing, so "
        f"{len(dropped)} external reference(s) were removed: {shown}{kept}",
        DroppedReferenceWarning,
        stacklevel=3,
    )
