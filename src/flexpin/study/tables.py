"""Validation of the study tables [links], [trajectory], [payload], [ik] and [analysis].

Each ``resolve_*`` returns the typed, frozen spec and the resolved table (defaults filled) for
``Study.raw``.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from flexpin.base.arrays import readonly
from flexpin.errors import StudyError
from flexpin.study import checks as ck
from flexpin.study import ranges as rg
from flexpin.study.moves import MOVE_KINDS, orientation_keys, resolve_move
from flexpin.study.sections import make_material, make_section
from flexpin.study.seed_inp import parse_seed_inp
from flexpin.study.spec import AnalysisOptions, IKOptions, LinkOverride, PayloadSpec, TrajectorySpec

__all__ = [
    "resolve_links",
    "resolve_trajectory",
    "resolve_payload",
    "body_inertia",
    "resolve_ik",
    "resolve_analysis",
]

LINK_KEYS = ("section", "material", "elements", "from_frame", "to_frame")
KIND_KEYS = {
    "circle": ("center_m", "radius_m", "normal", "start_direction"),
    "line": ("start_m", "end_m", "normal"),
    "waypoints": ("points_m", "normal"),
    "seed_inp": ("file", "normal"),
}
COMMON_TRAJ = ("kind", "speed_cpm", "samples", "orientation", "orientation_rpy_rad")


def resolve_links(
    t: dict[str, Any], material_table: dict[str, Any], material_given: dict[str, Any]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Validate [links]; per-link ``material`` merges over the study material, ``section`` replaces it."""
    raw: dict[str, Any] = {}
    flexible = None
    if "flexible" in t:
        names = ck.sequence(t["flexible"], "links.flexible", "a list of link names")
        flexible = tuple(ck.string(x, "links.flexible") for x in names)
        raw["flexible"] = list(flexible)
    elements = ck.integer(t.get("elements", 8), "links.elements", rg.ELEMENTS)
    mass = ck.choice(t.get("mass", "section"), "links.mass", ("section", "urdf"))
    raw.update(elements=elements, mass=mass)
    per_link: dict[str, LinkOverride] = {}
    frames: dict[str, tuple[str | None, str | None]] = {}
    for name, sub in t.items():
        if name in ("flexible", "elements", "mass"):
            continue
        if not isinstance(sub, dict):
            ck.check_keys({name: 0}, ("flexible", "elements", "mass"), "links")
        ck.string(name, "links")
        where = f"links.{name}"
        ck.check_keys(sub, LINK_KEYS, where)
        entry: dict[str, Any] = {}
        sec = mat = None
        if "section" in sub:
            entry["section"] = ck.table(sub["section"], f"{where}.section")
            sec = make_section(entry["section"], f"{where}.section")
        if "material" in sub:
            given = ck.table(sub["material"], f"{where}.material")
            keys = tuple(material_table) + ("shear_modulus_pa", "yield_strength_pa")
            ck.check_keys(given, tuple(dict.fromkeys(keys)), f"{where}.material")
            base = {k: v for k, v in material_table.items() if k != "shear_modulus_pa"}
            if "shear_modulus_pa" in material_given and not (
                {"youngs_modulus_pa", "poisson_ratio"} & set(given)
            ):
                base["shear_modulus_pa"] = material_given["shear_modulus_pa"]
            mat = make_material({**base, **given}, f"{where}.material")
            entry["material"] = {**base, **given, "shear_modulus_pa": mat.shear_modulus_pa}
        n = ck.integer(sub["elements"], f"{where}.elements", rg.ELEMENTS) if "elements" in sub else None
        if n is not None:
            entry["elements"] = n
        ends = {k: ck.string(sub[k], f"{where}.{k}") for k in ("from_frame", "to_frame") if k in sub}
        entry.update(ends)
        if ends:
            frames[name] = (ends.get("from_frame"), ends.get("to_frame"))
        per_link[name] = LinkOverride(sec, mat, n)
        raw[name] = entry
    return {
        "flexible": flexible,
        "elements": elements,
        "mass": mass,
        "per_link": per_link,
        "frames": frames,
    }, raw


def _unit(v: list[float]) -> NDArray[np.float64]:
    a = np.asarray(v, dtype=float)
    return a / np.linalg.norm(a)


def _direction(value: Any, key: str) -> list[float]:
    """A direction: 3 numbers within ``DIRECTION``, of length >= 1e-6 (normalised by the caller)."""
    return ck.vector(value, key, nonzero=True, rng=rg.DIRECTION)


#: Reads a file of the study: (path, the study key that names it) -> its bytes.
Reader = Callable[[Path, str], bytes]


def _resolve_seed_inp(t: dict[str, Any], base: Path, read: Reader) -> tuple[TrajectorySpec, dict[str, Any]]:
    """Validate a ``seed_inp`` trajectory: the path, its rates and the payload come from the file."""
    ck.check_keys(t, ("kind", "samples", "orientation") + KIND_KEYS["seed_inp"], "trajectory")
    if "file" not in t:
        raise StudyError("trajectory.file is required for kind 'seed_inp'", key="trajectory.file")
    name = ck.path_string(t["file"], "trajectory.file")
    inp = parse_seed_inp(read(base / name, "trajectory.file"), base / name)
    samples = ck.integer(t.get("samples", len(inp.time_s)), "trajectory.samples", rg.SAMPLES)
    orientation = ck.choice(t.get("orientation", "free"), "trajectory.orientation", ("free",))
    normal = _direction(t.get("normal", [0.0, 0.0, 1.0]), "trajectory.normal")
    raw = {
        "kind": "seed_inp",
        "file": name,
        "speed_cpm": 60.0 / inp.period_s,
        "samples": samples,
        "orientation": orientation,
        "normal": normal,
    }
    spec = TrajectorySpec(
        kind="seed_inp",
        period_s=inp.period_s,
        samples=samples,
        orientation=orientation,
        normal=readonly(_unit(normal)),
        inp=inp,
    )
    return spec, raw


def _required(t: dict[str, Any], keys: tuple[str, ...], kind: str) -> None:
    for key in keys:
        if key not in t:
            raise StudyError(f"trajectory.{key} is required for kind {kind!r}", key=f"trajectory.{key}")


def _circle(
    t: dict[str, Any], normal: list[float], n: NDArray[np.float64]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The circle's keys: resolved (raw) and for the spec."""
    _required(t, ("center_m", "radius_m"), "circle")
    center = ck.vector(t["center_m"], "trajectory.center_m", rng=rg.POSITION_M)
    radius = ck.bounded(t["radius_m"], "trajectory.radius_m", rg.RADIUS_M)
    start = _direction(t.get("start_direction", [1.0, 0.0, 0.0]), "trajectory.start_direction")
    s = np.asarray(start) - np.dot(start, n) * n
    if np.linalg.norm(s) < 1e-9 * np.linalg.norm(start):
        raise StudyError(
            "trajectory.start_direction must not be parallel to trajectory.normal",
            key="trajectory.start_direction",
        )
    raw = {"center_m": center, "radius_m": radius, "normal": normal, "start_direction": start}
    spec = {
        "center_m": readonly(center),
        "radius_m": radius,
        "start_direction": readonly(s / np.linalg.norm(s)),
    }
    return raw, spec


def _line(
    t: dict[str, Any], normal: list[float], n: NDArray[np.float64]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The line's keys: resolved (raw) and for the spec."""
    _required(t, ("start_m", "end_m"), "line")
    a = ck.vector(t["start_m"], "trajectory.start_m", rng=rg.POSITION_M)
    b = ck.vector(t["end_m"], "trajectory.end_m", rng=rg.POSITION_M)
    d = np.subtract(b, a)
    if np.linalg.norm(d) == 0.0:
        raise StudyError("trajectory.end_m must differ from trajectory.start_m", key="trajectory.end_m")
    if np.linalg.norm(np.cross(d, n)) < 1e-9 * np.linalg.norm(d):
        raise StudyError("trajectory.normal must not be parallel to the line", key="trajectory.normal")
    return {"start_m": a, "end_m": b, "normal": normal}, {"start_m": readonly(a), "end_m": readonly(b)}


def _waypoints(
    t: dict[str, Any], normal: list[float], n: NDArray[np.float64]
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The waypoints' keys: resolved (raw) and for the spec."""
    given = t.get("points_m")
    if isinstance(given, np.ndarray) and given.ndim == 2:
        given = [list(p) for p in given]
    if not isinstance(given, list | tuple) or len(given) < 3:
        raise StudyError(
            "trajectory.points_m must hold at least 3 points [x, y, z]", key="trajectory.points_m"
        )
    if len(given) > rg.MAX_WAYPOINTS:
        raise StudyError(
            f"trajectory.points_m holds {len(given)} points; at most {rg.MAX_WAYPOINTS} are accepted",
            key="trajectory.points_m",
        )
    pts = [ck.vector(p, "trajectory.points_m", rng=rg.POSITION_M) for p in given]
    arr = np.asarray(pts)
    if np.any(np.linalg.norm(np.diff(np.vstack([arr, arr[:1]]), axis=0), axis=1) == 0.0):
        raise StudyError("trajectory.points_m has two equal consecutive points", key="trajectory.points_m")
    return {"points_m": pts, "normal": normal}, {"points_m": readonly(arr)}


_SHAPES = {"circle": _circle, "line": _line, "waypoints": _waypoints}


def resolve_trajectory(t: dict[str, Any], base: Path, read: Reader) -> tuple[TrajectorySpec, dict[str, Any]]:
    """Validate [trajectory]; a ``seed_inp`` file is read by ``read`` relative to the folder ``base``."""
    if "kind" not in t:
        raise StudyError(
            "trajectory.kind is required (circle | line | waypoints | seed_inp | joint | joint_file | move)",
            key="trajectory.kind",
        )
    kind = ck.choice(t["kind"], "trajectory.kind", tuple(KIND_KEYS) + MOVE_KINDS)
    if kind in MOVE_KINDS:
        return resolve_move(kind, t, base, read)
    if kind == "seed_inp":
        return _resolve_seed_inp(t, base, read)
    ck.check_keys(t, COMMON_TRAJ + KIND_KEYS[kind], "trajectory")
    speed = ck.bounded(t.get("speed_cpm", 600.0), "trajectory.speed_cpm", rg.SPEED_CPM)
    samples = ck.integer(t.get("samples", 32), "trajectory.samples", rg.SAMPLES)
    orientation, rpy = orientation_keys(t)
    raw: dict[str, Any] = {"kind": kind, "speed_cpm": speed, "samples": samples, "orientation": orientation}
    if rpy is not None:
        raw["orientation_rpy_rad"] = rpy
    normal = _direction(t.get("normal", [0.0, 0.0, 1.0]), "trajectory.normal")
    n = _unit(normal)
    shape_raw, shape_spec = _SHAPES[kind](t, normal, n)
    raw.update(shape_raw)
    spec = TrajectorySpec(
        kind=kind,
        period_s=60.0 / speed,
        samples=samples,
        orientation=orientation,
        orientation_rpy_rad=None if rpy is None else readonly(rpy),
        normal=readonly(n),
        **shape_spec,
    )
    return spec, raw


#: The keys of the payload body (with any payload kind).
BODY_KEYS = ("mass_kg", "com_m", "inertia_kg_m2")


def resolve_payload(t: dict[str, Any]) -> tuple[PayloadSpec, dict[str, Any]]:
    """Validate [payload]: the force kind and the optional payload body."""
    kind = ck.choice(
        t.get("kind", "tangential"), "payload.kind", ("tangential", "constant", "seed_line", "none")
    )
    ck.check_keys(
        t,
        ("kind", "magnitude_n") + (("force_n", "moment_nm") if kind == "constant" else ()) + BODY_KEYS,
        "payload",
    )
    mag = ck.bounded(t.get("magnitude_n", 50.0), "payload.magnitude_n", rg.MAGNITUDE_N)
    force = ck.vector(t.get("force_n", [0.0, 0.0, 0.0]), "payload.force_n", rng=rg.FORCE_N)
    moment = ck.vector(t.get("moment_nm", [0.0, 0.0, 0.0]), "payload.moment_nm", rng=rg.MOMENT_NM)
    raw: dict[str, Any] = {"kind": kind}
    if kind in ("tangential", "seed_line"):
        raw["magnitude_n"] = mag
    if kind == "constant":
        raw.update(force_n=force, moment_nm=moment)
    mass = ck.bounded(t.get("mass_kg", 0.0), "payload.mass_kg", rg.MASS_KG)
    com = ck.vector(t.get("com_m", [0.0, 0.0, 0.0]), "payload.com_m", rng=rg.POSITION_M)
    six = ck.vector(t.get("inertia_kg_m2", [0.0] * 6), "payload.inertia_kg_m2", 6, rng=rg.INERTIA_KG_M2)
    inertia = body_inertia(six, mass)
    if any(k in t for k in BODY_KEYS):
        raw.update(mass_kg=mass, com_m=com, inertia_kg_m2=six)
    spec = PayloadSpec(kind, mag, readonly(force), readonly(moment), mass, readonly(com), readonly(inertia))
    return spec, raw


def body_inertia(six: list[float], mass_kg: float, key: str = "payload.inertia_kg_m2") -> NDArray[np.float64]:
    """The (3, 3) inertia tensor of ``[Ixx, Iyy, Izz, Ixy, Ixz, Iyz]``, checked to be a body's.

    A body's inertia about its centre of mass is positive semidefinite and its principal moments obey
    the triangle inequalities (each at most the sum of the other two); a body without mass has none.

    Raises:
        StudyError: Naming ``key`` when the six values are not a body's inertia.
    """
    ixx, iyy, izz, ixy, ixz, iyz = six
    inertia = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    scale = float(np.abs(inertia).max())
    if scale == 0.0:
        return inertia
    if mass_kg == 0.0:
        raise StudyError(
            f"{key} = {six}: a payload body without mass has no inertia (set payload.mass_kg > 0 or "
            "leave the inertia zero)",
            key=key,
        )
    tol = 1e-12 * scale
    principal = np.linalg.eigvalsh(inertia)
    if principal[0] < -tol:
        raise StudyError(
            f"{key} = {six} is not positive semidefinite (principal moments "
            f"{', '.join(f'{x:.6g}' for x in principal)} kg m^2): not a body's inertia "
            "([Ixx, Iyy, Izz, Ixy, Ixz, Iyz] about the centre of mass, end-frame axes)",
            key=key,
        )
    for i in range(3):
        if principal[i] > principal.sum() - principal[i] + tol:
            raise StudyError(
                f"{key} = {six}: principal moment {principal[i]:.6g} kg m^2 exceeds the sum of the other "
                "two (the triangle inequality every body's inertia obeys)",
                key=key,
            )
    return inertia


def resolve_ik(t: dict[str, Any]) -> tuple[IKOptions, dict[str, Any]]:
    """Validate [ik]."""
    ck.check_keys(t, ("tolerance_rad", "min_iterations", "max_iterations"), "ik")
    tol = ck.bounded(t.get("tolerance_rad", 0.001), "ik.tolerance_rad", rg.TOLERANCE_RAD)
    lo = ck.integer(t.get("min_iterations", 5), "ik.min_iterations", rg.MIN_ITERATIONS)
    hi = ck.integer(t.get("max_iterations", 20), "ik.max_iterations", rg.MAX_ITERATIONS)
    if hi < lo:
        raise StudyError(
            f"ik.max_iterations ({hi}) must be >= ik.min_iterations ({lo})", key="ik.max_iterations"
        )
    return IKOptions(tol, lo, hi), {"tolerance_rad": tol, "min_iterations": lo, "max_iterations": hi}


def resolve_analysis(
    t: dict[str, Any], trajectory: TrajectorySpec | None = None
) -> tuple[AnalysisOptions, dict[str, Any]]:
    """Validate [analysis]; a move from rest defaults to (and needs) a method marching from rest."""
    keys = (
        "method",
        "damping_ratio",
        "steps_per_period",
        "cycles",
        "modes",
        "timoshenko",
        "geometric_stiffness",
        "spatial",
        "allow_residual",
        "min_safety_factor",
        "in_plane_only",
        "settle_tolerance_m",
        "time_step_s",
    )
    ck.check_keys(t, keys, "analysis")
    from_rest = trajectory is not None and trajectory.from_rest
    method = ck.choice(
        t.get("method", "transient" if from_rest else "periodic"),
        "analysis.method",
        ("periodic", "quasistatic", "transient"),
    )
    if from_rest:
        _check_move_options(t, method, trajectory.kind)  # type: ignore[union-attr]
    elif "settle_tolerance_m" in t or "time_step_s" in t:
        key = "settle_tolerance_m" if "settle_tolerance_m" in t else "time_step_s"
        raise StudyError(
            f"analysis.{key} applies to a move from rest (trajectory.kind joint, joint_file or move)",
            key=f"analysis.{key}",
        )
    zeta = ck.bounded(t.get("damping_ratio", 0.02), "analysis.damping_ratio", rg.DAMPING_RATIO)
    steps = (
        ck.integer(t["steps_per_period"], "analysis.steps_per_period", rg.STEPS)
        if "steps_per_period" in t
        else None
    )
    cycles = ck.integer(t.get("cycles", 20), "analysis.cycles", rg.CYCLES)
    modes = ck.integer(t.get("modes", 6), "analysis.modes", rg.MODES)
    timo = ck.boolean(t.get("timoshenko", False), "analysis.timoshenko")
    geo = ck.boolean(t.get("geometric_stiffness", False), "analysis.geometric_stiffness")
    spatial = ck.boolean(t.get("spatial", False), "analysis.spatial")
    raw: dict[str, Any] = {"method": method, "damping_ratio": zeta}
    if steps is not None:
        raw["steps_per_period"] = steps
    allow = ck.boolean(t.get("allow_residual", False), "analysis.allow_residual")
    safety = (
        ck.bounded(t["min_safety_factor"], "analysis.min_safety_factor", rg.SAFETY_FACTOR)
        if "min_safety_factor" in t
        else None
    )
    raw.update(cycles=cycles, modes=modes, timoshenko=timo, geometric_stiffness=geo, spatial=spatial)
    raw["allow_residual"] = allow
    if safety is not None:
        raw["min_safety_factor"] = safety
    in_plane = ck.boolean(t.get("in_plane_only", False), "analysis.in_plane_only")
    if in_plane and spatial:
        raise StudyError(
            "analysis.in_plane_only and analysis.spatial exclude each other: choose one model",
            key="analysis.in_plane_only",
        )
    if in_plane:
        raw["in_plane_only"] = True
    settle = ck.bounded(
        t.get("settle_tolerance_m", 5e-5), "analysis.settle_tolerance_m", rg.SETTLE_TOLERANCE_M
    )
    time_step = (
        ck.bounded(t["time_step_s"], "analysis.time_step_s", rg.TIME_STEP_S) if "time_step_s" in t else None
    )
    if from_rest:
        del raw["cycles"]
        raw["settle_tolerance_m"] = settle
        if time_step is not None:
            raw["time_step_s"] = time_step
    options = AnalysisOptions(
        method, zeta, steps, cycles, modes, timo, geo, spatial, allow, safety, in_plane, settle, time_step
    )
    return options, raw


def _check_move_options(t: dict[str, Any], method: str, kind: str) -> None:
    """A move from rest is marched in time: no periodic orbit, no cycles, no steps per period."""
    if method == "periodic":
        raise StudyError(
            f"analysis.method = 'periodic': a {kind!r} motion starts and ends at rest, it is not a cycle; "
            "use 'transient' (the default for it) or 'quasistatic' (or trajectory.periodic = true for a "
            "joint file that is one period)",
            key="analysis.method",
        )
    for key in ("cycles", "steps_per_period"):
        if key in t:
            raise StudyError(
                f"analysis.{key} applies to periodic motions; a move is marched once from rest "
                "(analysis.time_step_s sets its step)",
                key=f"analysis.{key}",
            )
