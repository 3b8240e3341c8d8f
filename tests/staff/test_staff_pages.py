"""The staff pages over HTTP against the real server: who may open them (staff 200; a
student, another course's staff, a guest not), every form's server-side validation with its
message next to the field, the all-or-nothing roster import, the gradebook's filter, sort and
CSV exports (Canvas and Moodle), the grading report and its CSV, a comment and an adjustment
beside the automatic score, publishing, and a regrade's progress page."""

from __future__ import annotations

import csv
import html as html_text
import io
import json
import re

import pytest

from tests.pages.site import form_token
from tests.staff.conftest import Staffed, post_form

pytestmark = pytest.mark.slow


def pages(s: Staffed) -> list[str]:
    return [f"/courses/{s.course}", f"/courses/{s.course}/gradebook",
            f"/assignments/{s.assignment}/edit", f"/assignments/{s.assignment}/report",
            f"/assignments/{s.assignment}/report.csv", f"/runs/{s.run}/staff"]


def error_of(html: str, field: str) -> str:
    """The message shown next to ``field`` (AssertionError when there is none)."""
    found = re.search(rf'<p class="field-error" id="{field}-error">([^<]*)</p>', html)
    assert found, f"no message next to {field!r}"
    return html_text.unescape(found.group(1))


def table(text: str) -> list[list[str]]:
    return list(csv.reader(io.StringIO(text)))


def test_staff_see_every_page_and_nobody_else_does(staffed: Staffed) -> None:
    for who in ("instr_a", "ta_a", "admin"):
        with staffed.client(who) as c:
            for path in pages(staffed):
                assert c.get(path).status_code == 200, (who, path)
    for who in ("stu_a", "stu_a2", "instr_b", "loner"):
        with staffed.client(who) as c:
            for path in pages(staffed):
                answer = c.get(path)
                assert answer.status_code == 404, (who, path)
                assert "Page not found" in answer.text
    with staffed.client() as guest:
        assert guest.get(pages(staffed)[0]).status_code == 303  # to the login page


def test_posts_of_non_staff_are_404_and_of_tas_403_where_instructors_only(
        staffed: Staffed) -> None:
    own = f"/assignments/{staffed.world.assignments['course-b', 'crossing_swap']}"
    with staffed.client("instr_b") as c:
        token_page = f"{own}/edit"
        for action in (f"/courses/{staffed.course}/extensions",
                       f"/assignments/{staffed.assignment}/edit",
                       f"/runs/{staffed.run}/staff/adjustments",
                       f"/assignments/{staffed.assignment}/publish"):
            assert post_form(c, token_page, action, {}).status_code == 404, action
    with staffed.client("ta_a") as c:
        edit = f"/assignments/{staffed.assignment}/edit"
        assert 'name="due_at"' in c.get(edit).text and "disabled" in c.get(edit).text
        for action in (edit, f"/assignments/{staffed.assignment}/publish",
                       f"/assignments/{staffed.assignment}/regrade"):
            assert post_form(c, edit, action, {"publish": "1"}).status_code == 403, action


ROSTER_HEADER = '"Student","ID","SIS User ID","SIS Login ID","Section","Swap (1)"\n'


def test_roster_import_lists_every_bad_row_and_imports_nothing(staffed: Staffed) -> None:
    page = f"/courses/{staffed.course}"
    action = f"{page}/roster"
    bad = (ROSTER_HEADER + '"Points Possible","","","","","100"\n'
           '"Doe, Jane","101","S1","jdoe","Group 1",""\n'
           '"Nobody, No","","","","Group 1",""\n'
           '"Space, Bad","103","","bad login","Group 2",""\n'
           '"Again, Jane","104","","jdoe","Group 2",""\n')
    with staffed.client("instr_a") as c:
        answer = post_form(c, page, action, {}, files={"roster": ("roster.csv", bad)})
        assert answer.status_code == 422
        assert "3 row(s) have a problem" in error_of(answer.text, "roster")
        lines = re.findall(r'<td class="num">(\d+)</td><td>([^<]*)</td>', answer.text)
        assert [int(n) for n, _ in lines] == [4, 5, 6]
        assert "no SIS Login ID" in lines[0][1] and "bad login" in lines[1][1]
        assert "already on line 3" in lines[2][1]
        assert "jdoe" not in c.get(page).text  # nothing half-imported

        for name, content, message in (
                ("roster.txt", "x", "is not a CSV file"),
                ("roster.csv", b"\xff\xfe\x00bad", "not UTF-8"),
                ("roster.csv", "Name,Email\nx,y\n", "missing column(s) Student, ID"),
                ("roster.csv", ROSTER_HEADER, "no student rows"),
                ("roster.csv", ROSTER_HEADER + '"a\x00",1,,,,\n', "NUL bytes")):
            answer = post_form(c, page, action, {}, files={"roster": (name, content)})
            assert answer.status_code == 422
            assert message in error_of(answer.text, "roster"), name
        assert "choose the CSV file" in error_of(post_form(c, page, action, {}).text, "roster")

        good = (ROSTER_HEADER + '"Doe, Jane","101","S1","jdoe","Group 1",""\n'
                '"Roe, Rich","102","S2","rroe","Group 2",""\n')
        answer = post_form(c, page, action, {"passwords": "on"},
                           files={"roster": ("roster.csv", good)})
        assert answer.status_code == 200, answer.text
        assert "Imported 2 student(s)" in answer.text
        assert len(re.findall(r"<th scope=\"row\">(?:jdoe|rroe)</th><td><code>", answer.text)) == 2
        shown = c.get(page).text
        assert "Group 1: 1" in shown and "Group 2: 1" in shown
        assert re.search(r"<th scope=\"row\">jdoe</th><td>Jane Doe</td><td>Group 1</td>", shown)


def test_extension_form_validates_then_grants_and_withdraws(staffed: Staffed) -> None:
    page = f"/courses/{staffed.course}"
    action = f"{page}/extensions"
    with staffed.client("instr_a") as c:
        answer = post_form(c, page, action, {"assignment": "999999", "student": "",
                                             "due_at": "next week"})
        assert answer.status_code == 422
        assert "this course's assignments" in error_of(answer.text, "assignment")
        assert "username" in error_of(answer.text, "student")
        assert "is not a date" in error_of(answer.text, "due_at")
        answer = post_form(c, page, action, {"assignment": str(staffed.assignment),
                                             "student": "instr_a", "due_at": "2027-01-10T12:00"})
        assert "not a student of this course" in error_of(answer.text, "student")

        answer = post_form(c, page, action, {"assignment": str(staffed.assignment),
                                             "student": "stu_a2", "due_at": "2027-01-10T12:00"})
        assert answer.status_code == 303
        shown = c.get(page).text
        assert "2027-01-10 12:00 UTC" in shown
        ext = re.search(r'action="(/courses/\d+/extensions/\d+/withdraw)"', shown).group(1)
        assert post_form(c, page, ext, {}).status_code == 303
        assert "No extension granted" in c.get(page).text


def test_editor_validates_every_field_and_saves(staffed: Staffed) -> None:
    page = f"/assignments/{staffed.assignment}/edit"
    bad = {"title": "", "release_at": "2027-02-01T00:00", "due_at": "2027-01-01T00:00",
           "late_penalty_per_day": "150", "late_penalty_cap": "lots",
           "submission_limit": "0", "submission_period_h": "2", "score_policy": "worst"}
    with staffed.client("instr_a") as c:
        before = c.get(f"/api/v1/assignments/{staffed.assignment}").json()
        answer = post_form(c, page, page, bad)
        assert answer.status_code == 422
        assert "title" in error_of(answer.text, "title")
        assert "before the release date" in error_of(answer.text, "due_at")
        assert "from 0 to 100" in error_of(answer.text, "late_penalty_per_day")
        assert "not a number" in error_of(answer.text, "late_penalty_cap")
        assert "whole number from 1" in error_of(answer.text, "submission_limit")
        assert "best or the latest" in error_of(answer.text, "score_policy")
        assert 'value="2027-02-01T00:00"' in answer.text  # what was typed is kept
        answer = post_form(c, page, page, {**bad, "title": "Swap", "due_at": "",
                                           "late_penalty_per_day": "10",
                                           "late_penalty_cap": "50", "submission_limit": ""})
        assert "needs a submission limit" in error_of(answer.text, "submission_period_h")
        assert c.get(f"/api/v1/assignments/{staffed.assignment}").json() == before

        good = {"title": before["title"], "release_at": "", "due_at": "2030-01-01T17:00",
                "late_penalty_per_day": "10", "late_penalty_cap": "50",
                "submission_limit": "20", "submission_period_h": "24", "published": "on",
                "score_policy": "latest"}
        answer = post_form(c, page, page, good)
        assert answer.status_code == 303
        after = c.get(f"/api/v1/assignments/{staffed.assignment}").json()
        assert after["due_at"].startswith("2030-01-01T17:00")
        assert (after["late_penalty_per_day"], after["late_penalty_cap"]) == (0.1, 0.5)
        assert (after["submission_limit"], after["submission_period_s"]) == (20, 86400)
        assert after["score_policy"] == "latest"
        api = f"/api/v1/assignments/{staffed.assignment}"
        shown = c.get(page).text
        assert "Saved:" in shown and 'value="2030-01-01T17:00"' in shown
        assert 'value="latest" selected' in shown
        assert 'class="preview-3d"' in shown and "8 drones" in shown
        csrf = {"X-CSRF-Token": form_token(shown)}
        assert c.patch(api, json={"score_policy": None}, headers=csrf).status_code == 422
        assert c.patch(api, json={"score_policy": "worst"}, headers=csrf).status_code == 422
        book = c.get(f"/api/v1/courses/{staffed.course}/gradebook").json()
        assert book["policy"] is None
        assert {a["id"]: a["score_policy"] for a in book["assignments"]}[
            staffed.assignment] == "latest"
        post_form(c, page, page, {**good, "due_at": "", "submission_limit": "",
                                  "submission_period_h": "", "late_penalty_per_day": "0",
                                  "late_penalty_cap": "100", "score_policy": "best"})


def spec_form(html: str) -> dict[str, str]:
    """The spec form's fields as the page fills them (inputs' values, selects' choices)."""
    form = html[html.index('action="/assignments/'):]
    form = form[:form.index("</form>")]
    out = {n: html_text.unescape(v) for n, v in re.findall(
        r'<input type="text" id="[^"]+" name="([^"]+)" value="([^"]*)"', form)}
    for name, options in re.findall(r'<select id="[^"]+" name="([^"]+)"[^>]*>(.*?)</select>',
                                    form, re.S):
        chosen = re.search(r'<option value="([^"]*)" selected', options)
        out[name] = chosen.group(1) if chosen else re.search(r'value="([^"]*)"', options)[1]
    return {k: v for k, v in out.items() if "." in k or k == "drones"}


def test_editor_edits_the_spec_validated_as_the_yaml_and_resets_it(staffed: Staffed) -> None:
    page = f"/assignments/{staffed.assignment}/edit"
    action = f"/assignments/{staffed.assignment}/spec"
    api = f"/api/v1/assignments/{staffed.assignment}/spec"
    with staffed.client("instr_a") as c:
        shown = c.get(page).text
        fields = spec_form(shown[shown.index('id="spec"'):])
        before = c.get(api).json()
        assert before["source"] == "folder" and "Reset to the published YAML" not in shown
        assert fields["constraints.d_safe_m"] == "1" and fields["rubric.0.weight"] == "40"
        assert fields["target.source"] == "line" and fields["rubric.7.name"] == ""  # a blank row
        bad = {**fields, "constraints.d_safe_m": "-1", "rubric.1.weight": "lots",
               "rubric.2.check": "no_such_figure == 0", "target.params": "{length_m: 17.5",
               "scenarios.0.kind": "secret"}
        answer = post_form(c, page, action, bad)
        assert answer.status_code == 422
        assert "not JSON" in error_of(answer.text, "target.params")
        bad["target.params"] = fields["target.params"]
        answer = post_form(c, page, action, bad)
        assert answer.status_code == 422
        assert "greater than 0" in error_of(answer.text, "constraints.d_safe_m")
        assert "valid number" in error_of(answer.text, "rubric.1.weight")
        assert "'validation' or 'test'" in error_of(answer.text, "scenarios.0.kind")
        assert 'value="lots"' in answer.text   # what was typed is kept
        answer = post_form(c, page, action, {**fields, "rubric.2.check": "no_such_figure == 0"})
        assert "unknown field 'no_such_figure'" in error_of(answer.text, "rubric.2.check")
        assert c.get(api).json() == before   # nothing stored

        moved = fields["target.params"].replace("[1.5, 0.0, 7.0]", "[1.5, 0.0, 9.0]")
        assert moved != fields["target.params"]
        edit = {**fields, "constraints.d_safe_m": "0.8", "rubric.0.weight": "50",
                "target.params": moved, "rubric.7.name": "quick", "rubric.7.weight": "5",
                "rubric.7.check": "makespan_m <= 30"}
        answer = post_form(c, page, action, edit)
        assert answer.status_code == 303, error_of(answer.text, "drones")
        shown = c.get(page).text
        assert "keep their scores until you regrade" in html_text.unescape(shown)
        saved = c.get(api).json()
        assert (saved["source"], saved["saved_by"], saved["max_score"]) == ("course", "instr_a",
                                                                            115)
        assert saved["spec"]["constraints"]["d_safe_m"] == 0.8
        assert saved["spec"]["rubric"][-1]["name"] == "quick"
        assert "Edited for this course" in shown and "Reset to the published YAML" in shown
        points = json.loads(html_text.unescape(re.search(r'data-points="([^"]+)"', shown)[1]))
        assert max(p[2] for p in points) == pytest.approx(9.0)   # the preview follows it
        student = c.get(f"/api/v1/assignments/{staffed.assignment}").json()
        assert student["constraints"]["d_safe_m"] == 0.8
        token_page = c.get(page).text
        reset = c.post(f"{action}/reset", data={"csrf_token": form_token(token_page)})
        assert reset.status_code == 303
        assert c.get(api).json()["sha256"] == before["sha256"]
    with staffed.client("ta_a") as c:
        assert 'name="constraints.d_safe_m"' in c.get(page).text
        assert post_form(c, page, action, fields).status_code == 403
        assert post_form(c, page, f"{action}/reset", {}).status_code == 403


def test_gradebook_filters_sorts_and_exports_canvas_and_moodle(staffed: Staffed) -> None:
    book = f"/courses/{staffed.course}/gradebook"
    with staffed.client("instr_a") as c:
        shown = c.get(book).text
        assert f'href="/runs/{staffed.run}/staff"' in shown or "/staff" in shown
        only = c.get(book, params={"q": "A2"}).text
        assert 'data-student="stu_a2"' in only and 'data-student="stu_a"' not in only
        order = re.findall(r'data-student="([^"]+)"',
                           c.get(book, params={"sort": "total", "dir": "desc"}).text)
        assert order[0] == "stu_a"
        canvas = table(c.get(f"/api/v1/courses/{staffed.course}/gradebook.csv").text)
        assert canvas[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
        assert canvas[1][0] == "Points Possible" and canvas[1][5] == "100"
        moodle_answer = c.get(f"/api/v1/courses/{staffed.course}/gradebook.csv",
                              params={"format": "moodle"})
        assert "moodle" in moodle_answer.headers["content-disposition"]
        moodle = table(moodle_answer.text)
        assert moodle[0][:5] == ["Username", "ID number", "Email address", "First name",
                                 "Last name"]
        assert moodle[0][5].endswith(f"({staffed.assignment})")
        rows = {r[0]: r for r in moodle[1:]}
        assert "Points Possible" not in rows and {"stu_a", "stu_a2"} <= set(rows)
        assert float(rows["stu_a"][5]) > 0 and rows["stu_a2"][5] == ""
        assert c.get(f"/api/v1/courses/{staffed.course}/gradebook.csv",
                     params={"format": "excel"}).status_code == 422


def test_comment_and_adjustment_beside_the_automatic_score(staffed: Staffed) -> None:
    page = f"/runs/{staffed.run}/staff"
    action = f"{page}/adjustments"
    with staffed.client("ta_a") as c:
        answer = post_form(c, page, action, {"points": "5", "comment": "  "})
        assert answer.status_code == 422 and "say why" in error_of(answer.text, "comment")
        answer = post_form(c, page, action, {"points": "five", "comment": "x"})
        assert "not a number" in error_of(answer.text, "points")
        answer = post_form(c, page, action, {"points": "1e9", "comment": "x"})
        assert "must be from" in error_of(answer.text, "points")
        before = float(re.search(r'id="score-total">([\d.]+)<', c.get(page).text).group(1))
        assert post_form(c, page, action, {"points": "", "comment": "Nice pairing"}
                         ).status_code == 303
        assert post_form(c, page, action, {"points": "5", "comment": "Partial credit for row B"}
                         ).status_code == 303
        shown = c.get(page).text
        after = float(re.search(r'id="score-total">([\d.]+)<', shown).group(1))
        assert after == pytest.approx(before + 5, abs=0.06)
        assert "Nice pairing" in shown and ">comment<" in shown
        assert re.search(r"<th scope=\"row\">ta_a</th><td class=\"num\">\+5</td>", shown)
        assert "adj +5" in c.get(f"/courses/{staffed.course}/gradebook").text


def test_report_counts_histograms_and_csv(staffed: Staffed) -> None:
    page = f"/assignments/{staffed.assignment}/report"
    with staffed.client("instr_a") as c:
        shown = c.get(page).text
        assert re.search(r'id="n-submitted">1<', shown)
        assert re.search(r'id="n-safe">0 of 1<', shown)  # the starter is not safe
        assert shown.count("<svg") == 4 and "Max P(collision), log axis" in shown
        assert "criterion <span class=\"mono\">safe</span> failed" in shown
        assert 'href="/static/staff/print.css" media="print"' in shown
        rows = table(c.get(f"{page}.csv").text)
        assert rows[0][:3] == ["username", "name", "section"]
        by_name = {r[0]: r for r in rows[1:]}
        assert by_name["stu_a"][10] == "False" and by_name["stu_a2"][8] == ""
        assert c.get(page, params={"threshold": "2"}).status_code == 422


def test_publish_scores_and_regrade_progress(staffed: Staffed) -> None:
    page = f"/runs/{staffed.run}/staff"
    with staffed.client("instr_a") as c:
        answer = post_form(c, page, f"/assignments/{staffed.assignment}/publish",
                           {"publish": "1", "back": page})
        assert answer.status_code == 303 and answer.headers["location"] == page
        assert c.get(f"/api/v1/assignments/{staffed.assignment}").json()["scores_published"]
        post_form(c, page, f"/assignments/{staffed.assignment}/publish",
                  {"publish": "0", "back": "//evil.example/"})
        assert not c.get(f"/api/v1/assignments/{staffed.assignment}").json()["scores_published"]

        answer = post_form(c, page, f"/submissions/{staffed.world.submissions['stu_a']}/regrade",
                           {})
        assert answer.status_code == 303
        job = answer.headers["location"]
        shown = c.get(job).text
        assert re.search(r'<progress id="job-bar" max="2" value="0">', shown), shown
        assert 'data-status="running"' in c.get(f"{job}/progress").text
    with staffed.client("stu_a") as c:
        assert c.get(job).status_code == 404


def test_the_dashboard_and_the_run_page_lead_staff_to_their_pages(staffed: Staffed) -> None:
    course_link = f'href="/courses/{staffed.course}"'
    review_link = f'href="/runs/{staffed.run}/staff"'
    with staffed.client("instr_a") as c:
        assert course_link in c.get("/dashboard").text
        assert f'href="/courses/{staffed.course}/gradebook"' in c.get("/dashboard").text
        assert review_link in c.get(f"/runs/{staffed.run}").text
    with staffed.client("stu_a") as c:  # the run's author: their own run, no staff links
        assert course_link not in c.get("/dashboard").text
        assert review_link not in c.get(f"/runs/{staffed.run}").text
