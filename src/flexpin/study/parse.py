"""Study files: parse, override, validate and resolve a TOML study into a frozen :class:`Study`.

Every quantity carries its unit in its key (``docs/study.md`` lists every key, unit and default).
``--set KEY=VALUE`` overrides (:func:`apply_override`) are applied to the parsed tables before
validation, so an override is checked exactly like a value in the file. Every file the study names is
read once, here; :func:`with_overrides` re-validates a study with more overrides from its snapshot
(a sweep's points), never from the disk.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from importlib import resources
from pathlib import Path
from typing import Any

from flexpin.errors import RobotError, StudyError, UsageError, short_text
from flexpin.study import checks as ck
from flexpin.study import ranges as rg
from flexpin.study import registry
from flexpin.study.files import MAX_FILE_BYTES, read_file
from flexpin.study.sections import make_material, make_section
from flexpin.study.spec import RobotSpec, Study
from flexpin.study.tables import (
    Reader,
    resolve_analysis,
    resolve_ik,
    resolve_links,
    resolve_payload,
    resolve_trajectory,
)

__all__ = [
    "load_study",
    "parse_study",
    "with_overrides",
    "apply_override",
    "parse_assignment",
    "default_study_path",
    "TABLES",
    "SEED_STEEL",
    "MAX_FILE_BYTES",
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
ROBOT_KEYS = ("urdf", "end_frame", "gravity_m_s2", "initial_q_rad", "package_dirs", "check_limits")
SEED_STEEL = {"youngs_modulus_pa": 200e9, "density_kg_m3": 7800.0, "poisson_ratio": 0.35}
DEFAULT_SECTION = {"shape": "square", "area_m2": 500e-6}


def parse_assignment(text: str) -> tuple[str, Any]:
    """Split ``KEY=VALUE``; VALUE is read as a TOML value, else kept as a bare string.

    Raises:
        StudyError: No ``=`` or an empty key; a value TOML refuses to read (an integer of more than
            4300 digits, arrays nested hundreds deep).
        UsageError: ``text`` is not a string.
    """
    if not isinstance(text, str):
        raise UsageError(f"parse_assignment: expected a 'KEY=VALUE' string, got {short_text(text)}")
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key or any(not part for part in key.split(".")):
        raise StudyError(
            f"--set expects KEY=VALUE with a dotted KEY, got {short_text(text)}", key=key or None
        )
    if len(key) > rg.MAX_STRING:
        raise StudyError(f"--set: the key is {len(key)} characters long; at most {rg.MAX_STRING}")
    where = f"--set {short_text(key)[1:-1]}"
    try:
        return key, tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        return key, value.strip()
    except RecursionError:
        raise StudyError(f"{where}: the value nests its arrays or tables too deeply", key=key) from None
    except ValueError as exc:  # e.g. an integer beyond Python's 4300-digit conversion limit
        raise StudyError(f"{where}: the value cannot be read: {short_text(str(exc), 120)}", key=key) from None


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


def default_study_path() -> Path:
    """The embedded seed circle study (the default of ``flexpin run``)."""
    return Path(str(resources.files("flexpin") / "data" / "seed_circle.toml"))


def _path_argument(path: Any, what: str) -> Path:
    """A path argument of the Python API as a :class:`Path` (a ``UsageError`` for anything else)."""
    if isinstance(path, bytes) or not isinstance(path, str | os.PathLike):
        raise UsageError(f"{what} must be a str or os.PathLike path, got {type(path).__name__}")
    text = os.fspath(path)
    if not isinstance(text, str):
        raise UsageError(f"{what} must be a text path, got bytes")
    if "\0" in text or not text:
        raise UsageError(f"{what} must be a non-empty path without NUL characters, got {short_text(text)}")
    return Path(text)


def _overrides_argument(overrides: Any) -> dict[str, Any]:
    """The ``overrides`` of the Python API as a dict of dotted string keys."""
    if overrides is None:
        return {}
    if not isinstance(overrides, Mapping):
        raise UsageError(
            f"overrides must be a mapping of dotted keys to values, got {type(overrides).__name__}"
        )
    for k in overrides:
        if not isinstance(k, str) or not k or any(not part for part in k.split(".")):
            raise UsageError(
                f"overrides: a key must be a dotted string such as 'section.area_m2', got {short_text(k)}"
            )
    return dict(overrides)


def load_study(
    path: str | os.PathLike[str] | None = None, overrides: Mapping[str, Any] | None = None
) -> Study:
    """Read a TOML study file (``None``: the embedded seed circle study), apply overrides, validate.

    Args:
        path: The study file.
        overrides: Dotted keys to values, as ``--set``.

    Returns:
        The validated study, with the bytes of every file it read.

    Raises:
        StudyError: Missing or unreadable file, TOML syntax error, invalid key or value.
        UsageError: ``path`` or ``overrides`` of the wrong type.
    """
    given = _path_argument(path, "load_study: path") if path is not None else default_study_path()
    extra = _overrides_argument(overrides)
    try:
        file = given.resolve()
    except (OSError, RuntimeError) as exc:  # a symlink loop, a name too long
        raise StudyError(f"study file {short_text(str(given), 300)} cannot be read: {exc}") from None
    data = read_file(file, "study file")
    name = short_text(str(file), 300)
    try:
        tables = tomllib.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise StudyError(f"study file {name} is not UTF-8 text: {exc.reason} at byte {exc.start}") from None
    except tomllib.TOMLDecodeError as exc:
        raise StudyError(f"study file {name} is not valid TOML: {exc}") from None
    except RecursionError:
        raise StudyError(f"study file {name} nests its tables or arrays too deeply") from None
    except ValueError as exc:  # an integer beyond Python's 4300-digit limit
        raise StudyError(
            f"study file {name} holds a value that cannot be read: {short_text(str(exc), 120)}"
        ) from None
    return _validated(tables, file, extra, {str(file): data})


def with_overrides(study: Study, overrides: Mapping[str, Any]) -> Study:
    """The study with more overrides, validated again from its own tables and file bytes (no disk).

    Raises:
        StudyError: An invalid key or value.
        UsageError: ``study`` is not a :class:`Study` or ``overrides`` not a mapping of dotted keys.
    """
    if not isinstance(study, Study):
        raise UsageError(
            f"with_overrides: study must be a flexpin Study (load_study), got {type(study).__name__}"
        )
    extra = _overrides_argument(overrides)
    return _validated(dict(study.tables), study.path, {**study.overrides, **extra}, dict(study.files))


def parse_study(
    tables: Mapping[str, Any],
    path: Path | None = None,
    overrides: Mapping[str, Any] | None = None,
    files: Mapping[str, bytes] | None = None,
) -> Study:
    """Validate parsed study tables (after applying ``overrides``) into a :class:`Study`.

    Args:
        tables: The parsed TOML.
        path: The study file; relative paths are resolved against its directory (else the cwd).
        overrides: Dotted keys to values.
        files: Bytes of files already read, by resolved path (a snapshot); others are read from disk.

    Returns:
        The validated study.

    Raises:
        StudyError: An invalid key or value; the message says whether the file or an override gave it.
        UsageError: An argument of the wrong type.
    """
    if not isinstance(tables, Mapping):
        raise UsageError(f"parse_study: tables must be a mapping (parsed TOML), got {type(tables).__name__}")
    file = _path_argument(path, "parse_study: path") if path is not None else None
    if files is not None and not (
        isinstance(files, Mapping)
        and all(isinstance(k, str) and isinstance(v, bytes) for k, v in files.items())
    ):
        raise UsageError("parse_study: files must map resolved paths (str) to their bytes")
    try:
        copied = copy_tables(tables)
    except RecursionError:
        raise StudyError("the study tables nest too deeply") from None
    return _validated(copied, file, _overrides_argument(overrides), dict(files or {}))


def _validated(
    tables: dict[str, Any], path: Path | None, overrides: dict[str, Any], files: dict[str, bytes]
) -> Study:
    """:func:`parse_study` of tables that are the study's own (kept, never changed)."""
    try:
        return _parse(tables, path, overrides, files)
    except RecursionError:
        raise StudyError(
            f"the study nests its tables or arrays too deeply ({_place(None, path, {})})"
        ) from None
    except StudyError as exc:
        place = _place(exc.key, path, overrides)
        raise StudyError(f"{exc} ({place})", key=exc.key) from None


def copy_tables(node: Any) -> Any:
    """A deep copy of parsed TOML (tables, arrays and immutable values): ``copy.deepcopy``, quicker."""
    if isinstance(node, Mapping):
        return {k: copy_tables(v) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [copy_tables(v) for v in node]
    return node


def _place(key: str | None, file: Path | None, overrides: Mapping[str, Any] | None) -> str:
    """Where a bad key came from: the ``--set`` override that wrote it, or the study file."""
    for k in overrides or {}:
        if key is not None and (key == k or key.startswith(k + ".") or k.startswith(key + ".")):
            return f"from --set {k}"
    return f"in study file {short_text(str(file), 300)}" if file is not None else "in the study tables"


def _parse(
    tables: dict[str, Any], path: Path | None, overrides: dict[str, Any], files: dict[str, bytes]
) -> Study:
    t = copy_tables(tables)
    for key, value in overrides.items():
        apply_override(t, key, value)
    ck.check_keys(t, TABLES, "")
    base = path.parent if path is not None else Path.cwd()

    def read(file: Path, key: str) -> bytes:
        name = str(_resolved(file, key))
        if name not in files:
            files[name] = read_file(file, f"{key}: file", key)
        return files[name]

    raw: dict[str, Any] = {}
    material, section, raw["material"], raw["section"] = _materials(t)
    links, raw["links"] = resolve_links(ck.table(t.get("links", {}), "links"), raw["material"], _given(t))
    geometry, raw["geometry"] = _geometry(ck.table(t.get("geometry", {}), "geometry"))
    robot, raw["robot"] = _robot(ck.table(t.get("robot", {}), "robot"), base, read, links, geometry)
    stiffness, raw["joints"] = _joints(ck.table(t.get("joints", {}), "joints"))
    if "trajectory" not in t:
        raise StudyError(
            "the study needs a [trajectory] table (kind = circle | line | waypoints | seed_inp)",
            key="trajectory",
        )
    trajectory, raw["trajectory"] = resolve_trajectory(ck.table(t["trajectory"], "trajectory"), base, read)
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
        raw={k: raw[k] for k in TABLES},
        path=path,
        robot=robot,
        material=material,
        section=section,
        elements=links["elements"],
        link_overrides=links["per_link"],
        joint_stiffness_nm_rad=stiffness,
        trajectory=trajectory,
        payload=payload,
        ik=ik,
        analysis=analysis,
        tables=tables,
        overrides=dict(overrides),
        files=files,
    )


def _given(t: Mapping[str, Any]) -> dict[str, Any]:
    return ck.table(t.get("material", {}), "material")


def _materials(t: Mapping[str, Any]) -> tuple[Any, Any, dict[str, Any], dict[str, Any]]:
    """[material] and [section]: the default material and section, and their resolved tables."""
    given = _given(t)
    ck.check_keys(given, (*SEED_STEEL, "shear_modulus_pa", "yield_strength_pa"), "material")
    table = {**SEED_STEEL, **given}
    material = make_material(table, "material")
    section_table = ck.table(t.get("section", {}), "section")
    if not section_table or set(section_table) == {"shape"} and section_table["shape"] == "square":
        section_table = {**DEFAULT_SECTION, **section_table}
    section = make_section(section_table, "section")
    return material, section, {**table, "shear_modulus_pa": material.shear_modulus_pa}, section_table


def _geometry(g: dict[str, Any]) -> tuple[tuple[dict[str, float], float | None], dict[str, Any]]:
    """[geometry]: new link lengths, or the length ratio of the two flexible links."""
    ck.check_keys(g, ("link_lengths_m", "length_ratio"), "geometry")
    if "link_lengths_m" in g and "length_ratio" in g:
        raise StudyError(
            "geometry: give link_lengths_m or length_ratio, not both", key="geometry.length_ratio"
        )
    lengths = {
        ck.string(k, "geometry.link_lengths_m"): ck.bounded(
            v, f"geometry.link_lengths_m.{k}", rg.LINK_LENGTH_M
        )
        for k, v in ck.table(g.get("link_lengths_m", {}), "geometry.link_lengths_m").items()
    }
    ratio = (
        ck.bounded(g["length_ratio"], "geometry.length_ratio", rg.LENGTH_RATIO)
        if "length_ratio" in g
        else None
    )
    return (lengths, ratio), ({"link_lengths_m": lengths} if ratio is None else {"length_ratio": ratio})


def _joints(j: dict[str, Any]) -> tuple[Mapping[str, float], dict[str, Any]]:
    """[joints]: the torsional stiffness of compliant joints."""
    ck.check_keys(j, ("stiffness_nm_rad",), "joints")
    stiff = {
        ck.string(k, "joints.stiffness_nm_rad"): ck.bounded(
            v, f"joints.stiffness_nm_rad.{k}", rg.JOINT_STIFFNESS
        )
        for k, v in ck.table(j.get("stiffness_nm_rad", {}), "joints.stiffness_nm_rad").items()
    }
    return stiff, {"stiffness_nm_rad": stiff}


def _robot(
    r: dict[str, Any],
    base: Path,
    read: Reader,
    links: dict[str, Any],
    geometry: tuple[dict[str, float], float | None],
) -> tuple[RobotSpec, dict[str, Any]]:
    """[robot] (with what the robot stage needs of [links] and [geometry]): the robot spec."""
    ck.check_keys(r, ROBOT_KEYS, "robot")
    if "urdf" not in r:
        raise StudyError(
            "robot.urdf is required (path of the URDF, relative to the study file, "
            "or example-robot-data:NAME)",
            key="robot.urdf",
        )
    urdf = ck.path_string(r["urdf"], "robot.urdf")
    urdf_path, package_dirs = _urdf_location(urdf, base)
    given_dirs = ck.sequence(r.get("package_dirs", []), "robot.package_dirs", "a list of paths")
    extra = [ck.path_string(d, "robot.package_dirs") for d in given_dirs]
    end_frame = ck.string(r.get("end_frame", "tip"), "robot.end_frame")
    gravity = ck.vector(r.get("gravity_m_s2", [0.0, 0.0, 0.0]), "robot.gravity_m_s2", rng=rg.GRAVITY_M_S2)
    q0 = (
        ck.vector(r["initial_q_rad"], "robot.initial_q_rad", None, rng=rg.JOINT_Q)
        if "initial_q_rad" in r
        else None
    )
    check_limits = ck.boolean(r.get("check_limits", True), "robot.check_limits")
    raw: dict[str, Any] = {"urdf": urdf, "end_frame": end_frame, "gravity_m_s2": gravity}
    raw["check_limits"] = check_limits
    if extra:
        raw["package_dirs"] = extra
    if q0 is not None:
        raw["initial_q_rad"] = q0
    lengths, ratio = geometry
    spec = RobotSpec(
        urdf_path=urdf_path,
        urdf_bytes=read(urdf_path, "robot.urdf"),
        package_dirs=tuple((base / d).resolve() for d in extra) + package_dirs,
        end_frame=end_frame,
        gravity_m_s2=(gravity[0], gravity[1], gravity[2]),
        initial_q_rad=None if q0 is None else tuple(q0),
        flexible=links["flexible"],
        frames=links["frames"],
        link_names=tuple(links["per_link"]),
        link_lengths_m=lengths,
        length_ratio=ratio,
        mass_mode=links["mass"],
        check_limits=check_limits,
    )
    return spec, raw


def _urdf_location(urdf: str, base: Path) -> tuple[Path, tuple[Path, ...]]:
    """URDF file and the ``package_dirs`` it needs: a path (relative to ``base``) or a registry name."""
    if registry.is_registry_name(urdf):
        try:
            path, share = registry.resolve_urdf(urdf)
        except RobotError as exc:
            raise StudyError(str(exc), key="robot.urdf") from None
        return path, (share,)
    return _resolved(base / urdf, "robot.urdf"), ()


def _resolved(path: Path, key: str) -> Path:
    """``path.resolve()``, or a :class:`StudyError` naming ``key`` (a symlink loop, a name too long)."""
    try:
        return path.resolve()
    except (OSError, RuntimeError, ValueError) as exc:
        raise StudyError(f"{key}: file {short_text(str(path), 300)} cannot be read: {exc}", key=key) from None


def _check_finite(node: Any, where: str) -> None:
    """Refuse NaN or infinite numbers anywhere in the resolved study (a guard behind the key checks)."""
    if isinstance(node, dict):
        for k, v in node.items():
            _check_finite(v, f"{where}.{k}" if where else k)
    elif isinstance(node, list):
        for v in node:
            _check_finite(v, where)
    elif isinstance(node, float) and not math.isfinite(node):
        raise StudyError(f"{where} must be finite, got {node!r}", key=where)
