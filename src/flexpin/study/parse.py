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
from collections.abc import Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

from flexpin.errors import RobotError, StudyError, UsageError, short_text
from flexpin.study import checks as ck
from flexpin.study import ranges as rg
from flexpin.study import registry
from flexpin.study.files import MAX_FILE_BYTES, read_file
from flexpin.study.moves import MOVE_KEYS
from flexpin.study.sections import make_material, make_section
from flexpin.study.seed_sys import SeedSystem, parse_seed_sys, sys_urdf
from flexpin.study.spec import RobotSpec, Study
from flexpin.study.tables import (
    BODY_KEYS,
    COMMON_TRAJ,
    KIND_KEYS,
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
    "remove_key",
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
ROBOT_KEYS = (
    "urdf",
    "end_frame",
    "gravity_m_s2",
    "initial_q_rad",
    "package_dirs",
    "joint_limits_rad",
    "check_limits",
)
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


def remove_key(tables: dict[str, Any], key: str) -> None:
    """Remove ``tables[a][b][c]`` for ``key = "a.b.c"`` (in place), as ``--unset KEY``.

    Raises:
        StudyError: The study has no such key.
    """
    if not isinstance(key, str) or not key or any(not part for part in key.split(".")):
        raise StudyError(f"--unset expects a dotted KEY, got {short_text(key)}", key=None)
    parts = key.split(".")
    node: Any = tables
    for part in parts[:-1]:
        node = node.get(part) if isinstance(node, dict) else None
    if not isinstance(node, dict) or parts[-1] not in node:
        raise StudyError(f"--unset {short_text(key)[1:-1]}: the study has no such key", key=key)
    del node[parts[-1]]


def _switch_kind(tables: dict[str, Any], overrides: Mapping[str, Any]) -> None:
    """``trajectory.kind`` set to another kind: drop the keys of the old kind that the new one lacks.

    Only keys that belong to some path kind are dropped (a misspelt key is still refused); keys that
    the overrides set are applied afterwards, so ``--set trajectory.start_m=...`` always stays.
    """
    new = overrides.get("trajectory.kind")
    traj = tables.get("trajectory")
    kinds = {**{k: COMMON_TRAJ + v for k, v in KIND_KEYS.items()}, **MOVE_KEYS}
    if not isinstance(new, str) or new not in kinds or not isinstance(traj, dict):
        return
    if traj.get("kind") == new:
        return
    keep = set(kinds[new])
    shaped = {k for keys in kinds.values() for k in keys} - {"kind"}
    for k in [k for k in traj if k in shaped and k not in keep]:
        del traj[k]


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
    path: str | os.PathLike[str] | None = None,
    overrides: Mapping[str, Any] | None = None,
    unset: Sequence[str] = (),
) -> Study:
    """Read a TOML study file (``None``: the embedded seed circle study), apply overrides, validate.

    Setting ``trajectory.kind`` to another kind drops the file's keys of the old kind that the new
    kind does not take (``circle`` to ``line`` drops ``center_m``, ``radius_m``, ``start_direction``).

    Args:
        path: The study file.
        overrides: Dotted keys to values, as ``--set``.
        unset: Dotted keys removed from the file's tables before the overrides, as ``--unset``
            (the key's default applies).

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
    if isinstance(unset, str):
        raise UsageError("load_study: unset must be a sequence of dotted keys, not one string")
    for key in unset:
        try:
            remove_key(tables, key)
        except StudyError as exc:
            raise StudyError(f"{exc} ({_place(None, file, {})})", key=exc.key) from None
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
    _switch_kind(t, overrides)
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
    robot, raw["robot"], system = _robot(ck.table(t.get("robot", {}), "robot"), base, read, links, geometry)
    stiffness, raw["joints"] = _joints(ck.table(t.get("joints", {}), "joints"))
    if "trajectory" not in t:
        raise StudyError(
            "the study needs a [trajectory] table (kind = circle | line | waypoints | seed_inp | joint | "
            "joint_file | move)",
            key="trajectory",
        )
    trajectory, raw["trajectory"] = resolve_trajectory(ck.table(t["trajectory"], "trajectory"), base, read)
    payload_table = ck.table(t.get("payload", {}), "payload")
    if trajectory.kind == "seed_inp":
        force_keys = sorted(k for k in payload_table if k not in BODY_KEYS and payload_table[k] != "none")
        if force_keys:
            raise StudyError(
                f"payload.{force_keys[0]}: with trajectory.kind = 'seed_inp' the payload force comes from "
                "the file; [payload] may give only a payload body (mass_kg, com_m, inertia_kg_m2)",
                key=f"payload.{force_keys[0]}",
            )
        payload_table = {"kind": "none", **payload_table}
    payload, raw["payload"] = resolve_payload(payload_table)
    ik_table = ck.table(t.get("ik", {}), "ik")
    if system is not None:  # the system file's Newton settings, unless the study gives its own
        ik_table = {
            "tolerance_rad": min(system.tolerances_rad),
            "min_iterations": system.min_iterations,
            "max_iterations": system.max_iterations,
            **ik_table,
        }
    ik, raw["ik"] = resolve_ik(ik_table)
    analysis, raw["analysis"] = resolve_analysis(ck.table(t.get("analysis", {}), "analysis"), trajectory)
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
) -> tuple[RobotSpec, dict[str, Any], SeedSystem | None]:
    """[robot] (with what the robot stage needs of [links] and [geometry]): the robot spec.

    A ``robot.urdf`` ending in ``.SYS`` (any case) is the seed's system file: the arm is built from it
    (:mod:`flexpin.study.seed_sys`), which is returned too, and its initial guess is the default
    ``initial_q_rad``.
    """
    ck.check_keys(r, ROBOT_KEYS, "robot")
    urdf = ck.path_string(r["urdf"], "robot.urdf") if "urdf" in r else None  # None: a pin.Model is given
    urdf_path, package_dirs = _urdf_location(urdf, base) if urdf is not None else (None, ())
    given_dirs = ck.sequence(r.get("package_dirs", []), "robot.package_dirs", "a list of paths")
    extra = [ck.path_string(d, "robot.package_dirs") for d in given_dirs]
    end_frame = ck.string(r.get("end_frame", "tip"), "robot.end_frame")
    gravity = ck.vector(r.get("gravity_m_s2", [0.0, 0.0, 0.0]), "robot.gravity_m_s2", rng=rg.GRAVITY_M_S2)
    q0 = (
        ck.vector(r["initial_q_rad"], "robot.initial_q_rad", None, rng=rg.JOINT_Q)
        if "initial_q_rad" in r
        else None
    )
    limits = _joint_limits(r.get("joint_limits_rad", {}))
    urdf_bytes = read(urdf_path, "robot.urdf") if urdf_path is not None else b""
    system = None
    if urdf_path is not None and urdf_path.suffix.lower() == ".sys":
        try:
            sys_text = urdf_bytes.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise StudyError(
                f"robot.urdf: system file {short_text(str(urdf_path), 300)} is not UTF-8 text: {exc.reason} "
                f"at byte {exc.start}",
                key="robot.urdf",
            ) from None
        system = parse_seed_sys(
            sys_text, str(urdf_path) if len(str(urdf_path)) <= 300 else short_text(str(urdf_path), 300)
        )
        if q0 is None:
            q0 = list(system.initial_q_rad)
        urdf_bytes = sys_urdf(system).encode()
    raw: dict[str, Any] = {"end_frame": end_frame, "gravity_m_s2": gravity}
    if urdf is not None:
        raw = {"urdf": urdf, **raw}
    if limits:
        raw["joint_limits_rad"] = {k: list(v) for k, v in limits.items()}
    check_limits = ck.boolean(r.get("check_limits", True), "robot.check_limits")
    raw["check_limits"] = check_limits
    if extra:
        raw["package_dirs"] = extra
    if q0 is not None:
        raw["initial_q_rad"] = q0
    lengths, ratio = geometry
    spec = RobotSpec(
        urdf_path=urdf_path,
        urdf_bytes=urdf_bytes,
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
        joint_limits_rad=limits,
        check_limits=check_limits,
    )
    return spec, raw, system


def _joint_limits(value: Any) -> dict[str, tuple[float, float]]:
    """robot.joint_limits_rad: ``{joint = [lower, upper]}`` replacing the model's position limits."""
    out = {}
    for name, pair in ck.table(value, "robot.joint_limits_rad").items():
        key = f"robot.joint_limits_rad.{name}"
        lo, hi = ck.vector(pair, key, 2, rng=rg.JOINT_Q)
        if not lo < hi:
            raise StudyError(
                f"{key} must be [lower, upper] with lower < upper, got [{lo:g}, {hi:g}]", key=key
            )
        out[ck.string(name, "robot.joint_limits_rad")] = (lo, hi)
    return out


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
