"""The criterion language: parsing, each comparison, partial credit, missing fields."""

from __future__ import annotations

import math

import pytest

from server.grading.criteria import (
    CriterionSyntaxError,
    Operand,
    evaluate,
    parse_check,
    parse_operand,
)

NS = {"max_p_coll": 1e-6, "collisions": 0, "completed": True, "crashed": [],
      "makespan_m": 30.0, "warning_codes": ["failsafe", "auto_landed"],
      "script": {"outcome": "ok", "message": None}, "target": {"visited": 0.75}}
NAMES = {"epsilon": 1e-9, "reference.makespan_m": 20.0}


def check(text: str, partial: str | None = None, scale: str = "linear"):
    return evaluate(parse_check(text), NS, NAMES,
                    None if partial is None else parse_operand(partial), scale)


def test_operands_are_numbers_names_scaled_names_or_quoted_strings():
    assert parse_operand("1e-9") == Operand(factor=1e-9)
    assert parse_operand("constraints.epsilon") == Operand(name="epsilon")
    assert parse_operand("1.2 * reference.makespan_m") == Operand(1.2, "reference.makespan_m")
    assert parse_operand('"ok"') == Operand(text="ok")
    with pytest.raises(CriterionSyntaxError, match="is not a threshold"):
        parse_operand("epsilon + 1")


@pytest.mark.parametrize("text", ["__import__('os').system('x')", "a <", "a < b < c",
                                  "a.b( < 1", "makespan_m <= eval(1)", 'a < "ok"'])
def test_anything_outside_the_language_is_refused(text):
    with pytest.raises(CriterionSyntaxError):
        parse_check(text)


@pytest.mark.parametrize(("text", "passed"), [
    ("max_p_coll < 1e-3", True), ("max_p_coll < epsilon", False),
    ("collisions <= 0", True), ("collisions > 0", False), ("makespan_m >= 30", True),
    ("collisions == 0", True), ("collisions != 0", False),
    ("makespan_m <= 1.5 * reference.makespan_m", True),
    ("makespan_m <= 1.2 * reference.makespan_m", False),
    ('script.outcome == "ok"', True), ('script.outcome != "ok"', False),
    ("completed", True), ("not completed", False), ("not crashed", True),
    ("warning_codes contains failsafe", True), ("warning_codes excludes not_landed", True),
    ("warning_codes excludes auto_landed", False),
])
def test_each_comparison(text, passed):
    v = check(text)
    assert v.passed is passed and v.credit == float(passed)


def test_linear_partial_credit_between_threshold_and_zero_point():
    # makespan 30 m; full at 1.2 x 20 = 24 m, none at 2 x 20 = 40 m: (40 - 30) / 16
    v = check("makespan_m <= 1.2 * reference.makespan_m", partial="2 * reference.makespan_m")
    assert not v.passed and v.credit == pytest.approx(10 / 16)
    assert "no credit at 2 x reference.makespan_m (40)" in v.message
    assert check("makespan_m <= 20", partial="25").credit == 0.0  # beyond the zero point
    assert check("target.visited >= 1.0", partial="0").credit == pytest.approx(0.75)


def test_log10_partial_credit_for_probabilities():
    # 1e-6 between 1e-9 (full) and 1e-3 (none): half way in decades
    v = check("max_p_coll < epsilon", partial="1e-3", scale="log10")
    assert v.credit == pytest.approx(0.5)


def test_partial_credit_must_lie_on_the_failing_side():
    with pytest.raises(ValueError, match="must lie above"):
        check("makespan_m <= 20", partial="10")


def test_a_missing_or_null_field_earns_nothing_and_is_named():
    v = check("makespan_s <= 3")
    assert (v.credit, v.passed, v.value) == (0.0, False, None)
    assert "no field 'makespan_s'" in v.message
    assert "no field 'script.exit'" in check("script.exit == 0").message
    assert "script.message has no value" in check('script.message == "x"').message


def test_messages_say_what_was_measured_against_what():
    assert check("max_p_coll < epsilon").message == \
        "max_p_coll = 1e-06, wanted < epsilon (1e-09)"
    assert math.isclose(check("makespan_m >= 30").value, 30.0)
