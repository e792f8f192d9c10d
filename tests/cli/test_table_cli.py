"""flexpin run --table: the seed program's table as CSV, one row per output sample, units in the header."""

import csv

from flexpin.cli import main


def test_run_table_writes_csv(tmp_path, capsys):
    out = tmp_path / "out.csv"
    assert main(["run", "--table", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    rows = list(csv.reader(out.read_text().splitlines()))
    assert rows[0][:2] == ["time [s]", "link2 theta [rad]"] and len(rows) == 33
    assert all(len(r) == len(rows[0]) for r in rows)
    first = dict(zip(rows[0], map(float, rows[1]), strict=True))
    assert abs(first["link2 theta [rad]"] - 1.047) < 1e-3 and abs(first["link3 theta [rad]"] - 5.75) < 1e-2


def test_run_table_to_stdout(capsys):
    assert main(["run", "--table", "-"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("time [s],") and out.count("\n") == 33


def test_run_table_bad_folder(tmp_path, capsys):
    assert main(["run", "--table", str(tmp_path / "no" / "t.csv")]) == 2
    assert "--table" in capsys.readouterr().err
