"""Hostile and careless inputs at the study's edge, through the CLI in-process: exit 2, one line naming
the key, file or line; never an internal error (exit 1).

Covers the numbers of a study (range-checked where it is read, docs/study.md states the ranges), huge
integers and nested values, input files that are not regular files, URDFs with wrong physics or more
links than flexpin reads, urdfdom's C++ noise, the seed File 1 parser, and the memory estimate.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from flexpin.cli import main
from tests.helpers import EXAMPLES, ROOT

SEED = EXAMPLES / "seed_circle.toml"
URDF = ROOT / "src" / "flexpin" / "data" / "two_link.urdf"
INP = EXAMPLES / "M2L.INP"
FAST = ["--set", "trajectory.samples=16", "--set", "links.elements=4"]


def _run(capsys: pytest.CaptureFixture[str], argv: list[str]) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    err = capsys.readouterr().err
    return code, err


def _refused(capsys: pytest.CaptureFixture[str], argv: list[str], pattern: str) -> str:
    code, err = _run(capsys, argv)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert re.search(pattern, lines[0]), lines[0]
    return lines[0]


#: id -> (--set assignments, pattern of the message).
NUMBERS: dict[str, tuple[list[str], str]] = {
    "area 1e300": (["section.area_m2=1e300"], r"section.area_m2 must lie in \[1e-12, 1\] m\^2, got 1e\+300"),
    "area 1e-300": (["section.area_m2=1e-300"], r"section.area_m2 must lie in"),
    "E 1e-300": (["material.youngs_modulus_pa=1e-300"], r"material.youngs_modulus_pa must lie in"),
    "density 1e300": (["material.density_kg_m3=1e300"], r"material.density_kg_m3 must lie in"),
    "density 1e-300": (["material.density_kg_m3=1e-300"], r"material.density_kg_m3 must lie in"),
    "speed 1e160": (["trajectory.speed_cpm=1e160"], r"trajectory.speed_cpm must lie in"),
    "payload 1e200": (["payload.magnitude_n=1e200"], r"payload.magnitude_n must lie in"),
    "link length 1e300": (["geometry.link_lengths_m.link3=1e300"], r"geometry.link_lengths_m.link3 must lie"),
    "link length 1e-300": (["geometry.link_lengths_m.link3=1e-300"], r"geometry.link_lengths_m.link3 must"),
    "length ratio 1e300": (["geometry.length_ratio=1e300"], r"geometry.length_ratio must lie in"),
    "length ratio 1e-300": (["geometry.length_ratio=1e-300"], r"geometry.length_ratio must lie in"),
    "samples 400 digits": (
        ["trajectory.samples=" + "9" * 400],
        r"trajectory.samples must be <= .*400 digits",
    ),
    "elements 400 digits": (["links.elements=" + "9" * 400], r"links.elements must be <= "),
    "steps 400 digits": (["analysis.steps_per_period=" + "9" * 400], r"analysis.steps_per_period must be <="),
    "max_iterations 400 digits": (["ik.max_iterations=" + "9" * 400], r"ik.max_iterations must be <="),
    "cycles 400 digits": (
        ["analysis.method='transient'", "analysis.cycles=" + "9" * 400],
        r"analysis.cycles must be <=",
    ),
    "cycles 1e6": (["analysis.method='transient'", "analysis.cycles=1000000"], r"analysis.cycles must be <="),
    "5000 digits": (
        ["trajectory.samples=" + "9" * 5000],
        r"--set trajectory.samples: the value cannot be read",
    ),
    "500 nested arrays": (["trajectory.samples=" + "[" * 500 + "]" * 500], r"nests .* too deeply"),
    "samples 10**5000 as float": (["trajectory.samples=1e400"], r"trajectory.samples must be"),
    "huge name": (["robot.end_frame='" + "x" * 131_000 + "'"], r"robot.end_frame is 131000 characters long"),
    "URDF is a device": (["robot.urdf='/dev/zero'"], r"robot.urdf: file '/dev/zero' is not a regular file"),
    "speed 1e-6 (slow for the arm)": (
        ["trajectory.speed_cpm=1e-6"],
        r"would need about .* GiB .* set analysis.method = 'quasistatic' or raise trajectory.speed_cpm",
    ),
}


@pytest.mark.parametrize("case", list(NUMBERS))
def test_number_at_the_edge_is_refused_with_its_key(capsys, case):
    assignments, pattern = NUMBERS[case]
    argv: list[str] = ["run", str(SEED)]
    for a in assignments:
        argv += ["--set", a]
    _refused(capsys, argv, pattern)


def test_a_huge_bad_name_gets_no_suggestion_and_costs_little(capsys):
    line = _refused(capsys, ["run", SEED, "--set", "robot.end_frame='" + "y" * 4000 + "'"], r"end_frame")
    assert len(line) < 1000


def test_study_file_with_huge_integer_names_file(tmp_path, capsys):
    study = tmp_path / "huge.toml"
    study.write_text(SEED.read_text().replace("samples = 32", "samples = " + "7" * 5000))
    _refused(capsys, ["run", study], r"huge.toml")


def _urdf(tmp_path: Path, old: str, new: str, mass: str = "urdf", count: int = 1) -> Path:
    text = URDF.read_text()
    assert old in text, old
    (tmp_path / "arm.urdf").write_text(text.replace(old, new, count))
    study = tmp_path / "arm.toml"
    study.write_text(
        SEED.read_text()
        .replace('urdf = "../robots/two_link.urdf"', f'urdf = "{(tmp_path / "arm.urdf").as_posix()}"')
        .replace('mass = "section"', f'mass = "{mass}"')
    )
    return study


LINK3_MASS = '<mass value="2.0"/>'
LINK3_INERTIA = 'ixx="1.0e-5" ixy="0" ixz="0" iyy="0.02667" iyz="0" izz="0.02667"'

#: id -> (old text, new text, links.mass, pattern).
URDFS: dict[str, tuple[str, str, str, str]] = {
    "NaN mass": (LINK3_MASS, '<mass value="nan"/>', "section", r"arm.urdf: link 'link3' has a mass of nan"),
    "inf mass": (LINK3_MASS, '<mass value="inf"/>', "section", r"link 'link3' has a mass of inf"),
    "1e30 mass": (LINK3_MASS, '<mass value="1e30"/>', "section", r"link 'link3' has a mass of 1e\+30 kg"),
    "NaN inertia": (
        LINK3_INERTIA,
        LINK3_INERTIA.replace('izz="0.02667"', 'izz="nan"'),
        "section",
        r"non-finite",
    ),
    "negative mass": (
        LINK3_MASS,
        '<mass value="-2.0"/>',
        "urdf",
        r"arm.urdf: link 'link3' has a negative mass",
    ),
    "negative inertia": (
        LINK3_INERTIA,
        LINK3_INERTIA.replace('iyy="0.02667"', 'iyy="-0.02667"'),
        "urdf",
        r"link 'link3' has an inertia .* not positive semi-definite",
    ),
    "triangle inequality": (
        LINK3_INERTIA,
        'ixx="1.0e-5" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.02667"',
        "urdf",
        r"link 'link3' has principal moments .* violate the triangle inequality",
    ),
    "huge origin": (
        '<origin xyz="0.3 0 0" rpy="0 0 0"/>',
        '<origin xyz="1e300 0 0" rpy="0 0 0"/>',
        "section",
        r"joint 'j3': its origin lies 1e\+300 m out",
    ),
    "mimic on the chain": (
        '<limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>\n'
        '  </joint>\n\n  <link name="link3">',
        '<limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>\n    <mimic joint="j2"/>\n'
        '  </joint>\n\n  <link name="link3">',
        "section",
        r"joint 'j3' mimics joint 'j2' and lies on the chain",
    ),
    "unknown joint type": (
        'type="revolute"',
        'type="hinge"',
        "section",
        r"^flexpin: error: malformed URDF .*arm.urdf': joint 'j2' has the type 'hinge'; a joint's type "
        r"is one of revolute, continuous",
    ),
    "joint without a type": (
        '<joint name="j2" type="revolute">',
        '<joint name="j2">',
        "section",
        r"^flexpin: error: malformed URDF .*arm.urdf': joint 'j2' has no type",
    ),
    "joint without a parent": (
        '    <parent link="base"/>\n',
        "",
        "section",
        r"malformed URDF .*arm.urdf': joint 'j2' has 0 <parent> elements, not one$",
    ),
    "child without a link": (
        '<child link="link2"/>',
        "<child/>",
        "section",
        r"malformed URDF .*arm.urdf': joint 'j2': its <child> names no link$",
    ),
    "two links of one name": (
        '<link name="link2">',
        '<link name="base">',
        "section",
        r"malformed URDF .*arm.urdf': two links are named 'base'$",
    ),
    "joint with an empty name": (
        '<joint name="j2" type="revolute">',
        '<joint name="" type="revolute">',
        "section",
        r"malformed URDF .*arm.urdf': joint number 1 has no name$",
    ),
    "origin of two numbers": (
        '<origin xyz="0.3 0 0" rpy="0 0 0"/>',
        '<origin xyz="0.3 0" rpy="0 0 0"/>',
        "section",
        r"malformed URDF .*arm.urdf': joint 'j3': <origin xyz> is '0.3 0': expected 3 numbers, not 2$",
    ),
    "limit that is no number": (
        '<limit lower="-6.2832" upper="6.2832" effort="1000" velocity="100"/>',
        '<limit lower="-6.2832" upper="6.2832" effort="lots" velocity="100"/>',
        "section",
        r"malformed URDF .*arm.urdf': joint 'j2': <limit effort> is 'lots': expected a number$",
    ),
    "no <robot> root": ('<robot name="two_link">', '<foo name="x">', "section", r"has no <robot> element"),
    "robot without a name": ('<robot name="two_link">', "<robot>", "section", r"element has no name$"),
}


def test_a_urdf_without_links_is_refused(tmp_path, capfd):
    """A robot element with nothing in it (as a xacro file's output can be) names what is missing."""
    study = _urdf(tmp_path, "two_link", "two_link")
    (tmp_path / "arm.urdf").write_text('<?xml version="1.0"?>\n<robot name="empty">\n</robot>\n')
    code = main(["run", str(study), *FAST])
    err = capfd.readouterr().err.strip()
    assert code == 2 and re.fullmatch(r"flexpin: error: malformed URDF '.*arm.urdf': no links", err), err


@pytest.mark.parametrize("case", list(URDFS))
def test_urdf_with_wrong_numbers_or_physics_is_refused(tmp_path, capfd, case):
    old, new, mass, pattern = URDFS[case]
    if case == "no <robot> root":
        text = URDF.read_text().replace(old, new).replace("</robot>", "</foo>")
        (tmp_path / "arm.urdf").write_text(text)
        study = _urdf(tmp_path, "two_link", "two_link", mass)
        (tmp_path / "arm.urdf").write_text(text)
    else:
        study = _urdf(tmp_path, old, new, mass)
    code = main(["run", str(study), *FAST])
    out = capfd.readouterr()
    lines = out.err.strip().splitlines()
    assert code == 2, out.err
    assert len(lines) == 1, out.err  # no urdfdom "Error:" lines from C++, no library noise
    assert re.search(pattern, lines[0]), lines[0]


def test_inertia_of_a_flexible_link_is_not_checked_in_section_mode(tmp_path, capsys):
    """In mass mode "section" a flexible link's inertial is replaced by its beam's: only finiteness counts."""
    study = _urdf(tmp_path, LINK3_MASS, '<mass value="-2.0"/>', "section")
    code, err = _run(capsys, ["run", study, *FAST])
    assert code == 0, err


def _chain(n: int) -> str:
    links = ['<link name="l0"/>']
    for k in range(1, n + 1):
        links.append(
            f'<joint name="j{k}" type="revolute"><parent link="l{k - 1}"/><child link="l{k}"/>'
            '<origin xyz="0.01 0 0"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="1" velocity="1"/>'
            f'</joint><link name="l{k}"><inertial><mass value="0.1"/>'
            f'<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial></link>'
        )
    return '<robot name="chain">' + "".join(links) + "</robot>"


@pytest.mark.parametrize(
    ("n", "pattern"),
    [
        (1500, r"chain.urdf: the description has 1501 links; flexpin reads at most 1000"),
        (150, r"chain to robot.end_frame has 150 moving joints"),
    ],
)
def test_long_chain_is_refused_before_pinocchio_allocates(tmp_path, capsys, n, pattern):
    (tmp_path / "chain.urdf").write_text(_chain(n))
    study = tmp_path / "chain.toml"
    study.write_text(
        f'[robot]\nurdf = "{(tmp_path / "chain.urdf").as_posix()}"\nend_frame = "l{n}"\n'
        '[trajectory]\nkind = "circle"\ncenter_m = [0.5, 0.0, 0.0]\nradius_m = 0.01\n'
    )
    _refused(capsys, ["run", study], pattern)


def _inp(tmp_path: Path, edit) -> Path:
    lines = INP.read_text().splitlines()
    edit(lines)
    (tmp_path / "M2L.INP").write_text("\n".join(lines) + "\n")
    study = tmp_path / "inp.toml"
    study.write_text(
        (EXAMPLES / "seed_inp.toml")
        .read_text()
        .replace('"../robots/two_link.urdf"', f'"{(ROOT / "robots" / "two_link.urdf").as_posix()}"')
    )
    return study


def _set(k: int, text: str):
    def edit(lines: list[str]) -> None:
        lines[k] = text

    return edit


#: id -> (edit of M2L.INP's lines, pattern).
SEED_FILES = {
    "empty T=": (_set(1, "1, T="), r"M2L.INP:2: expected one time after 'T='"),
    "STEPS 1e400": (_set(0, "1e400, 4"), r"M2L.INP:1: "),
    "INPUTS 1e400": (_set(0, "32, 1e400"), r"M2L.INP:1: "),
    "STEPS nan": (_set(0, "nan, 4"), r"M2L.INP:1: "),
    "STEPS 32.9": (_set(0, "32.9, 4"), r"M2L.INP:1: STEPS must be an integer, found .32.9."),
    "INPUTS 4.5": (_set(0, "32, 4.5"), r"M2L.INP:1: "),
    "STEPS 2": (_set(0, "2, 4"), r"M2L.INP:1: STEPS must lie in 4\.\."),
    "T=nan at step 5": (_set(1 + 4 * 5, "5, T=nan"), r"M2L.INP:22: "),
    "NaN position": (_set(2, "3, nan, 0, -394.784176044"), r"M2L.INP:3: "),
    "inconsistent kinds": (_set(7, "1, 0.49407852804"), r"M2L.INP:7: step 2 has 1 kinematic"),
}


@pytest.mark.parametrize("case", list(SEED_FILES))
def test_seed_file_gaps_name_file_and_line(tmp_path, capsys, case):
    edit, pattern = SEED_FILES[case]
    study = _inp(tmp_path, edit)
    _refused(capsys, ["run", study], pattern)


def test_seed_file_not_utf8_and_bom(tmp_path, capsys):
    study = _inp(tmp_path, lambda lines: None)
    (tmp_path / "M2L.INP").write_bytes(b"\xef\xbb\xbf" + INP.read_bytes())
    code, err = _run(capsys, ["run", study])
    assert code == 0, err
    (tmp_path / "M2L.INP").write_bytes(b"\xff\xfe" + INP.read_bytes())
    _refused(capsys, ["run", study], r"M2L.INP")


def test_memory_estimate_counts_transient_cycles(capsys, monkeypatch):
    monkeypatch.setenv("FLEXPIN_MEMORY_LIMIT_BYTES", str(200 * 2**20))
    _refused(
        capsys,
        ["run", SEED, "--set", "analysis.method='transient'", "--set", "analysis.cycles=100000"],
        r"limit is 0.195 GiB \(FLEXPIN_MEMORY_LIMIT_BYTES\): reduce analysis.cycles \(100000\)",
    )


def test_memory_refusal_names_elements_when_they_drive_it(capsys):
    _refused(capsys, ["run", SEED, "--set", "links.elements=4000"], r"reduce .*links.elements \(link2: 4000")


@pytest.mark.parametrize(
    "assignment",
    [
        "links.elements=150",
        pytest.param("links.elements=300", marks=pytest.mark.slow),
        "joints.stiffness_nm_rad.j3=1e15",
        "joints.stiffness_nm_rad.j3=0.001",
    ],
)
def test_fine_mesh_or_stiff_joint_is_not_a_false_mechanism(capsys, assignment):
    code, err = _run(capsys, ["run", SEED, "--set", assignment, "--set", "trajectory.samples=32"])
    assert "singular" not in err
    if code == 2:  # extreme stiffness ratios cost the solve the digits the equilibrium check needs
        assert "ill-conditioned" in err and "equilibrium residual" in err, err
    else:
        assert code == 0, err


# --- hypothesis: random numbers for every numeric key, random bytes as TOML, URDF and File 1 ---------

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from flexpin.study.ranges import INT_RANGES, RANGES  # noqa: E402

#: The seed study's vector keys and their lengths (the rest are scalars).
VECTORS = {
    "robot.gravity_m_s2": 3,
    "robot.initial_q_rad": 2,
    "trajectory.center_m": 3,
    "trajectory.normal": 3,
    "trajectory.start_direction": 3,
    "payload.com_m": 3,
    "payload.inertia_kg_m2": 6,
}
#: Keys of other trajectory, payload or section kinds than the seed circle's: set with their kind.
KIND = {
    "trajectory.start_m": ["trajectory.kind='line'", "trajectory.end_m=[0.4, 0.2, 0.0]"],
    "trajectory.end_m": ["trajectory.kind='line'", "trajectory.start_m=[0.4, 0.1, 0.0]"],
    "trajectory.points_m": ["trajectory.kind='waypoints'"],
    "trajectory.orientation_rpy_rad": [],
    "payload.force_n": ["payload.kind='constant'"],
    "payload.moment_nm": ["payload.kind='constant'"],
    "payload.com_m": ["payload.mass_kg=1.0"],
    "payload.inertia_kg_m2": ["payload.mass_kg=1.0"],
}
NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -1.0, 1e-300, -1e-300, 1e300, -1e300, 5e-324, 1e308]),
    st.integers(min_value=-(10**400), max_value=10**400),
)
KEYS = sorted(k for k in RANGES if "*" not in k) + [
    "geometry.link_lengths_m.link3",
    "joints.stiffness_nm_rad.j3",
]


def _toml(value: float | int) -> str:
    if isinstance(value, int):
        return str(value)
    if value != value:
        return "nan"
    if value in (float("inf"), float("-inf")):
        return "inf" if value > 0 else "-inf"
    return repr(value)


def _one_run(argv: list[str]) -> int:
    code = main(["run", str(SEED), "--set", "trajectory.samples=8", "--set", "links.elements=2", *argv])
    assert code in (0, 2), argv
    return code


@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
@given(key=st.sampled_from(KEYS), value=NUMBER)
def test_any_number_for_any_key_exits_0_or_2(capsys, key, value):
    text = _toml(value)
    if key in VECTORS:
        text = "[" + ", ".join([text] * VECTORS[key]) + "]"
    elif key == "trajectory.points_m":
        text = f"[[0.4, 0.1, 0.0], [{text}, 0.2, 0.0], [0.3, 0.2, 0.0]]"
    elif key in ("trajectory.start_m", "trajectory.end_m", "payload.force_n", "payload.moment_nm"):
        text = f"[{text}, 0.0, 0.0]"
    elif key == "trajectory.orientation_rpy_rad":
        text = f"[0.0, 0.0, {text}]"
    argv: list[str] = []
    for a in [*KIND.get(key, []), f"{key}={text}"]:
        argv += ["--set", a]
    _one_run(argv)
    capsys.readouterr()


@settings(max_examples=15, deadline=None, suppress_health_check=list(HealthCheck))
@given(key=st.sampled_from(sorted(INT_RANGES)), value=NUMBER)
def test_any_number_for_an_integer_key_exits_0_or_2(capsys, key, value):
    if key == "trajectory.samples" and isinstance(value, int) and value > 8:
        value = min(value, 10**400) if value > 10**9 else 8  # huge: refused; moderate: kept cheap
    if key == "links.elements" and isinstance(value, int) and 2 < value < 10**6:
        value = 2
    if (
        key in ("analysis.steps_per_period", "analysis.cycles")
        and isinstance(value, int)
        and 64 < value < 10**10
    ):
        value = 64
    _one_run(["--set", "analysis.method='transient'", "--set", f"{key}={_toml(value)}"])
    capsys.readouterr()


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.binary(max_size=400) | st.text(max_size=200).map(str.encode))
def test_random_bytes_as_toml_exit_2(tmp_path_factory, capsys, data):
    path = tmp_path_factory.mktemp("toml") / "study.toml"
    path.write_bytes(data)
    code = main(["run", str(path), "--set", "trajectory.samples=8"])
    assert code in (0, 2)
    capsys.readouterr()


def _mutated(base: bytes, data: st.DataObject) -> bytes:
    out = bytearray(base)
    for _ in range(data.draw(st.integers(1, 6))):
        k = data.draw(st.integers(0, len(out) - 1))
        action = data.draw(st.sampled_from(["flip", "cut", "insert"]))
        if action == "flip":
            out[k] = data.draw(st.integers(0, 255))
        elif action == "cut":
            del out[k : k + data.draw(st.integers(1, 40))]
        else:
            out[k:k] = data.draw(st.sampled_from([b"nan", b"-", b"1e400", b"<", b'"', b"\x00", b"9" * 50]))
        if not out:
            break
    return bytes(out)


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_random_bytes_as_urdf_exit_0_or_2(tmp_path_factory, capfd, data):
    folder = tmp_path_factory.mktemp("urdf")
    study = _urdf(folder, "two_link", "two_link", "urdf")
    (folder / "arm.urdf").write_bytes(_mutated(URDF.read_bytes(), data))
    code = main(["run", str(study), "--set", "trajectory.samples=8", "--set", "links.elements=2"])
    out = capfd.readouterr()
    assert code in (0, 2), out.err
    assert len(out.err.strip().splitlines()) <= 1, out.err  # no C++ or library noise


@settings(max_examples=20, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_random_bytes_as_seed_file_exit_0_or_2(tmp_path_factory, capsys, data):
    folder = tmp_path_factory.mktemp("inp")
    study = _inp(folder, lambda lines: None)
    (folder / "M2L.INP").write_bytes(_mutated(INP.read_bytes(), data))
    code = main(["run", str(study), "--set", "links.elements=2"])
    assert code in (0, 2), capsys.readouterr().err
    capsys.readouterr()


@pytest.mark.slow
@settings(max_examples=400, deadline=None, suppress_health_check=list(HealthCheck))
@given(key=st.sampled_from(KEYS), value=NUMBER)
def test_many_numbers_for_any_key_exit_0_or_2(capsys, key, value):
    test_any_number_for_any_key_exits_0_or_2.hypothesis.inner_test(capsys, key, value)


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=list(HealthCheck))
@given(data=st.data())
def test_many_random_urdfs_and_seed_files_exit_0_or_2(tmp_path_factory, capfd, data):
    test_random_bytes_as_urdf_exit_0_or_2.hypothesis.inner_test(tmp_path_factory, capfd, data)
    test_random_bytes_as_seed_file_exit_0_or_2.hypothesis.inner_test(tmp_path_factory, capfd, data)
