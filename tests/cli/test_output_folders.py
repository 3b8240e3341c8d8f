"""Commands that write a file create the folder it goes into (``--out runs/x/grid.json``)."""

from __future__ import annotations

import zipfile

from planner.formation_files import load_formation
from server.cli import main as showlab


def test_formation_and_export_write_into_new_folders(tmp_path):
    formation = tmp_path / "runs" / "new" / "grid.json"
    assert showlab(["formation", "grid", "--drones", "4", "--out", str(formation)]) == 0
    assert len(load_formation(formation)) == 4
    plan_dir = tmp_path / "runs" / "plan"
    assert showlab(["plan", str(formation), str(formation), "--out", str(plan_dir)]) == 0
    export = tmp_path / "runs" / "export" / "deeper" / "show.zip"
    assert showlab(["export", str(plan_dir / "plan.json"), "--format", "skybrush-csv",
                    "--out", str(export)]) == 0
    assert len(zipfile.ZipFile(export).namelist()) == 4
