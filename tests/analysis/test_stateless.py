"""``analyze(study)`` depends on its inputs only.

Files rewritten in place between two analyses in one process give a new result (the study is a
snapshot of their bytes, and nothing is kept between calls); every numeric key of the seed circle
changes the result where physics says it must (the keys that legitimately leave it alone are listed
with the reason); no module of the package keeps a cache at module level.
"""

import ast
import shutil
from pathlib import Path

import numpy as np
import pytest

from flexpin.analysis import analyze
from flexpin.errors import FlexpinError
from flexpin.study import load_study
from tests.helpers import EXAMPLES, ROOT

SRC = ROOT / "src" / "flexpin"


def _copy_seed_inp(tmp_path: Path) -> Path:
    """The seed File 1 study and its files in a scratch folder (URDF next to it)."""
    (tmp_path / "robots").mkdir()
    shutil.copy(ROOT / "robots" / "two_link.urdf", tmp_path / "robots" / "two_link.urdf")
    (tmp_path / "case").mkdir()
    shutil.copy(EXAMPLES / "M2L.INP", tmp_path / "case" / "M2L.INP")
    shutil.copy(EXAMPLES / "seed_inp.toml", tmp_path / "case" / "seed_inp.toml")
    return tmp_path / "case" / "seed_inp.toml"


def test_a_trajectory_file_rewritten_in_place_changes_the_second_result(tmp_path):
    """seed_inp: the payload column of M2L.INP doubled in place; the same path, twice the deviation."""
    study_path = _copy_seed_inp(tmp_path)
    first = analyze(load_study(study_path, {"analysis.method": "quasistatic"}))
    inp = study_path.parent / "M2L.INP"
    lines = inp.read_text().splitlines()
    out = [lines[0]]
    for line in lines[1:]:  # per step: header, x, y, Fx, Fy; the force rows are "1, value"
        parts = line.split(", ")
        force = parts[0] == "1" and len(parts) == 2 and "T=" not in line
        out.append(f"1, {2 * float(parts[1])!r}" if force else line)
    inp.write_text("\n".join(out) + "\n")
    second = analyze(load_study(study_path, {"analysis.method": "quasistatic"}))
    assert np.allclose(second.rigid_path_m, first.rigid_path_m)
    # quasistatic and linear: the payload's share of the deviation doubles, the inertial share stays
    assert not np.allclose(second.deviation_m, first.deviation_m)
    assert not np.allclose(second.tau_nm, first.tau_nm)


def test_a_urdf_rewritten_in_place_changes_the_second_result(tmp_path):
    """The link3 origin moved from 0.3 m to 0.35 m in the URDF file between two analyses."""
    study_path = _copy_seed_inp(tmp_path)
    overrides = {"analysis.method": "quasistatic"}
    first = analyze(load_study(study_path, overrides))
    urdf = tmp_path / "robots" / "two_link.urdf"
    text = urdf.read_text()
    assert text.count('xyz="0.3 0 0"') == 1
    urdf.write_text(text.replace('xyz="0.3 0 0"', 'xyz="0.35 0 0"'))
    second = analyze(load_study(study_path, overrides))
    assert first.links["link2"]["length_m"] == pytest.approx(0.3)
    assert second.links["link2"]["length_m"] == pytest.approx(0.35)
    assert not np.allclose(second.q_rad, first.q_rad)


#: Keys of the seed circle that legitimately leave the result alone, and why.
UNCHANGED = {
    "robot.initial_q_rad[0]": "the IK's first guess: the same elbow branch is found from a guess 10 % off",
    "robot.initial_q_rad[1]": "the IK's first guess: the same elbow branch is found from a guess 10 % off",
    "ik.tolerance_rad": "Newton runs on until the residual is below 1e-12 m whatever the step tolerance",
    "ik.min_iterations": "ditto: more iterations past convergence change nothing",
    "ik.max_iterations": "a bound that the converging Newton does not reach",
    "analysis.cycles": "the periodic solver finds the steady state directly (cycles is the transient "
    "method's count)",
    "trajectory.start_direction[0]": "a unit vector: scaling its only non-zero component keeps it",
    "trajectory.normal[2]": "a unit vector: scaling its only non-zero component keeps it",
    "trajectory.start_direction[2]": "the start direction is projected into the circle's plane: its "
    "component along the normal drops out",
}


def _numeric_leaves(node, prefix=""):
    """(key, value) of every number in the resolved tables; list items as ``key[i]``."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _numeric_leaves(v, f"{prefix}.{k}" if prefix else k)
    elif isinstance(node, list):
        for i, v in enumerate(node):
            if isinstance(v, int | float) and not isinstance(v, bool):
                yield f"{prefix}[{i}]", v
    elif isinstance(node, int | float) and not isinstance(node, bool):
        yield prefix, node


def _perturbed(raw, key, value):
    """The override that changes ``key`` (a ``[i]`` item changes inside its list) by 10 % (or 0.1)."""
    new = value + 1 if isinstance(value, int) else (value * 1.1 if value else 0.1)
    if key.endswith("]"):
        name, i = key[:-1].split("[")
        node = raw
        for part in name.split("."):
            node = node[part]
        items = list(node)
        items[int(i)] = new
        return {name: items}
    return {key: new}


def _outputs(study):
    try:
        r = analyze(study)
    except FlexpinError as exc:  # a refusal is a changed outcome
        return str(exc)
    return [
        np.asarray(x, dtype=float) for x in (r.deviation_m, r.tau_nm, r.arm_frequencies_hz, r.deflection_m)
    ]


def _changed(a, b):
    if isinstance(a, str) or isinstance(b, str):
        return not (isinstance(a, str) and isinstance(b, str) and a == b)
    # each output to 1e-9 of its own scale: the IK's 1e-12 m residual moves nothing beyond that
    return any(
        x.shape != y.shape or np.abs(x - y).max() > 1e-9 * np.abs(x).max() for x, y in zip(a, b, strict=True)
    )


@pytest.mark.slow
def test_every_numeric_key_of_the_seed_circle_changes_the_result_where_physics_says_it_must():
    study = load_study(None)
    raw = study.resolved()
    base = _outputs(study)
    keys = dict(_numeric_leaves(raw))
    assert len(keys) > 25 and set(UNCHANGED) <= set(keys)  # the list is derived, not hand-typed
    changed, unchanged = set(), set()
    for key, value in keys.items():
        out = _outputs(load_study(None, _perturbed(raw, key, value)))
        (changed if _changed(base, out) else unchanged).add(key)
    assert unchanged == set(UNCHANGED), (unchanged - set(UNCHANGED), set(UNCHANGED) - unchanged)
    for key in (
        "material.youngs_modulus_pa",
        "section.area_m2",
        "trajectory.speed_cpm",
        "payload.magnitude_n",
    ):
        assert key in changed


def _module_caches(tree: ast.Module) -> list[str]:
    """Module-level mutable containers named like a cache, and functools caches on functions."""
    found = []
    for node in tree.body:
        targets = []
        if isinstance(node, ast.Assign):
            targets, value = node.targets, node.value
        elif isinstance(node, ast.AnnAssign) and node.value is not None:
            targets, value = [node.target], node.value
        for t in targets:
            name = t.id if isinstance(t, ast.Name) else ""
            mutable = isinstance(value, ast.Dict | ast.List | ast.Set | ast.Call)
            if "cache" in name.lower() and mutable:
                found.append(f"{name} (line {node.lineno})")
        for fn in ast.walk(node):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                for d in fn.decorator_list:
                    text = ast.unparse(d)
                    if (
                        any(c in text for c in ("lru_cache", "functools.cache", "cache"))
                        and text != "cached_property"
                    ):
                        found.append(f"@{text} on {fn.name} (line {fn.lineno})")
    return found


def test_no_module_keeps_a_cache_at_module_level():
    """No ``_CACHE = {}`` and no ``@lru_cache`` / ``@functools.cache`` anywhere in the package.

    Per-object ``cached_property`` (a frozen study's digest) is allowed: it lives and dies with its
    object. Reuse between analyses goes through an ``AnalysisCache`` that the caller owns.
    """
    offenders = {}
    for path in sorted(SRC.rglob("*.py")):
        found = _module_caches(ast.parse(path.read_text(), str(path)))
        if found:
            offenders[str(path.relative_to(SRC))] = found
    assert offenders == {}
    planted = ast.parse(
        "import functools\n_MODEL_CACHE = {}\n@functools.lru_cache\ndef f(x):\n    return x\n"
    )
    assert len(_module_caches(planted)) == 2  # the scan sees what it is meant to refuse
