"""The seed's system file (File 2, M2L.SYS): the paper's own pair of files reproduces the circle study;
every malformed line is refused with its line number and field."""

import shutil

import numpy as np
import pinocchio as pin
import pytest

import flexpin
from flexpin.errors import StudyError
from flexpin.study.seed_sys import parse_seed_sys, sys_urdf
from tests.helpers import EXAMPLES

SYS = (EXAMPLES / "M2L.SYS").read_text()


def test_the_papers_files_give_the_circle_study():
    pair = flexpin.analyze(flexpin.load_study(EXAMPLES / "seed_sys.toml"))
    circle = flexpin.analyze(flexpin.load_study(EXAMPLES / "seed_circle.toml"))
    np.testing.assert_allclose(
        pair.deviation_m, circle.deviation_m, rtol=0, atol=1e-9 * circle.max_abs_deviation_m
    )
    np.testing.assert_allclose(pair.tau_nm, circle.tau_nm, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(pair.arm_frequencies_hz, circle.arm_frequencies_hz, rtol=1e-9)
    assert pair.study["ik"] == {"tolerance_rad": 0.001, "min_iterations": 5, "max_iterations": 20}
    assert pair.study["robot"]["initial_q_rad"] == pytest.approx([1.047, 4.703])


def test_the_system_file_read():
    system = parse_seed_sys(SYS, "M2L.SYS")
    assert (system.input_name, system.output_name) == ("M2L.INP", "M2L.OUT")
    assert [(k.element, k.length_m, k.com_m, k.mass_kg, k.inertia_kg_m2) for k in system.links] == [
        (2, 0.3, 0.15, 1.5, 0.01125),
        (3, 0.4, 0.20, 2.0, 0.02667),
    ]
    assert (system.min_iterations, system.max_iterations) == (5, 20)
    assert system.initial_angles_rad == (1.047, 5.75) and system.tolerances_rad == (0.001, 0.001)
    assert system.force_inputs == ("FBX", "FBY")
    model = pin.buildModelFromXML(sys_urdf(system))
    data = model.createData()
    q = np.array(system.initial_q_rad)
    pin.framesForwardKinematics(model, data, q)
    tip = data.oMf[model.getFrameId("tip")].translation
    th2, th3 = system.initial_angles_rad
    np.testing.assert_allclose(
        tip[:2], [0.3 * np.cos(th2) + 0.4 * np.cos(th3), 0.3 * np.sin(th2) + 0.4 * np.sin(th3)]
    )
    assert model.inertias[2].mass == 2.0 and model.inertias[2].lever[0] == pytest.approx(0.2)
    assert model.inertias[2].inertia[2, 2] == pytest.approx(0.02667)


BAD = [
    (
        "EL. 2, LINK, 0.3, 0.15, 1.5, 0.01125",
        "EL. 2, LINK, 0.3x, 0.15, 1.5, 0.01125",
        r":6: element 2 length: '0.3x' is not a number",
    ),
    (
        "EL. 3, LINK, 0.4, 0.20, 2.0, 0.02667",
        "EL. 3, LINK, 0.4, 0.20, -2.0, 0.02667",
        r":7: element 3 mass must be positive",
    ),
    (
        "EL. 3, LINK, 0.4, 0.20, 2.0, 0.02667",
        "EL. 3, LINK, 0.4, 0.20, 2.0",
        r":7: element 3 .*expected 6 comma-separated fields, got 5",
    ),
    ("EL. 3, LINK", "EL. 3, SLIDER", r":7: element 3: only LINK elements are supported"),
    ("0 SL VALUES", "1 SL VALUES", r":9: 1 SL VALUES: constant distances and angles are not supported"),
    ("1 VECTOR POLYGON", "2 VECTOR POLYGONS", r":16: 2 vector polygons: a serial arm has one loop"),
    (
        "3 VECTORS\n+, P, LL2, TH2\n+, P, LL3, TH3\n-, C, RBX, RBY",
        "4 VECTORS\n+, P, LL2, TH2\n+, P, LL3, TH3\n-, P, LL4, TH4\n-, C, RBX, RBY",
        r":17: 4 vectors: .*closed loops of other mechanisms are not supported",
    ),
    (
        "+, P, LL3, TH3",
        "+, P, LL3, TH4",
        r":19: vector '\+, P, LL3, TH4': expected \+, P, LL3, TH3: the polygon must be the end-point loop",
    ),
    ("5, 20", "5, twenty", r":22: NITER2: 'twenty' is not a number"),
    ("5, 20", "20, 5", r":22: NITER2 \(5\) must be >= NITER1 \(20\)"),
    ("5.75, 0.001", "5.75, 0", r":24: TH3 tolerance must be positive"),
    ("+, P, LG3, TH3", "+, P, LG2, TH3", r":30: element 3 centre of mass: expected \+, P, LG3, TH3"),
    ("2, 3, RJ, LL2, 0", "2, 3, PJ, LL2, 0", r":34: joint type 'PJ': only revolute joints"),
    ("2, 3, RJ, LL2, 0", "2, 3, RJ, LG2, 0", r":34: joint 2-3: expected at LL2 on element 2"),
    (
        "EL. 3, FBY, 1.57, LL3",
        "EL. 3, FBY, 1.57, LG3",
        r":42: external force 'FBY': flexpin takes forces at the end point only",
    ),
    (
        "EL. 3, FBY, 1.57, LL3",
        "EL. 3, FBY, 3.14, LL3",
        r":42: external force FBY: force input 2 is the payload's y component",
    ),
    ("FBX,FBY", "FBX,FBZ", r":45: force input 'FBZ' is none of the external forces"),
    ("2 EXTERNAL FORCES", "2 EXTERNAL FORCEZ", r":40: expected 'N EXTERNAL FORCE', got '2 EXTERNAL FORCEZ'"),
    (
        "2 FORCE/ TORQUE INPUTS\nFBX,FBY",
        "",
        r":42: the file ends where 'N FORCE/ \?TORQUE INPUT' was expected|the file ends",
    ),
]


@pytest.mark.parametrize("old, new, pattern", BAD, ids=[b[2][:40] for b in BAD])
def test_bad_system_file_names_line_and_field(tmp_path, old, new, pattern):
    assert old in SYS
    for name in ("seed_sys.toml", "M2L.INP"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    (tmp_path / "M2L.SYS").write_text(SYS.replace(old, new, 1))
    with pytest.raises(StudyError, match=r"M2L.SYS" + pattern) as err:
        flexpin.load_study(tmp_path / "seed_sys.toml")
    assert "\n" not in str(err.value) and "seed_sys.toml" in str(err.value)


def test_system_file_not_utf8(tmp_path):
    for name in ("seed_sys.toml", "M2L.INP"):
        shutil.copy(EXAMPLES / name, tmp_path / name)
    (tmp_path / "M2L.SYS").write_bytes(b"\xff\xfe" + SYS.encode())
    with pytest.raises(StudyError, match="system file .*M2L.SYS' is not UTF-8 text"):
        flexpin.load_study(tmp_path / "seed_sys.toml")
