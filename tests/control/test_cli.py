"""``showlab learn eval`` (no torch needed for the APF leader) and its errors."""

from server.cli import main


def test_learn_eval_writes_markdown_and_csv(tmp_path, capsys):
    assert main(["learn", "eval", "--episodes", "4", "--scenario", "small_dense",
                 "--vehicle", "quadrotor", "--out", str(tmp_path)]) == 0
    assert "| apf | consensus | small_dense | 4 |" in capsys.readouterr().out
    assert (tmp_path / "eval.csv").read_text().count("\n") == 2


def test_learn_eval_names_a_missing_policy_file(tmp_path, capsys):
    assert main(["learn", "eval", "--policy", str(tmp_path / "nope.zip"),
                 "--out", str(tmp_path)]) == 2
    assert "no policy file" in capsys.readouterr().err
