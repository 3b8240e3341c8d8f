"""``showlab grade``: two scripts give a report folder each and one CSV; bad input exits 2."""

from __future__ import annotations

import csv
import json
import shutil

from planner.recording import Recording
from server.cli import main
from tests.grading.conftest import ASSIGNMENTS, needs_bwrap


@needs_bwrap
def test_grade_two_scripts_writes_reports_and_a_csv(tmp_path, monkeypatch, capsys):
    folder = ASSIGNMENTS / "crossing_swap"
    good, bad = tmp_path / "alice.py", tmp_path / "bob.py"
    shutil.copy(folder / "solution.py", good)
    shutil.copy(folder / "starter.py", bad)
    monkeypatch.chdir(ASSIGNMENTS.parent)  # the slug resolves under ./assignments
    out = tmp_path / "grades"
    assert main(["grade", "crossing_swap", str(good), str(bad), "--out", str(out),
                 "--mode", "bubblewrap"]) == 0

    rows = list(csv.DictReader((out / "grades.csv").open()))
    assert [(r["script"], float(r["score"]), r["max_score"]) for r in rows] == [
        ("alice.py", 100.0, "100"), ("bob.py", float(rows[1]["score"]), "100")]
    assert float(rows[1]["score"]) < 100 and float(rows[1]["safe"]) == 0.0
    assert list(rows[0])[3:] == ["safe", "no-collisions", "row-a", "row-b", "efficient",
                                 "landed", "script-ok"]
    for name, row in (("alice", rows[0]), ("bob", rows[1])):
        result = json.loads((out / name / "grade.json").read_text())
        assert round(result["score"], 2) == float(row["score"])
        assert result["assignment"] == "crossing_swap"
        assert [s["name"] for s in result["scenarios"]] == ["calm", "slow-link"]
        for s in result["scenarios"]:
            report = json.loads((out / name / s["name"] / "report.json").read_text())
            recording = Recording.load(out / name / s["name"] / "recording.npz")
            assert report["drones"] == recording.n_drones == 8
            assert recording.meta["scenario"] == s["name"]
    table = capsys.readouterr().out
    assert "alice.py" in table and "bob.py" in table and "script-ok" in table


def test_bad_input_exits_2_and_says_why(tmp_path, capsys):
    script = tmp_path / "s.py"
    script.write_text("pass\n")
    assert main(["grade", str(tmp_path / "none"), str(script), "--out", str(tmp_path)]) == 2
    assert "cannot be read" in capsys.readouterr().err
    folder = ASSIGNMENTS / "lit_shape"
    assert main(["grade", str(folder), str(tmp_path / "missing.py"), "--out",
                 str(tmp_path)]) == 2
    assert "no such script" in capsys.readouterr().err
    broken = tmp_path / "broken"
    shutil.copytree(folder, broken)
    (broken / "assignment.yaml").write_text("title: x\ndrones: 0\n")
    assert main(["grade", str(broken), str(script), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "assignment.yaml:2: drones: Input should be greater than or equal to 1" in err
    assert not (tmp_path / "o").exists()
