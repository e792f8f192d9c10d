"""``flexpin resonance``: the Campbell PNG and the resonance file written together; bad ``--speeds``
refused with one line naming the flag, before any analysis, nothing written."""

import json

import pytest

import flexpin.resonance_map
from flexpin.cli import main
from tests.helpers import EXAMPLES

STUDY = EXAMPLES / "seed_circle.toml"
FAST = ["--set", "analysis.in_plane_only=true", "--set", "trajectory.samples=16", "--quiet"]


def test_resonance_writes_the_png_and_the_json(tmp_path, capsys):
    png, out = tmp_path / "campbell.png", tmp_path / "r.json"
    args = ["resonance", str(STUDY), *FAST, "--speeds", "2500:4500:3", "--out", str(png), "--json", str(out)]
    assert main(args) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = json.loads(out.read_text())
    assert data["schema"] == "flexpin.resonance/1"
    assert data["speeds_cpm"] == [2500.0, 3500.0, 4500.0]
    bands = data["frequency_bands_hz"]
    assert len(bands) == 3 and all(len(b) == 6 and all(lo <= hi for lo, hi in b) for b in bands)
    assert len(data["max_abs_deflection_m"]) == 3 and all(e > 0 for e in data["max_abs_deflection_m"])
    first = [c for c in data["crossings"] if c["mode"] == 1]
    assert [c["harmonic"] for c in first] == [1] and first[0]["load_share"] > 0.8
    assert set(first[0]) >= {"speed_cpm", "harmonic", "mode", "load_share"}
    assert 60.0 * bands[0][0][0] == pytest.approx(first[0]["speed_range_cpm"][0])
    text = capsys.readouterr().out
    assert "crossing: harmonic 1" in text and "largest end-point error" in text


def test_resonance_json_to_stdout(capfd):
    assert main(["resonance", *FAST, "--speeds", "3000:3500:2", "--json", "-"]) == 0
    captured = capfd.readouterr()
    assert json.loads(captured.out)["schema"] == "flexpin.resonance/1"
    assert "flexpin resonance:" in captured.err


@pytest.mark.parametrize(
    "speeds, words",
    [
        ("3000:2000:5", "LO must be below HI"),
        ("=-5:2000:5", "positive"),
        ("1000:2000:1", "N must be a whole number >= 2"),
        ("fast:2000:3", "must be numbers"),
        ("1000:2000", "expected LO:HI:N"),
    ],
)
def test_bad_speeds_are_refused_naming_the_flag(speeds, words, tmp_path, monkeypatch, capsys):
    def analyze(*args, **kwargs):
        raise AssertionError("an analysis ran before --speeds was checked")

    monkeypatch.setattr(flexpin.resonance_map, "analyze", analyze)
    old = tmp_path / "r.json"
    old.write_text("old")
    flag = ["--speeds" + speeds] if speeds.startswith("=") else ["--speeds", speeds]
    code = main(["resonance", str(STUDY), *FAST, *flag, "--json", str(old), "--out", str(tmp_path / "c.png")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("flexpin: error: --speeds: ") and err.count("\n") == 1 and words in err, err
    assert old.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["r.json"]


def test_a_trajectory_file_has_no_speed_to_vary(tmp_path, capsys):
    code = main(["resonance", str(EXAMPLES / "seed_inp.toml"), "--quiet", "--speeds", "500:600:2"])
    err = capsys.readouterr().err
    assert code == 2 and "--speeds: the study's speed cannot be varied" in err, err
