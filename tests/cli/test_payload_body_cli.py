"""Bad payload bodies through the CLI: exit 2, one line naming the key, no traceback; a good one runs."""

from __future__ import annotations

import json

import pytest

from flexpin.cli import main
from tests.helpers import EXAMPLES

SEED = EXAMPLES / "seed_circle.toml"
FAST = ["--set", "trajectory.samples=16", "--set", "analysis.method=quasistatic"]


@pytest.mark.parametrize(
    ("setting", "key"),
    [
        ("payload.mass_kg=-2", "payload.mass_kg"),
        ("payload.inertia_kg_m2=[1, 1, 1, 2, 0, 0]", "payload.inertia_kg_m2"),
        ("payload.inertia_kg_m2=[1, 1, 1]", "payload.inertia_kg_m2"),
        ("payload.com_m=[0, 0]", "payload.com_m"),
        ("payload.mass=2", "payload.mass"),
    ],
)
def test_a_bad_payload_body_exits_2_with_one_line_naming_the_key(capsys, setting, key):
    code = main(["run", str(SEED), *FAST, "--set", "payload.mass_kg=1", "--set", setting])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("flexpin: error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    assert key in err


def test_a_payload_body_runs_and_shows_in_the_resolved_study(tmp_path, capsys):
    out = tmp_path / "r.json"
    code = main(["run", str(SEED), *FAST, "--set", "payload.mass_kg=2", "--json", str(out)])
    assert code == 0, capsys.readouterr().err
    study = json.loads(out.read_text())["study"]
    assert study["payload"]["mass_kg"] == 2.0
    assert study["payload"]["inertia_kg_m2"] == [0.0] * 6
