"""Manual score adjustments: points (positive or negative) a staff member adds to a
submission's automatic score, with a comment, who and when; audit-logged in the same
transaction. The score (``server.accounts.scores``) adds every adjustment's points after the
late penalty. A student sees a submission's adjustments once they see its score."""

from __future__ import annotations

import math

from sqlalchemy.orm import Session as DbSession

from server.accounts import audit
from server.db.models import Adjustment, Assignment, Submission, User
from server.errors import InvalidInput


def add_adjustment(db: DbSession, row: Assignment, sub: Submission, author: User,
                   points: float, comment: str) -> Adjustment:
    """Record ``points`` on ``sub`` by ``author``; InvalidInput for a non-finite number or
    an empty comment (the student is owed a reason)."""
    if not math.isfinite(points):
        raise InvalidInput("points must be a finite number")
    if not comment.strip():
        raise InvalidInput("say why in the comment: the student sees it beside the score")
    adj = Adjustment(submission_id=sub.id, author_id=author.id, points=points,
                     comment=comment.strip())
    db.add(adj)
    db.flush()
    db.expire(sub, ["adjustments"])
    audit.record(db, author, "adjustment.create", target_type="submission", target_id=sub.id,
                 course_id=row.course_id, points=points, comment=adj.comment)
    return adj

