"""``GET /assignments/{id}/similarity``: which submitters' scripts share code, as data for the
course's instructors and TAs (``server.grading.similarity``: winnowed fingerprints, the
assignment's starter excluded as boilerplate).

Each submitter's latest submission takes part. Pairs scoring at least ``threshold`` come best
first, paginated; ``max_holders`` is the comparer's common-code cut (MOSS's ``-m``).
Students and anyone outside the course get 404, as for a missing id: the route does not
exist for them. Computed per request (100 scripts of about 100 lines take 1.5 to 2 s on the
shared 2-core machine); nothing is stored.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from pydantic import BaseModel, Field
from sqlalchemy import select

from server.accounts.assignments import catalogue_entry, visible_assignment
from server.accounts.courses import is_staff
from server.accounts.regrade import latest_submissions
from server.api.deps import MAX_ID, CurrentUser, Db, ObjectId, Page, State
from server.api.paging import paginate_list
from server.api.schemas import Page as PageOut
from server.db.models import Submission, User
from server.errors import NotFound
from server.grading.similarity import MAX_HOLDERS, Pair, Script, compare

router = APIRouter(tags=["similarity"])
#: Pairs below this score are not listed unless ``?threshold=`` asks for them.
DEFAULT_THRESHOLD = 0.5


class SimilarSide(BaseModel):
    submission_id: int
    user_id: int
    username: str
    version: int
    coverage: float = Field(description="fraction 0..1 of this script's own (non-starter) "
                                        "code that the other script shares")


class SimilarMatch(BaseModel):
    a_lines: tuple[int, int] = Field(description="first and last line (1-based) in a")
    b_lines: tuple[int, int] = Field(description="first and last line (1-based) in b")


class SimilarPair(BaseModel):
    score: float = Field(description="the larger of the two coverages, 0..1")
    a: SimilarSide
    b: SimilarSide
    matches: list[SimilarMatch]


@router.get("/assignments/{assignment_id}/similarity", response_model=PageOut[SimilarPair],
            responses={401: {}, 404: {}})
def get_similarity(assignment_id: ObjectId, user: CurrentUser, db: Db, state: State,
                   page: Page, threshold: Annotated[float, Query(
                       ge=0.0, le=1.0, description="the least score listed")] = DEFAULT_THRESHOLD,
                   max_holders: Annotated[int, Query(
                       ge=1, le=MAX_ID, description="code found in more scripts than this is "
                       "common, not a copy (raise it to see a copy ring that large)")
                   ] = MAX_HOLDERS) -> PageOut[SimilarPair]:
    """Pairs of submitters whose latest scripts share code (the starter's excluded), the
    most similar first, with the line ranges that match."""
    row, role = visible_assignment(db, user, assignment_id)
    if not is_staff(user, role):
        raise NotFound(f"no assignment {assignment_id}")
    latest = latest_submissions(db, row)
    names = dict(db.execute(select(User.id, User.username)
                            .where(User.id.in_({sub.user_id for sub in latest}))).all())
    found = [(sub, names[sub.user_id]) for sub in latest]
    subs = {sub.id: sub for sub in latest}
    starter = catalogue_entry(state.catalogue, row.slug).read("starter.py")
    pairs = compare([Script(sub.id, name, sub.script) for sub, name in found], starter,
                    threshold=threshold, max_holders=max_holders)
    return paginate_list(pairs, page, lambda p: _pair_out(p, subs))


def _pair_out(p: Pair, subs: dict[int, Submission]) -> SimilarPair:
    def side(script: Script, coverage: float) -> SimilarSide:
        sub = subs[script.submission_id]
        return SimilarSide(submission_id=sub.id, user_id=sub.user_id, username=script.student,
                           version=sub.version, coverage=round(coverage, 4))

    return SimilarPair(score=round(p.score, 4), a=side(p.a, p.a_coverage),
                       b=side(p.b, p.b_coverage),
                       matches=[SimilarMatch(a_lines=m.a_lines, b_lines=m.b_lines)
                                for m in p.matches])
