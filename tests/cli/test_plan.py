"""``showlab plan A B``: a default that passes its scoring, --keep honoured, failures said,
and one flight in every file the plan writes."""

from __future__ import annotations

import json
import re
import zipfile

import numpy as np
import pytest

from planner.io import import_skybrush_csv
from planner.recording import Recording
from planner.trajectories import Plan
from server.cli import main


@pytest.fixture(scope="module")
def formations(tmp_path_factory):
    """The README's 16-drone grid and ring (default spacing, 2 m), and a wider pair."""
    folder = tmp_path_factory.mktemp("formations")
    for kind, extra in (("grid", []), ("ring", []), ("grid", ["--spacing", "2.4"]),
                        ("ring", ["--spacing", "2.4"])):
        name = kind + ("_wide" if extra else "")
        assert main(["formation", kind, "--drones", "16", *extra,
                     "--out", str(folder / f"{name}.json")]) == 0
    return folder


def _plan(formations, out, *options):
    return main(["plan", str(formations / "grid.json"), str(formations / "ring.json"),
                 "--out", str(out), *options])


def test_the_default_plan_passes_its_own_scoring(formations, tmp_path, capsys):
    assert _plan(formations, tmp_path / "p") == 0
    report = json.loads((tmp_path / "p" / "report.json").read_text())
    assert report["p_coll_ok"] and report["collisions"] == 0
    assert report["min_separation_m"] >= 1.644
    printed = capsys.readouterr().out
    assert "to ring: spread" in printed and "capt: drones" in printed  # which, and why


def test_a_plan_that_fails_its_scoring_exits_1_naming_what_to_change(formations, tmp_path,
                                                                     capsys):
    assert _plan(formations, tmp_path / "p", "--keep", "1.2") == 1
    err = capsys.readouterr().err
    assert "fails its scoring" in err and "--keep 1.2 is below the 1.64 m" in err
    assert (tmp_path / "p" / "report.json").is_file()  # written, to look at


def test_capt_refuses_a_keep_it_cannot_honour(formations, tmp_path, capsys):
    assert _plan(formations, tmp_path / "a", "--method", "capt") == 1
    err = capsys.readouterr().err
    assert "1.414 m apart" in err and "2.33 m apart" in err and not (tmp_path / "a").exists()
    wide = ["plan", str(formations / "grid_wide.json"), str(formations / "ring_wide.json"),
            "--method", "capt"]
    assert main([*wide, "--out", str(tmp_path / "b")]) == 0
    assert main([*wide, "--keep", "1.9", "--out", str(tmp_path / "c")]) == 1
    assert "must keep 1.900 m" in capsys.readouterr().err


def test_keep_is_honoured_by_the_default(formations, tmp_path):
    assert _plan(formations, tmp_path / "p", "--keep", "1.9") == 0
    report = json.loads((tmp_path / "p" / "report.json").read_text())
    assert report["min_separation_m"] >= 1.9


def test_every_file_describes_one_flight(formations, tmp_path, capsys):
    out = tmp_path / "p"
    assert _plan(formations, out) == 0
    printed = capsys.readouterr().out
    plan = Plan.load(out / "plan.json")
    rec = Recording.load(out / "recording.npz")
    report = json.loads((out / "report.json").read_text())
    script = (out / "show.py").read_text()
    assert main(["export", str(out / "plan.json"), "--format", "skybrush-csv",
                 "--out", str(tmp_path / "show.zip")]) == 0
    exported = import_skybrush_csv(tmp_path / "show.zip")
    duration = plan.duration_s
    assert rec.duration_s == pytest.approx(duration)
    assert report["duration_s"] == pytest.approx(duration)
    assert exported.duration_s == pytest.approx(duration, abs=1e-3)
    assert f"{duration:.1f} s from takeoff to touchdown" in printed
    assert f"{duration:.1f} s planned" in script
    # The flight starts and ends on the simulator's home grid, in every file.
    from server.sim.config import EngineConfig

    home = EngineConfig(n_drones=16).home_positions()
    for pos in (rec.pos, exported.pos):
        np.testing.assert_allclose(pos[0], home, atol=1e-3)
        np.testing.assert_allclose(pos[-1, :, 2], 0.0, atol=1e-3)
    with zipfile.ZipFile(tmp_path / "show.zip") as zf:
        assert len(zf.namelist()) == 16


def test_holds_at_start_and_target_lengthen_the_flight_by_exactly_that(formations, tmp_path):
    assert _plan(formations, tmp_path / "a") == 0
    assert _plan(formations, tmp_path / "b", "--hold-start", "3", "--hold", "6.5") == 0
    a, b = (Plan.load(tmp_path / p / "plan.json") for p in "ab")
    assert b.duration_s - a.duration_s == pytest.approx(3.0 + (6.5 - 2.0))
    at_start, at_target = b.meta["formation_times_s"]
    pos, vel, _ = b.state_at(np.linspace(at_target, at_target + 6.5, 7))
    assert np.abs(vel).max() < 1e-9 and np.ptp(pos, axis=0).max() < 1e-9
    pos, vel, _ = b.state_at(np.linspace(at_start, at_start + 3.0, 4))
    assert np.abs(vel).max() < 1e-9


def test_the_landing_is_one_transition_of_every_drone_unless_asked(formations, tmp_path):
    assert _plan(formations, tmp_path / "a") == 0
    plan = Plan.load(tmp_path / "a" / "plan.json")
    landing = plan.meta["transitions"][-1]
    assert landing["to"] == "home grid" and landing["method"] in ("capt", "spread")
    # every drone leaves the target together: no drone waits on the formation for another
    t_leave = plan.meta["formation_times_s"][-1] + 2.0
    _, vel, _ = plan.state_at(np.array([t_leave + 0.5]))
    assert np.all(np.linalg.norm(vel[0], axis=1) > 0)
    assert _plan(formations, tmp_path / "b", "--landing", "staged") == 0
    staged = Plan.load(tmp_path / "b" / "plan.json")
    assert staged.meta["transitions"][-1]["method"] == "staged"
    assert staged.duration_s > plan.duration_s


def test_hold_options_belong_to_two_formations(tmp_path, capsys):
    (tmp_path / "show.json").write_text(json.dumps({"steps": [{"formation": "x.json"}]}))
    assert main(["plan", str(tmp_path / "show.json"), "--hold", "3",
                 "--out", str(tmp_path / "o")]) == 2
    assert re.search(r"--hold.*show file", capsys.readouterr().err)
