"""The similarity comparer on the real assignments' scripts: a renamed and recommented copy
scores high with the right lines, unrelated scripts score low, the starter's code never
counts, and the answer does not depend on the order of the input."""

from __future__ import annotations

import random
import re

import pytest

from server.grading.similarity import (
    Script,
    compare,
    kgram_hashes,
    tokens,
    winnow,
)
from tests.grading.conftest import ASSIGNMENTS

SOLUTION = (ASSIGNMENTS / "grid_to_ring" / "solution.py").read_text()
STARTER = (ASSIGNMENTS / "grid_to_ring" / "starter.py").read_text()
OTHER = (ASSIGNMENTS / "link_dropouts" / "solution.py").read_text()

#: A student's own work on top of the starter (nothing like SOLUTION).
OWN_WORK = '''
def spiral(n, turns):
    out = []
    for i in range(n):
        angle = 2.0 * 3.14159 * turns * i / n
        out.append((i * 0.1 * angle, i * 0.2, 5.0 + i % 3))
    return out

while len(fleet) > 2 and not fleet[0].is_landed():
    if fleet[-1].battery() < 0.3:
        break
    fleet.pop()
'''


def disguise(text: str) -> str:
    """A copy a student would hand in: every name renamed, comments and docstring reworded,
    constants changed, blank lines added."""
    names = {"fleet": "drones", "ring_slots": "targets", "goals": "dest", "speeds": "vel",
             "airborne": "start_pos", "FLIGHT_S": "T_FLY", "show": "s", "goal": "g",
             "speed": "v", "d": "drone"}
    out = re.sub(r"\b(" + "|".join(names) + r")\b", lambda m: names[m.group()], text)
    out = out.replace('"""Grid to ring', '"""My own work, I promise: ring').replace("6.0", "5.5")
    return out.replace("\nwith parallel():", "\n\n# take off together\nwith parallel():")


def scripts(*texts: str) -> list[Script]:
    return [Script(i + 1, f"student{i + 1}", t) for i, t in enumerate(texts)]


def pair_of(pairs, a: int, b: int):
    return next(p for p in pairs if (p.a.submission_id, p.b.submission_id) == (a, b))


def test_a_renamed_copy_scores_high_with_the_matching_lines() -> None:
    copy = disguise(SOLUTION)
    assert copy != SOLUTION and "fleet" not in copy
    [pair] = compare(scripts(SOLUTION, copy), STARTER)
    assert pair.score > 0.9 and min(pair.a_coverage, pair.b_coverage) > 0.9
    # one stretch from the imports to the flight: comments and blank lines do not break it,
    # and the copy's end is 6 lines later (three inserted comments with a blank line each)
    [match] = pair.matches
    assert match.a_lines[0] <= 4 and match.a_lines[1] >= 26
    assert match.b_lines == (match.a_lines[0], match.a_lines[1] + 6)


def test_unrelated_scripts_score_low() -> None:
    pairs = compare(scripts(STARTER + OWN_WORK, SOLUTION, OTHER), STARTER)
    assert all(p.score < 0.35 for p in pairs), [(p.a.student, p.b.student, p.score)
                                                  for p in pairs]


def test_the_starters_lines_do_not_count() -> None:
    # two students who both keep the starter untouched and add different code
    mine, theirs = STARTER + OWN_WORK, STARTER + "\n" + OTHER
    assert compare(scripts(mine, theirs), STARTER) == []
    # without the starter as boilerplate the same two look alike: the exclusion is what works
    [pair] = compare(scripts(mine, theirs))
    assert pair.score > 0.3


def test_a_copy_padded_with_starter_code_still_scores_high() -> None:
    """The starter's tokens are left out of a script's size, so keeping the starter's lines
    does not dilute a copy."""
    [pair] = compare(scripts(OWN_WORK, STARTER + OWN_WORK), STARTER)
    assert pair.b_coverage > 0.9 and pair.score > 0.9


def test_the_answer_does_not_depend_on_input_order() -> None:
    texts = scripts(SOLUTION, disguise(SOLUTION), STARTER + OWN_WORK, OTHER, OWN_WORK)
    expected = compare(texts, STARTER)
    assert expected  # something to compare
    for seed in range(3):
        shuffled = texts[:]
        random.Random(seed).shuffle(shuffled)
        assert compare(shuffled, STARTER) == expected
    assert all(p.a.submission_id < p.b.submission_id for p in expected)
    assert [p.score for p in expected] == sorted((p.score for p in expected), reverse=True)


def test_a_script_with_a_syntax_error_is_still_compared() -> None:
    broken = disguise(SOLUTION) + "\ndef oops(:\n    '''unterminated\n"
    [pair] = compare(scripts(SOLUTION, broken), STARTER)
    assert pair.score > 0.8


def test_tokens_ignore_names_literals_and_comments() -> None:
    a = tokens("x = foo(1, 'a')  # hi\n")
    b = tokens("\n\nyy = bar(2.5, \"b\")\n")
    assert [t.kind for t in a] == [t.kind for t in b] == [
        "N", "=", "N", "(", "0", ",", "S", ")", "NEWLINE"]
    assert (a[0].line, b[0].line) == (1, 3)
    assert [t.kind for t in tokens("if x:\n    return None\n")][:3] == ["if", "N", ":"]


def test_winnowing_guarantees_long_matches_are_found() -> None:
    """Any run of window consecutive hashes has a selected position; positions ascend."""
    hashes = kgram_hashes(tokens(SOLUTION), 5)
    chosen = set(winnow(hashes, 4))
    assert sorted(chosen) == winnow(hashes, 4)
    assert all(chosen & set(range(s, s + 4)) for s in range(len(hashes) - 3))
    assert winnow([], 4) == [] and winnow([3, 1], 4) == [1]


def test_the_threshold_drops_lower_pairs() -> None:
    texts = scripts(SOLUTION, disguise(SOLUTION), STARTER + OWN_WORK, OTHER)
    everything = compare(texts, STARTER)
    assert any(p.score < 0.5 for p in everything)
    assert compare(texts, STARTER, threshold=0.5) == [p for p in everything if p.score >= 0.5]


def test_code_most_of_the_class_shares_is_no_copy() -> None:
    """Twelve students who each fly their own path with a run of goto calls (the same tokens
    once numbers are ignored): common code above max_holders scripts, so no pair."""
    rng = random.Random(7)
    gotos = ["drone.goto({}, {}, {})".format(*(rng.randint(0, 9) for _ in range(3)))
             for _ in range(12)]
    texts = scripts(*(f"{STARTER}\ndrone = fleet[{i}]\n" + "\n".join(gotos) + "\n"
                      for i in range(12)))
    assert compare(texts, STARTER, max_holders=10) == []
    assert len(compare(texts, STARTER, max_holders=12)) == 12 * 11 // 2


@pytest.mark.parametrize("k, window", [(0, 4), (5, 0)])
def test_bad_parameters_are_refused(k: int, window: int) -> None:
    with pytest.raises(ValueError, match="at least 1"):
        compare(scripts(SOLUTION), k=k, window=window)
