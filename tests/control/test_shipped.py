"""Shipped leader policies: the MANIFEST names them, and ``learn eval`` resolves the names."""

import re

import pytest

from control.learn.shipped import POLICY_DIR, manifest, shipped_names, shipped_path

ENTRY = """
[greedy-ddpg]
file = "greedy-ddpg-seed1.zip"
command = "showlab learn train leader --algo greedy-ddpg --seed 1"
commit = "0123456789abcdef0123456789abcdef01234567"
"""


def test_a_manifest_entry_resolves_to_its_file_beside_the_manifest(tmp_path):
    (tmp_path / "MANIFEST.toml").write_text(ENTRY)
    assert shipped_names(tmp_path) == ["greedy-ddpg"]
    assert shipped_path("greedy-ddpg", tmp_path) == tmp_path / "greedy-ddpg-seed1.zip"
    assert shipped_path("ddpg", tmp_path) is None
    assert manifest(tmp_path / "absent") == {}


def test_the_shipped_policies_are_small_and_say_what_made_them():
    entries = manifest()
    assert set(entries) == {"greedy-ddpg", "ddpg"}
    for name, entry in entries.items():
        path = POLICY_DIR / entry["file"]
        assert path.is_file() and path.stat().st_size < 1_000_000, name
        assert entry["command"].startswith(f"showlab learn train leader --algo {name} ")
        assert re.fullmatch(r"[0-9a-f]{40}", entry["commit"]), name


def test_learn_eval_flies_a_shipped_policy_by_name(tmp_path, capsys):
    pytest.importorskip("stable_baselines3", reason="the [learn] extra is not installed")
    from server.cli import main
    assert main(["learn", "eval", "--policy", "greedy-ddpg", "--episodes", "2",
                 "--scenario", "open", "--out", str(tmp_path)]) == 0
    assert "| greedy-ddpg | consensus | open | 2 |" in capsys.readouterr().out


def test_learn_eval_lists_the_shipped_names_for_an_unknown_policy(tmp_path, capsys):
    from server.cli import main
    assert main(["learn", "eval", "--policy", "greedy", "--out", str(tmp_path)]) == 2
    assert "a shipped policy (ddpg, greedy-ddpg)" in capsys.readouterr().err
