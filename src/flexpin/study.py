"""Study files: parse, override, validate and resolve a TOML study into a frozen :class:`Study`.

Every quantity carries its unit in its key (``docs/study.md`` lists every key, unit and default).
``--set KEY=VALUE`` overrides (``apply_override``) are applied to the parsed tables before validation,
so an override is checked exactly like a value in the file.
"""

from __future__ import annotations

import copy
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from flexpin import _checks as ck
from flexpin._study_tables import (
    AnalysisOptions,
    IKOptions,
    LinkOverride,
    PayloadSpec,
    TrajectorySpec,
    resolve_analysis,
    resolve_ik,
    resolve_links,
    resolve_payload,
    resolve_trajectory,
)
from flexpin.errors import StudyError
from flexpin.sections import Material, Section, make_material, make_section

__all__ = [
    "Study",
    "load_study",
    "parse_study",
    "apply_override",
    "parse_assignment",
    "TrajectorySpec",
    "PayloadSpec",
    "IKOptions",
    "AnalysisOptions",
    "LinkOverride",
    "SEED_STEEL",
]

TABLES = (
    "robot",
    "material",
    "section",
    "links",
    "geometry",
    "joints",
    "trajectory",
    "payload",
    "ik",
    "analysis",
)
SEED_STEEL = {"youngs_modulus_pa": 200e9, "density_kg_m3": 7800.0, "poisson_ratio": 0.35}
DEFAULT_SECTION = {"shape": "square", "area_m2": 500e-6}


@dataclass(frozen=True)
class Study:
    """A validated study. ``raw`` is the resolved study (defaults filled, JSON-serialisable, paths as given).

    Attributes:
        raw: The resolved tables (treat as read-only; :meth:`resolved` returns a copy).
        path: The study file, or ``None`` for a study built from a dict.
        urdf_path: The robot description, resolved against the study file's directory.
        end_frame: Frame whose origin follows the path.
        gravity_m_s2: Gravity in the world frame [m/s^2].
        initial_q_rad: IK initial guess (nq values) or ``None`` (the model's neutral configuration).
        material: Default material of the flexible links.
        section: Default cross-section of the flexible links.
        flexible: Names of the flexible links, or ``None`` (every link with a non-zero beam).
        elements: Default element count per link.
        mass_mode: ``"section"`` or ``"urdf"``.
        link_overrides: Per-link overrides, by link name.
        link_lengths_m: Link name to new beam length [m].
        length_ratio: l_last / l_first of the two flexible links at constant total length, or ``None``.
        joint_stiffness_nm_rad: Joint name to torsional stiffness [N m/rad]; absent joints are rigid.
        trajectory: The task path.
        payload: The payload at the end frame.
        ik: Newton-Raphson options.
        analysis: Options of the elastic analysis (carried for the FE side).
        package_dirs: Folders where ``package://`` mesh paths resolve (``robot.package_dirs``, then the
            ``share`` folder of an ``example-robot-data:NAME`` robot).
    """

    raw: dict[str, Any]
    path: Path | None
    urdf_path: Path
    end_frame: str
    gravity_m_s2: tuple[float, float, float]
    initial_q_rad: tuple[float, ...] | None
    material: Material
    section: Section
    flexible: tuple[str, ...] | None
    elements: int
    mass_mode: str
    link_overrides: Mapping[str, LinkOverride]
    link_lengths_m: Mapping[str, float]
    length_ratio: float | None
    joint_stiffness_nm_rad: Mapping[str, float]
    trajectory: TrajectorySpec
    payload: PayloadSpec
    ik: IKOptions
    analysis: AnalysisOptions
    package_dirs: tuple[Path, ...] = ()

    def resolved(self) -> dict[str, Any]:
        """Return a deep copy of the resolved study tables."""
        return copy.deepcopy(self.raw)

    def __repr__(self) -> str:
        return (
            f"Study(path={str(self.path)!r}, urdf={self.raw['robot']['urdf']!r}, "
            f"trajectory={self.trajectory.kind!r}, payload={self.payload.kind!r}, mass={self.mass_mode!r})"
        )


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; VALUE is read as a TOML value, else kept as a bare string.

    Raises:
        StudyError: No ``=`` or an empty key.
    """
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise StudyError(f"--set expects KEY=VALUE with a dotted KEY, got {text!r}", key=key or None)
    try:
        return key, tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()


def apply_override(tables: dict[str, Any], key: str, value: Any) -> None:
    """Set ``tables[a][b][c] = value`` for ``key = "a.b.c"``, creating tables as needed (in place).

    Raises:
        StudyError: A part of the path is a value, not a table.
    """
    parts = key.split(".")
    node = tables
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            raise StudyError(
                f"cannot set {key!r}: {'.'.join(parts[: i + 1])!r} is a value, not a table", key=key
            )
        node = nxt
    node[parts[-1]] = value


def _default_path() -> Path:
    return Path(str(resources.files("flexpin") / "data" / "seed_circle.toml"))


def load_study(path: str | Path | None = None, overrides: Mapping[str, Any] | None = None) -> Study:
    """Read a TOML study file (``None``: the embedded seed circle study), apply overrides, validate.

    Args:
        path: The study file.
        overrides: Dotted keys to values, as ``--set``.

    Returns:
        The validated study.

    Raises:
        StudyError: Missing or unreadable file, TOML syntax error, invalid key or value.
    """
    file = Path(path) if path is not None else _default_path()
    if file.is_dir():
        raise StudyError(f"study file {str(file)!r} is a directory, not a file")
    if not file.is_file():
        raise StudyError(f"study file {str(file)!r} does not exist")
    try:
        text = file.read_text(encoding="utf-8")
    except OSError as exc:
        raise StudyError(f"study file {str(file)!r} cannot be read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise StudyError(
            f"study file {str(file)!r} is not UTF-8 text: {exc.reason} at byte {exc.start}"
        ) from None
    try:
        tables = _toml(text)
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"study file {str(file)!r} is not valid TOML: {exc}") from None
    try:
        return parse_study(tables, file, overrides)
    except StudyError as exc:
        raise StudyError(f"{exc} ({_place(exc.key, file, overrides)})", key=exc.key) from None


@lru_cache(maxsize=16)
def _toml(text: str) -> dict[str, Any]:
    """The parsed TOML of a study text.

    Kept because a sweep reads its study at every point; never mutated (:func:`parse_study` copies).
    """
    return tomllib.loads(text)


def _place(key: str | None, file: Path, overrides: Mapping[str, Any] | None) -> str:
    """Where a bad key came from: the ``--set`` override that wrote it, or the study file."""
    for k in overrides or {}:
        if key is not None and (key == k or key.startswith(k + ".") or k.startswith(key + ".")):
            return f"from --set {k}"
    return f"in study file {str(file)!r}"


def parse_study(
    tables: Mapping[str, Any], path: Path | None = None, overrides: Mapping[str, Any] | None = None
) -> Study:
    """Validate parsed study tables (after applying ``overrides``) into a :class:`Study`.

    Args:
        tables: The parsed TOML.
        path: The study file; relative paths are resolved against its directory (else the cwd).
        overrides: Dotted keys to values.

    Returns:
        The validated study.
    """
    t = copy.deepcopy(dict(tables))
    for key, value in (overrides or {}).items():
        apply_override(t, key, value)
    ck.check_keys(t, TABLES, "")
    raw: dict[str, Any] = {}
    base = path.parent if path is not None else Path.cwd()

    robot = ck.table(t.get("robot", {}), "robot")
    ck.check_keys(robot, ("urdf", "end_frame", "gravity_m_s2", "initial_q_rad", "package_dirs"), "robot")
    if "urdf" not in robot:
        raise StudyError(
            "robot.urdf is required (path of the URDF, relative to the study file, or "
            "example-robot-data:NAME)",
            key="robot.urdf",
        )
    urdf = ck.string(robot["urdf"], "robot.urdf")
    urdf_path, package_dirs = _urdf_location(urdf, base)
    given_dirs = robot.get("package_dirs", [])
    if not isinstance(given_dirs, list):
        raise StudyError(
            f"robot.package_dirs must be a list of paths, got {given_dirs!r}", "robot.package_dirs"
        )
    extra = [ck.string(d, "robot.package_dirs") for d in given_dirs]
    package_dirs = tuple((base / d).resolve() for d in extra) + package_dirs
    end_frame = ck.string(robot.get("end_frame", "tip"), "robot.end_frame")
    gravity = ck.vector(robot.get("gravity_m_s2", [0.0, 0.0, 0.0]), "robot.gravity_m_s2")
    q0 = ck.vector(robot["initial_q_rad"], "robot.initial_q_rad", None) if "initial_q_rad" in robot else None
    raw["robot"] = {"urdf": urdf, "end_frame": end_frame, "gravity_m_s2": gravity}
    if extra:
        raw["robot"]["package_dirs"] = extra
    if q0 is not None:
        raw["robot"]["initial_q_rad"] = q0

    mat_given = ck.table(t.get("material", {}), "material")
    ck.check_keys(mat_given, (*SEED_STEEL, "shear_modulus_pa"), "material")
    mat_table = {**SEED_STEEL, **mat_given}
    material = make_material(mat_table, "material")
    raw["material"] = {**mat_table, "shear_modulus_pa": material.shear_modulus_pa}

    sec_table = ck.table(t.get("section", {}), "section")
    if not sec_table or set(sec_table) == {"shape"} and sec_table["shape"] == "square":
        sec_table = {**DEFAULT_SECTION, **sec_table}
    section = make_section(sec_table, "section")
    raw["section"] = sec_table

    links, raw["links"] = resolve_links(ck.table(t.get("links", {}), "links"), mat_table, mat_given)

    geometry = ck.table(t.get("geometry", {}), "geometry")
    ck.check_keys(geometry, ("link_lengths_m", "length_ratio"), "geometry")
    if "link_lengths_m" in geometry and "length_ratio" in geometry:
        raise StudyError(
            "geometry: give link_lengths_m or length_ratio, not both", key="geometry.length_ratio"
        )
    lengths = {
        ck.string(k, "geometry.link_lengths_m"): ck.number(v, f"geometry.link_lengths_m.{k}")
        for k, v in ck.table(geometry.get("link_lengths_m", {}), "geometry.link_lengths_m").items()
    }
    ratio = (
        ck.number(geometry["length_ratio"], "geometry.length_ratio") if "length_ratio" in geometry else None
    )
    raw["geometry"] = {"link_lengths_m": lengths} if ratio is None else {"length_ratio": ratio}

    joints = ck.table(t.get("joints", {}), "joints")
    ck.check_keys(joints, ("stiffness_nm_rad",), "joints")
    stiff = {
        k: ck.number(v, f"joints.stiffness_nm_rad.{k}")
        for k, v in ck.table(joints.get("stiffness_nm_rad", {}), "joints.stiffness_nm_rad").items()
    }
    raw["joints"] = {"stiffness_nm_rad": stiff}

    if "trajectory" not in t:
        raise StudyError(
            "the study needs a [trajectory] table (kind = circle | line | waypoints)", key="trajectory"
        )
    trajectory, raw["trajectory"] = resolve_trajectory(ck.table(t["trajectory"], "trajectory"), base)
    if trajectory.kind == "seed_inp" and "payload" in t:
        raise StudyError(
            "payload: with trajectory.kind = 'seed_inp' the payload comes from the file; remove [payload]",
            key="payload",
        )
    default_payload = {"kind": "none"} if trajectory.kind == "seed_inp" else {}
    payload, raw["payload"] = resolve_payload(ck.table(t.get("payload", default_payload), "payload"))
    ik, raw["ik"] = resolve_ik(ck.table(t.get("ik", {}), "ik"))
    analysis, raw["analysis"] = resolve_analysis(ck.table(t.get("analysis", {}), "analysis"))
    _check_finite(raw, "")
    return Study(
        raw=raw,
        path=path,
        urdf_path=urdf_path,
        end_frame=end_frame,
        gravity_m_s2=(gravity[0], gravity[1], gravity[2]),
        initial_q_rad=tuple(q0) if q0 is not None else None,
        material=material,
        section=section,
        flexible=links["flexible"],
        elements=links["elements"],
        mass_mode=links["mass"],
        link_overrides=links["per_link"],
        link_lengths_m=lengths,
        length_ratio=ratio,
        joint_stiffness_nm_rad=stiff,
        trajectory=trajectory,
        payload=payload,
        ik=ik,
        analysis=analysis,
        package_dirs=package_dirs,
    )


def _urdf_location(urdf: str, base: Path) -> tuple[Path, tuple[Path, ...]]:
    """URDF file and the ``package_dirs`` it needs: a path (relative to ``base``) or a registry name."""
    from flexpin import robots_registry as reg
    from flexpin.errors import RobotError

    if reg.is_registry_name(urdf):
        try:
            path, share = reg.resolve_urdf(urdf)
        except RobotError as exc:
            raise StudyError(str(exc), key="robot.urdf") from None
        return path, (share,)
    path = (base / urdf).resolve()
    if not path.is_file():
        raise StudyError(f"robot.urdf: file {str(path)!r} does not exist", key="robot.urdf")
    return path, ()


def _check_finite(node: Any, where: str) -> None:
    """Refuse NaN or infinite numbers anywhere in the resolved study."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, f"{where}.{k}" if where else k)
    elif isinstance(node, list):
        for v in node:
            _check_finite(v, where)
    elif isinstance(node, float) and not math.isfinite(node):
        raise StudyError(f"{where} must be finite, got {node!r}", key=where)
