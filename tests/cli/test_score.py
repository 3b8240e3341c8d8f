"""``showlab score``: the report beside the recording (never replacing the run's own), the
options, the exit status (passed or not) and one-line errors; bare ``showlab``, its help and
a closed stdout."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from planner.report import Report
from server.cli import main as showlab
from tests.planner.test_report import crossing_show

ROOT = Path(__file__).resolve().parents[2]


def safe_show(path: Path) -> Path:
    """The crossing show without its collision and its near miss: every pair stays apart."""
    recording = crossing_show()
    recording.pos[:, 1, 2] += 10.0
    recording.pos[:, 3, 1] = 50.0
    recording.state[:] = recording.state[0]
    recording.events = []
    return recording.save(path)


def test_score_writes_report_beside_the_recording_and_exits_1_when_the_show_fails(
        tmp_path, capsys):
    path = crossing_show().save(tmp_path / "show.npz")
    assert showlab(["score", str(path)]) == 1
    out = capsys.readouterr().out
    assert "collisions: 1" in out and "max P_coll" in out
    report = Report.model_validate_json((tmp_path / "report.json").read_text())
    assert report.collisions == 1 and report.drones == 4 and not report.p_coll_ok


def test_score_of_a_safe_show_exits_0(tmp_path):
    assert showlab(["score", str(safe_show(tmp_path / "show.npz"))]) == 0
    assert Report.model_validate_json((tmp_path / "report.json").read_text()).p_coll_ok


def test_a_rescore_never_replaces_the_runs_report_unless_asked(tmp_path, capsys):
    path = safe_show(tmp_path / "recording.npz")
    run_report = tmp_path / "report.json"
    run_report.write_text("the run's own report")
    assert showlab(["score", str(path), "--d-safe", "1.2"]) == 0
    assert showlab(["score", str(path), "--d-safe", "1.3"]) == 0
    assert run_report.read_text() == "the run's own report"
    second, third = (Report.model_validate_json((tmp_path / f"report-{n}.json").read_text())
                     for n in (2, 3))
    assert (second.params.d_safe_m, third.params.d_safe_m) == (1.2, 1.3)
    assert "report-3.json" in capsys.readouterr().out
    assert showlab(["score", str(path), "--overwrite"]) == 0
    assert Report.model_validate_json(run_report.read_text()).params.d_safe_m == 1.0
    assert not (tmp_path / "report-4.json").exists()


def test_score_options_override_the_parameters(tmp_path):
    path = crossing_show().save(tmp_path / "show.npz")
    out = tmp_path / "elsewhere.json"
    assert showlab(["score", str(path), "--d-safe", "0.5", "--sigma", "0.05", "--epsilon",
                    "1e-6", "--warning", "1.0", "--radius", "0.1", "--out", str(out)]) == 1
    params = Report.model_validate_json(out.read_text()).params
    assert (params.d_safe_m, params.sigma_m, params.epsilon, params.warning_distance_m,
            params.drone_radius_m) == (0.5, 0.05, 1e-6, 1.0, 0.1)
    assert not (tmp_path / "report.json").exists()
    assert Report.model_validate_json(out.read_text()).hotspots_total == 2


@pytest.mark.parametrize(("args", "message"), [
    (["missing.npz"], "no such recording"),
    (["bad.npz"], "not a Showlab recording"),
    (["show.npz", "--d-safe", "-1"], "--d-safe"),
    (["show.npz", "--epsilon", "2"], "--epsilon"),
    (["show.npz", "--out", "nowhere/report.json"], "does not exist"),
    (["show.npz", "--out", "r.json", "--overwrite"], "not both"),
])
def test_score_errors_are_one_line_without_a_report(tmp_path, capsys, monkeypatch, args,
                                                    message):
    monkeypatch.chdir(tmp_path)
    crossing_show().save(tmp_path / "show.npz")
    (tmp_path / "bad.npz").write_text("not a recording")
    assert showlab(["score", *args]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "report.json").exists() and not (tmp_path / "r.json").exists()


def program(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "server.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=120)


#: The commands whose ``--help`` must read as plain text (no reST markup from docstrings).
HELPED = ("run", "score", "view", "plan", "formation", "export")


@pytest.mark.parametrize("command", HELPED)
def test_each_commands_help_is_plain_text(command, capsys):
    with pytest.raises(SystemExit) as done:
        showlab([command, "--help"])
    assert done.value.code == 0
    text = capsys.readouterr().out
    assert text.startswith("usage: showlab " + command)
    assert "``" not in text and ":func:" not in text, (command, text)


@pytest.mark.slow  # starts showlab as a program, four times
def test_showlab_as_a_program_bare_version_help_and_score(tmp_path):
    """As a program (``python -m server.cli``); every command's help text in-process above,
    one here through the program."""
    bare = program()
    assert bare.returncode == 0 and "usage: showlab" in bare.stdout
    assert all(name in bare.stdout for name in ("run", "score", "view", "plan", "export"))
    version = program("--version")
    assert version.returncode == 0 and version.stdout.startswith("showlab 0.")
    helped = program("run", "--help")
    assert helped.returncode == 0 and helped.stdout.startswith("usage: showlab run")
    scored = program("score", str(crossing_show().save(tmp_path / "show.npz")))
    assert scored.returncode == 1, scored.stderr
    assert "closest approach" in scored.stdout and (tmp_path / "report.json").is_file()


@pytest.mark.slow  # starts showlab as a program, which imports the scorer
def test_a_reader_that_goes_away_stops_showlab_quietly(tmp_path):
    path = crossing_show().save(tmp_path / "show.npz")
    process = subprocess.Popen([sys.executable, "-m", "server.cli", "score", str(path)],
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    process.stdout.close()  # like `showlab score ... | head -0`: nobody reads the summary
    _, err = process.communicate(timeout=120)
    assert process.returncode == 141 and b"Traceback" not in err, err.decode()
