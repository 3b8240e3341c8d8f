"""``POST /submissions/{id}/adjustments``: a manual score adjustment by the course's staff
(instructors, TAs, admins), audit-logged. The adjustments are listed on the submission
(``GET /submissions/{id}``): always for staff, for the student once the score shows. A
student answers 403 on their own submission and 404 on anyone else's."""

from __future__ import annotations

from fastapi import APIRouter, status

from server.accounts.access import visible_submission
from server.accounts.adjustments import add_adjustment
from server.api.deps import CurrentUser, Db, ObjectId
from server.api.routes.submissions import adjustment_out
from server.api.schemas import AdjustmentIn, AdjustmentOut
from server.errors import Forbidden

router = APIRouter(tags=["grading"])


@router.post("/submissions/{submission_id}/adjustments", response_model=AdjustmentOut,
             status_code=status.HTTP_201_CREATED,
             responses={401: {}, 403: {}, 404: {}, 422: {}})
def post_adjustment(submission_id: ObjectId, body: AdjustmentIn, user: CurrentUser,
                    db: Db) -> AdjustmentOut:
    """Add ``points`` (negative to deduct) to the submission's score, saying why."""
    sub, row, staff = visible_submission(db, user, submission_id)
    if not staff:
        raise Forbidden("only the course's instructors and TAs adjust scores")
    return adjustment_out(add_adjustment(db, row, sub, user, body.points, body.comment))
