"""Loading assignment.yaml: good files, every kind of bad file named with its line, folders."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from server.grading.loader import AssignmentFileError, load_assignment, load_assignments

ROOT = Path(__file__).resolve().parents[2] / "assignments"

GOOD = """\
title: Test
summary: a small one
drones: 4
target:
  shape: ring
  spacing_m: 2.0
  params: {radius_m: 4.0, plane: horizontal, center_m: [0, 0, 5]}
constraints:
  epsilon: 1.0e-9
reference:
  makespan_m: 10.0
scenarios:
  - {name: calm, kind: validation, seed: 1}
  - name: lossy
    kind: test
    link: {loss_prob: 0.1}
rubric:
  - name: safe
    weight: 50
    check: max_p_coll < epsilon
  - name: quick
    weight: 50
    check: makespan_m <= 1.2 * reference.makespan_m
    partial: 2 * reference.makespan_m
"""


def write(folder: Path, text: str, beside: bool = True) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "assignment.yaml").write_text(textwrap.dedent(text))
    if beside:
        for name in ("README.md", "starter.py", "solution.py"):
            (folder / name).write_text("# x\n")
    return folder


def problems(tmp_path: Path, text: str) -> list[str]:
    with pytest.raises(AssignmentFileError) as info:
        load_assignment(write(tmp_path / "a", text))
    return [f"{p.line}: {p.where}: {p.message}" for p in info.value.problems]


def test_a_good_file_maps_onto_the_planner_and_simulator_settings(tmp_path):
    a = load_assignment(write(tmp_path / "good", GOOD))
    assert a.slug == "good" and a.spec.max_points == 100
    assert a.spec.scoring_params().epsilon == 1e-9
    cfg = a.spec.engine_config(a.spec.scenarios[1])
    assert (cfg.n_drones, cfg.link.loss_prob, cfg.fidelity) == (4, 0.1, "kinematic")
    assert a.spec.target_points(a.folder).shape == (4, 3)
    assert a.spec.names()["reference.makespan_m"] == 10.0


def test_every_real_assignment_loads():
    catalogue = load_assignments(ROOT)
    assert not catalogue.errors, "\n".join(map(str, catalogue.errors))
    assert {"lit_shape", "grid_to_ring", "crossing_swap", "link_dropouts"} <= set(
        catalogue.assignments)


@pytest.mark.parametrize(("old", "new", "expected"), [
    ("drones: 4", "drones: four", "3: drones: Input should be a valid integer"),
    ("drones: 4", "drones: 4\ncolour: red", "4: colour: unknown field (a typo?)"),
    ("title: Test\n", "", "1: title: is required"),
    ("    weight: 50\n    check: max_p_coll < epsilon",
     "    weight: 50\n    check: max_p_coll < eval(1)", "20: rubric[0].check: 'eval(1)' is "
     "not a threshold"),
    ("check: max_p_coll < epsilon", "check: max_pcoll < epsilon",
     "20: rubric[0].check: unknown field 'max_pcoll'"),
    ("1.2 * reference.makespan_m", "1.2 * reference.makespan",
     "23: rubric[1].check: unknown name 'reference.makespan'"),
    ("partial: 2 * reference", "partial: 0.5 * reference",
     "24: rubric[1].partial: partial: the no-credit value 5 must lie above"),
    ("radius_m: 4.0", "radius_m: 1.0", "4: target: formation 'ring': points 0 and 1 are 1.414 m"),
    ("link: {loss_prob: 0.1}", "link: {loss_prob: 1.5}",
     "16: scenarios[1].link.loss_prob: Input should be less than or equal to 1"),
    ("kind: test", "kind: hidden", "15: scenarios[1].kind: Input should be 'validation' or"),
    ("link: {loss_prob: 0.1}", "disturbances: {wind_mps: [1, 0, 0]}",
     "16: scenarios[1].disturbances: wind and position noise act on the dynamic model only"),
    ("- {name: calm,", "- {name: lossy,", "12: scenarios: scenario names must be unique: "
     "lossy repeated"),
])
def test_each_kind_of_bad_file_names_its_line_and_problem(tmp_path, old, new, expected):
    assert old in GOOD
    found = problems(tmp_path, GOOD.replace(old, new, 1))
    assert any(p.startswith(expected) for p in found), found


def test_a_yaml_syntax_error_names_its_line(tmp_path):
    found = problems(tmp_path, GOOD.replace("  spacing_m: 2.0", "  spacing_m: [2.0"))
    assert found[0].startswith("7: : not valid YAML"), found


def test_a_formation_too_tight_for_the_tolerance_is_refused(tmp_path):
    found = problems(tmp_path, GOOD.replace("epsilon: 1.0e-9", "completion_tolerance_m: 3.0"))
    assert any(p.startswith("4: target: two points are") for p in found), found


def test_missing_readme_starter_or_solution_is_named(tmp_path):
    folder = write(tmp_path / "bare", GOOD, beside=False)
    with pytest.raises(AssignmentFileError) as info:
        load_assignment(folder)
    assert [p.path.name for p in info.value.problems] == ["README.md", "starter.py",
                                                          "solution.py"]


def test_a_folder_with_one_bad_file_still_gives_the_others(tmp_path):
    write(tmp_path / "one", GOOD)
    write(tmp_path / "two", GOOD.replace("drones: 4", "drones: -1"))
    write(tmp_path / "three", GOOD)
    catalogue = load_assignments(tmp_path)
    assert sorted(catalogue.assignments) == ["one", "three"]
    assert len(catalogue.errors) == 1
    assert "two/assignment.yaml:3: drones: Input should be greater than or equal to 1" in str(
        catalogue.errors[0])


FILE_TARGET = """\
target:
  file: target.csv
  spacing_m: 2.0
"""


def test_a_formation_by_file_beside_the_yaml(tmp_path):
    text = GOOD.replace(GOOD[GOOD.index("target:"):GOOD.index("constraints:")], FILE_TARGET)
    folder = write(tmp_path / "byfile", text)
    (folder / "target.csv").write_text("x,y,z\n0,0,5\n3,0,5\n0,3,5\n3,3,5\n")
    a = load_assignment(folder)
    assert a.spec.target_points(folder)[3].tolist() == [3.0, 3.0, 5.0]
    (folder / "target.csv").write_text("x,y,z\n0,0,5\n3,0,5\n")
    with pytest.raises(AssignmentFileError, match=r":4: target: target.csv has 2 points, 4 are"):
        load_assignment(folder)
    (folder / "target.csv").unlink()
    with pytest.raises(AssignmentFileError, match=r":4: target: .*target.csv"):
        load_assignment(folder)


def test_the_yaml_is_parsed_once_and_formations_built_once_per_load(tmp_path, monkeypatch):
    import yaml

    from server.grading.assignment import FormationSpec

    parses, builds = [], []
    parse, build = yaml.SafeLoader.get_single_node, FormationSpec.points
    monkeypatch.setattr(yaml.SafeLoader, "get_single_node",
                        lambda self: parses.append(1) or parse(self))
    monkeypatch.setattr(FormationSpec, "points",
                        lambda self, *a: builds.append(1) or build(self, *a))
    loaded = load_assignment(write(tmp_path / "a", GOOD))
    assert len(parses) == 1
    at_load = len(builds)
    points = loaded.target_points
    assert loaded.target_points is points and loaded.start_points is None  # GOOD has no start
    assert len(builds) == at_load + 1 and points.shape == (4, 3)
    with pytest.raises(ValueError, match="read-only"):
        points[0, 0] = 1.0  # shared by every run graded against it
