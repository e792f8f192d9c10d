"""The error catalogue (docs/errors.md), driven through the CLI: exit 2, 1-3 lines, no traceback, files kept.

Each case names the stage, the command line (``{study}`` = the seed circle study, ``{tmp}`` = a scratch
folder with the fixture files of :func:`_fixtures`) and a pattern the message must match. docs/errors.md
lists the same cases; ``test_catalogue_documents_every_case`` keeps the two in step.
"""

import os
import re
from pathlib import Path

import pytest

from flexpin.cli import main
from tests.helpers import EXAMPLES, ROOT

SEED = EXAMPLES / "seed_circle.toml"
URDF = ROOT / "src" / "flexpin" / "data" / "two_link.urdf"
RUN = ["run", "{study}"]
JOINT_FILE = ["--set", 'trajectory.kind="joint_file"']
SWEEP = ["sweep", "{study}", "--quiet"]
DESIGN = [
    "design",
    "{study}",
    "--quiet",
    "--set",
    "analysis.method=quasistatic",
    "--set",
    "trajectory.samples=16",
]
AREA = ["--var", "section.area_m2=2e-4:1e-3"]

#: id -> (stage, argv, pattern). The --json/--csv output of every case is a file that must survive.
CASES: dict[str, tuple[str, list[str], str]] = {
    "missing study": ("study file", ["run", "{tmp}/none.toml"], r"study file '.*none.toml' does not exist"),
    "study is a folder": ("study file", ["run", "{tmp}"], r"is a directory, not a file"),
    "study not UTF-8": ("study file", ["run", "{tmp}/binary.toml"], r"binary.toml' is not UTF-8 text"),
    "TOML syntax": (
        "study file",
        ["run", "{tmp}/syntax.toml"],
        r"not valid TOML: .*\(at line 3, column \d+\)",
    ),
    "unknown key": (
        "study file",
        ["run", "{tmp}/typo.toml"],
        r"unknown study key 'trajectory.radius'; did you mean 'trajectory.radius_m'"
        r".*\(in study file '.*typo.toml'\)",
    ),
    "unknown --set key": (
        "study file",
        [*RUN, "--set", "payload.magnitude=3"],
        r"did you mean 'payload.magnitude_n'.*\(from --set payload.magnitude\)",
    ),
    "--set without =": ("study file", [*RUN, "--set", "section.area_m2"], r"--set expects KEY=VALUE"),
    "wrong type": (
        "study file",
        [*RUN, "--set", 'section.area_m2="big"'],
        r"section.area_m2 must be a number",
    ),
    "negative": ("study file", [*RUN, "--set", "section.area_m2=-1e-4"], r"section.area_m2 must be positive"),
    "payload body not a body": (
        "study file",
        [*RUN, "--set", "payload.mass_kg=2", "--set", "payload.inertia_kg_m2=[1, 1, 3, 0, 0, 0]"],
        r"payload.inertia_kg_m2 = .*: principal moment 3 kg m\^2 exceeds the sum of the other two",
    ),
    "zero": (
        "study file",
        [*RUN, "--set", "material.youngs_modulus_pa=0"],
        r"youngs_modulus_pa must be positive",
    ),
    "NaN": (
        "study file",
        [*RUN, "--set", "material.density_kg_m3=nan"],
        r"density_kg_m3 must be finite, got nan",
    ),
    "infinite": ("study file", [*RUN, "--set", "trajectory.speed_cpm=inf"], r"speed_cpm must be finite"),
    "too few samples": (
        "study file",
        [*RUN, "--set", "trajectory.samples=3"],
        r"trajectory.samples must be >= 4",
    ),
    "too much memory": (
        "study file",
        [*RUN, "--set", "trajectory.samples=10000000"],
        r"would need about .* GiB .* reduce trajectory.samples \(10000000\) or links.elements",
    ),
    "too many elements": ("study file", [*RUN, "--set", "links.elements=4000"], r"would need about .* GiB"),
    "missing URDF": (
        "robot",
        [*RUN, "--set", "robot.urdf=nothere.urdf"],
        r"robot.urdf: file .* does not exist",
    ),
    "malformed URDF": (
        "robot",
        ["run", "{tmp}/bad.toml"],
        r"^flexpin: error: malformed URDF '.*bad.urdf': XML error: syntax error: line 1, column 0",
    ),
    "floating base": (
        "robot",
        ["run", "{tmp}/float.toml"],
        r"float.urdf: joint 'float' is 'floating': a floating",
    ),
    "malformed system file": (
        "robot",
        ["run", "{tmp}/sys/seed_sys.toml"],
        r"sys/M2L.SYS:6: element 2 length: '0.3x' is not a number",
    ),
    "system file with a closed loop": (
        "robot",
        ["run", "{tmp}/loop4/seed_sys.toml"],
        r"loop4/M2L.SYS:17: 4 vectors: .*closed loops of other mechanisms are not supported",
    ),
    "closed loop": (
        "robot",
        ["run", "{tmp}/loop.toml"],
        r"loop.urdf: link 'link2' is the child of joints 'j2', "
        r"'jloop': a closed kinematic loop",
    ),
    "unknown link": (
        "robot",
        [*RUN, "--set", 'links.flexible=["link2", "link9"]'],
        r"links.flexible: unknown link 'link9'.*"
        r"the model has: .*link3",
    ),
    "nothing elastic": (
        "robot",
        [*RUN, "--set", "links.flexible=[]"],
        r"no flexible link and no compliant joint on the chain to the end frame",
    ),
    "unknown frame": (
        "robot",
        [*RUN, "--set", "robot.end_frame=tipp"],
        r"robot.end_frame: unknown frame 'tipp' \(did you mean "
        r"'tip'\?\); the model has: .*link3.*tip",
    ),
    "inverted joint limits": (
        "robot",
        [*RUN, "--set", "robot.joint_limits_rad={j2 = [1, -1]}"],
        r"robot.joint_limits_rad.j2 must be \[lower, upper\] with lower < upper, got \[1, -1\]",
    ),
    "unknown joint in limits": (
        "robot",
        [*RUN, "--set", "robot.joint_limits_rad={j9 = [-1, 1]}"],
        r"robot.joint_limits_rad.j9: unknown joint 'j9' \(did you mean 'j3'\?\)",
    ),
    "pose angles": (
        "robot",
        ["pose", "{study}", "--q", "0,0,0"],
        r"--q has 3 values, the arm has 2 moving joints",
    ),
    "end frame upstream": (
        "robot",
        [*RUN, "--set", "robot.end_frame=link2"],
        r"robot.end_frame 'link2' .*not "
        r"downstream of the flexible link 'link3'",
    ),
    "move marched as a cycle": (
        "path",
        ["run", str(EXAMPLES / "seed_move.toml"), "--set", 'analysis.method="periodic"'],
        r"analysis.method = 'periodic': a 'joint' motion starts and ends at rest, it is not a cycle",
    ),
    "joint file time repeats": (
        "path",
        ["run", str(EXAMPLES / "seed_move.toml"), *JOINT_FILE, "--set", 'trajectory.file="{tmp}/repeat.csv"'],
        r"trajectory.file .*repeat.csv, line 4: column 't_s': 0.1 repeats the previous time 0.1",
    ),
    "joint file unknown joint": (
        "path",
        ["run", str(EXAMPLES / "seed_move.toml"), *JOINT_FILE, "--set", 'trajectory.file="{tmp}/other.csv"'],
        r"trajectory.file .*other.csv: column 'elbow' names no moving joint of the arm \(joints: j2, j3\)",
    ),
    "unreachable": (
        "path",
        [*RUN, "--set", "trajectory.radius_m=0.5"],
        r"sample 0: point \(0.896, 0.059, 0\) m "
        r"is out of reach: it lies 0.8979\d* m from the base .*, beyond the arm's reach "
        r"\(outside the reach \[0.1, 0.7\] m",
    ),
    "off the plane": (
        "path",
        [*RUN, "--set", "trajectory.center_m=[0.396, 0.059, 0.1]"],
        r"sample 0: point \(0.496, 0.059, 0.1\) m is 0.1 m off the plane of the planar arm \(the plane "
        r"through \(0, 0, 0\) m with normal \(0, 0, 1\)\)",
    ),
    "IK not converging": (
        "path",
        [*RUN, "--set", "ik.max_iterations=1", "--set", "ik.min_iterations=0"],
        r"sample 0: Newton.* did not reach point .* raise ik.max_iterations",
    ),
    "singular path": (
        "path",
        [*RUN, "--set", "trajectory.center_m=[0.35, 0.0, 0.0]", "--set", "trajectory.radius_m=0.35"],
        r"sample \d+: .*singular configuration",
    ),
    "buckled links": (
        "path",
        [*RUN, "--set", "analysis.geometric_stiffness=true", "--set", "section.area_m2=1e-6"],
        r"sample 0: with analysis.geometric_stiffness the stiffness is not positive definite: .*buckling "
        r"load of the arm \(link2 carries [\d.]+ N of compression\)",
    ),
    "inverted range": ("sweep", [*SWEEP, "--vary", "section.area_m2=2e-4:1e-4:3"], r"inverted range"),
    "empty range": ("sweep", [*SWEEP, "--vary", "section.area_m2=1e-4:1e-4:3"], r"empty range"),
    "--vary without =": ("sweep", [*SWEEP, "--vary", "section.area_m2"], r"expected KEY=START:STOP:COUNT"),
    "missing output folder": (
        "output",
        [*RUN, "--json", "{tmp}/no/such/r.json"],  # one missing level is created, two are refused
        r"output directory '.*/no'.* "
        r"does not exist",
    ),
    "output is a folder": ("output", [*RUN, "--json", "{tmp}"], r"is a directory; give a file name"),
    "plots folder missing": ("output", [*RUN, "--plots", "{tmp}/no/figs"], r"does not exist"),
    "unwritable output": ("output", [*RUN, "--json", "{tmp}/r.json"], r"is not writable"),
    "output is a FIFO": (
        "output",
        [*RUN, "--json", "{tmp}/fifo"],
        r"is a FIFO \(named pipe\), not a regular",
    ),
    "output is a symbolic link": (
        "output",
        [*RUN, "--json", "{tmp}/link.json"],
        r"is a symbolic link, not a",
    ),
    "output is a device": ("output", [*RUN, "--json", "/dev/null"], r"'/dev/null' is a character device"),
    "output is the study": ("output", [*RUN, "--json", "{study}"], r"is one of the command's input files"),
    "output is the URDF": (
        "output",
        [*RUN, "--json", str(ROOT / "robots" / "two_link.urdf")],
        r"is one of the command's input files",
    ),
    "output name too long": (
        "output",
        [*RUN, "--json", "{tmp}/" + "n" * 300],
        r"has 300 bytes, more than the file system's limit of 255",
    ),
    "plot name is a folder": ("output", [*RUN, "--plots", "{tmp}/figs"], r"figs/links.png' is a directory"),
    "misspelt --vary key": (
        "sweep",
        [*SWEEP, "--vary", "section.aera_m2=1e-4:2e-4:2"],
        r"--vary section.aera_m2: .*did you mean 'area_m2'",
    ),
    "non-whole integer step": (
        "sweep",
        [*SWEEP, "--vary", "trajectory.samples=16:24:4"],
        r"--vary trajectory.samples: the key takes integers",
    ),
    "grid too large": (
        "sweep",
        [*SWEEP, "--vary", "section.area_m2=1e-4:2e-4:1000", "--vary", "material.density_kg_m3=1:2:10000"],
        r"has 10000000 points, more than the 1000000",
    ),
    "every point failed": (
        "sweep",
        [*SWEEP, "--workers", "1", "--vary", "section.area_m2=-2:-1:2"],
        r"every one of the 2 points failed, nothing was written",
    ),
    "bad scheduler": (
        "sweep",
        [*SWEEP, "--scheduler", "localhost"],
        r"--scheduler 'localhost': give 'local'",
    ),
    "no workers": ("sweep", [*SWEEP, "--workers", "0"], r"--workers must be >= 1"),
    "--var without a range": (
        "design",
        [*DESIGN, "--var", "section.area_m2"],
        r"--var 'section.area_m2': expected KEY=LO:HI",
    ),
    "--limit without <= or >=": (
        "design",
        [*DESIGN, *AREA, "--limit", "max_abs_deviation_m=1"],
        r"--limit 'max_abs_deviation_m=1': expected METRIC<=VALUE or METRIC>=VALUE",
    ),
    "unknown limit metric": (
        "design",
        [*DESIGN, *AREA, "--limit", "deviation<=1"],
        r"--limit deviation: unknown metric",
    ),
    "infeasible limits": (
        "design",
        [*DESIGN, *AREA, "--limit", "max_abs_deviation_m<=1e-4", "--max-analyses", "12"],
        r"--limit max_abs_deviation_m<=0.0001: no design in the box meets it; the best max_abs_deviation_m "
        r"found is",
    ),
    "export sample out of range": (
        "export",
        ["export", "{study}", "--sample", "32", "--out", "{tmp}/keep"],
        r"--sample must be an integer in \[0, 31\] \(the output samples\), got 32",
    ),
    "export of joint springs": (
        "export",
        ["export", "{study}", "--set", "joints.stiffness_nm_rad.j3=5e3", "--out", "{tmp}/keep"],
        r"export: joint springs .* are not exported",
    ),
}


def _urdf_study(tmp: Path, name: str, urdf_text: str) -> None:
    (tmp / f"{name}.urdf").write_text(urdf_text)
    text = SEED.read_text().replace('"../robots/two_link.urdf"', f'"{name}.urdf"')
    (tmp / f"{name}.toml").write_text(text)


def _fixtures(tmp: Path) -> None:
    (tmp / "binary.toml").write_bytes(b'[robot]\nurdf = "\xff\xfe"\n')
    (tmp / "syntax.toml").write_text('[robot]\nurdf = "a.urdf"\nend_frame "tip"\n')
    seed = SEED.read_text().replace(
        "../robots/two_link.urdf", str((SEED.parent / "../robots/two_link.urdf").resolve())
    )
    (tmp / "typo.toml").write_text(seed.replace("radius_m = 0.1", "radius = 0.1"))
    urdf = URDF.read_text()
    _urdf_study(tmp, "bad", "this is not a robot description")
    world = (
        '<link name="world"/><joint name="float" type="floating"><parent link="world"/><child link="base"/>'
    )
    _urdf_study(tmp, "float", urdf.replace('<link name="base">', world + '</joint>\n<link name="base">', 1))
    loop = (
        '<joint name="jloop" type="revolute"><parent link="link3"/><child link="link2"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>'
    )
    _urdf_study(tmp, "loop", urdf.replace("</robot>", loop))
    system = (EXAMPLES / "M2L.SYS").read_text()
    four_bar = system.replace("3 VECTORS\n", "4 VECTORS\n+, P, LL4, TH4\n")
    for folder, text in (("sys", system.replace("0.3, 0.15", "0.3x, 0.15")), ("loop4", four_bar)):
        (tmp / folder).mkdir()
        (tmp / folder / "M2L.SYS").write_text(text)
        for name in ("seed_sys.toml", "M2L.INP"):
            (tmp / folder / name).write_bytes((EXAMPLES / name).read_bytes())
    os.mkfifo(tmp / "fifo")
    (tmp / "target.json").write_text("{}")
    (tmp / "link.json").symlink_to(tmp / "target.json")
    (tmp / "figs" / "links.png").mkdir(parents=True)
    (tmp / "repeat.csv").write_text("t_s,j2,j3\n0,1.05,4.71\n0.1,1.1,4.7\n0.1,1.2,4.6\n")
    (tmp / "other.csv").write_text("t_s,j2,elbow\n0,1.05,4.71\n0.1,1.1,4.7\n")


def _argv(argv: list[str], tmp: Path) -> list[str]:
    return [a.replace("{study}", str(SEED)).replace("{tmp}", str(tmp)) for a in argv]


def _check_user_error(code: int, err: str, pattern: str) -> None:
    assert code == 2, err
    assert err.startswith("flexpin: error: "), err
    assert 1 <= err.count("\n") <= 3 and err.endswith("\n"), err
    assert "Traceback" not in err
    assert re.search(pattern, err), err


@pytest.mark.parametrize("name", list(CASES))
def test_user_error_exit_2_one_line_file_kept(name, tmp_path, capsys, monkeypatch):
    stage, argv, pattern = CASES[name]
    _fixtures(tmp_path)
    if name == "unwritable output":
        monkeypatch.setattr(os, "access", lambda *a, **k: False)
    keep = tmp_path / "keep"
    keep.mkdir()
    kept = {keep / "r.json": b'{"old": 1}\n', keep / "r.csv": b"a,b\n1,2\n"}
    for path, content in kept.items():
        path.write_bytes(content)
    args = _argv(argv, tmp_path)
    if "--json" not in args and args[0] != "export":  # export writes into --out (the kept folder)
        args += ["--json", str(keep / "r.json")]
    if args[0] == "sweep" and "--vary" not in args:
        args += ["--vary", "section.area_m2=1e-4:2e-4:2"]
    if args[0] == "sweep":
        args += ["--csv", str(keep / "r.csv")]
    code = main(args)
    _check_user_error(code, capsys.readouterr().err, pattern)
    for path, content in kept.items():
        assert path.read_bytes() == content
    assert sorted(p.name for p in keep.iterdir()) == ["r.csv", "r.json"]  # no temporary file left


@pytest.mark.skipif(os.geteuid() == 0, reason="the superuser reads any file")
def test_unreadable_study(tmp_path, capsys):
    study = tmp_path / "s.toml"
    study.write_text(SEED.read_text())
    study.chmod(0)
    _check_user_error(main(["run", str(study)]), capsys.readouterr().err, r"cannot be read")


def test_internal_error_exit_1_traceback_only_with_debug(monkeypatch, capsys):
    import flexpin.cli

    def broken(study, *args, **kwargs):
        raise ValueError("a bug\nover two lines")

    monkeypatch.setattr(flexpin.cli, "analyze", broken)
    assert main(["run"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert "flexpin: internal error: ValueError: a bug over two lines" in err and "--debug" in err
    assert main(["run", "--debug"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" in err and "ValueError: a bug" in err


def test_catalogue_documents_every_case():
    doc = (ROOT / "docs" / "errors.md").read_text()
    missing = [name for name in CASES if f"| {name} |" not in doc]
    assert not missing, f"docs/errors.md lacks {missing}"
