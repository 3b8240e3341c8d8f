"""The staff pages' pure parts: histogram bins and SVG, the report's safety figures and
failure reasons, the roster check listing every bad row, the form fields, the gradebook's
filter and sort keys."""

from __future__ import annotations

from datetime import UTC, datetime
from types import SimpleNamespace

import numpy as np
import pytest
from starlette.datastructures import FormData

from server.accounts.roster import parse_roster, read_roster
from server.errors import InvalidInput
from server.pages.forms import FormErrors
from server.pages.grading_report import StudentLine, failure_reasons, figures
from server.pages.histogram import bin_counts, histogram
from server.pages.plots import Mark
from server.pages.staff_forms import count_field, date_field, date_input, number_field


def test_bins_clip_into_the_end_bins_and_count_every_value_once() -> None:
    edges, counts = bin_counts([-5.0, 0.0, 0.5, 1.0, 9.9, 10.0, 50.0], 0.0, 10.0, bins=10)
    assert edges[0] == 0.0 and edges[-1] == 10.0
    assert counts.sum() == 7
    assert counts[0] == 3 and counts[-1] == 3  # -5 clipped low; 10 and 50 in the last bin


def test_log_histogram_counts_zero_probabilities_in_the_lowest_bin_and_says_so() -> None:
    svg = str(histogram("P", [0.0, 1e-9, 1e-6, 1e-3], "max P_coll", log=True,
                        mark=Mark(1e-4, "eps", "danger")))
    assert "1 exactly 0" in svg and "counts per bin: 2," in svg
    assert ">1e-9" in svg or ">1e-8" in svg  # ticks are powers of ten
    assert svg.count('<rect class="bar"') == 10 and "mark-danger" in svg


def test_histogram_of_nothing_is_an_empty_state() -> None:
    assert "no graded run yet" in str(histogram("Score", [], "points"))
    assert "<svg" in str(histogram("Score", [3.0, 3.0], "points"))  # one value: a span


def run(report=None, status="done", criteria=(), visibility="test"):  # noqa: ANN001, ANN201
    from server.db.models import RunStatus
    return SimpleNamespace(report=report, status=RunStatus(status), criteria=list(criteria),
                           failure_reason=None if status == "done" else "it crashed",
                           visibility=visibility)


def rep(p: float, collisions: int = 0, sep: float | None = 2.0) -> dict:
    return {"max_p_coll": p, "collisions": collisions, "min_separation_m": sep,
            "makespan_m": 10.0}


def test_safe_needs_every_counted_run_below_epsilon_and_no_collision() -> None:
    assert figures([run(rep(1e-6)), run(rep(1e-5, sep=1.0))], 1e-4) == dict(
        max_p_coll=1e-5, min_separation_m=1.0, makespan_m=10.0, collisions=0, safe=True)
    assert figures([run(rep(1e-6, collisions=1))], 1e-4)["safe"] is False
    assert figures([run(rep(1e-4))], 1e-4)["safe"] is False  # strictly below epsilon
    assert figures([run(rep(1e-6)), run(None, "failed")], 1e-4)["safe"] is False
    assert figures([run(None, "failed")], 1e-4) == {"safe": False}
    assert figures([], 1e-4) == {"safe": None}


def test_failure_reasons_count_failed_criteria_and_ungraded_runs_most_common_first() -> None:
    bad = {"name": "safe", "passed": False, "message": "P_coll 0.3 above 1e-4"}
    ok = {"name": "row-a", "passed": True, "message": "fine"}
    lines = [StudentLine(None, "", None, 1, [run(rep(0.3), criteria=[bad, ok])]),
             StudentLine(None, "", None, 1, [run(rep(0.2), criteria=[bad])]),
             StudentLine(None, "", None, 1, [run(None, "failed")])]
    reasons = failure_reasons(lines)
    assert [(r.kind, r.name, r.count) for r in reasons] == [("criterion", "safe", 2),
                                                            ("run", "it crashed", 1)]
    assert reasons[0].example == "P_coll 0.3 above 1e-4"


HEADER = "Student,ID,SIS User ID,SIS Login ID,Section\n"


def test_roster_check_lists_every_bad_row_with_its_line() -> None:
    rows, problems = read_roster(HEADER + "Points Possible,,,,\n" "\"Doe, Jane\",1,,jdoe,A\n"
                                 "\"No, Id\",,,,A\n" "\"Bad, Name\",3,,bad name,B\n"
                                 "\"Doe, Jane\",4,,JDOE,B\n" "\"Ok, Al\",5,,,C\n"
                                 f"\"Long, Sec\",6,,long,{'S' * 101}\n")
    assert [r.username for r in rows] == ["jdoe", "canvas-5"]
    assert [line for line, _ in problems] == [4, 5, 6, 8]
    assert "Section (at most 100 characters)" in problems[3][1]
    assert "already on line 3" in problems[2][1]
    for broken, why in ((HEADER + '"a\x00b",1,,,\n', "NUL bytes"),
                        (HEADER + '"' + "x" * 200_000 + '",1,,,\n', "not readable as CSV")):
        with pytest.raises(InvalidInput, match=why):
            read_roster(broken)
    with pytest.raises(InvalidInput, match="roster line 4"):
        parse_roster(HEADER + "Points Possible,,,,\n\"Doe, Jane\",1,,jdoe,A\n\"No, Id\",,,,A\n")


def form(**fields: str) -> FormData:
    return FormData(list(fields.items()))


def test_typed_fields_read_utc_dates_numbers_and_counts_with_messages() -> None:
    errors = FormErrors()
    got = date_field(form(d="2026-12-24T17:00"), "d", errors)
    assert got == datetime(2026, 12, 24, 17, 0, tzinfo=UTC) and date_input(got) == \
        "2026-12-24T17:00"
    assert date_field(form(d="2026-12-24 17:00:30"), "d", errors).second == 30
    assert date_field(form(d=""), "d", errors) is None and not errors
    assert number_field(form(n=""), "n", errors, low=0, high=1, empty=0.5) == 0.5
    assert count_field(form(c=""), "c", errors, low=1, high=9) is None and not errors
    for value in ("nan", "inf", "2"):
        number_field(form(n=value), "n", errors, low=0, high=1)
    count_field(form(c="-1"), "c", errors, low=1, high=9)
    date_field(form(d="tomorrow"), "d", errors)
    date_field(form(r=""), "r", errors, required="give a date")
    assert errors.of("n") and errors.of("c") and "tomorrow" in errors.of("d")
    assert errors.of("r") == "give a date"


def test_number_bounds_hold_for_every_value_in_range() -> None:
    for v in np.linspace(-1, 2, 13):
        errors = FormErrors()
        got = number_field(form(n=f"{v:g}"), "n", errors, low=0, high=1)
        assert (got is not None) == (0 <= v <= 1) == (not errors)

