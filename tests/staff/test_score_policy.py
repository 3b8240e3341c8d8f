"""An assignment says which finished submission its gradebook column counts: the best
(default) or the latest; ``policy=`` overrides it for every column."""

from __future__ import annotations

from sqlalchemy import select

from server.accounts.gradebook import build_gradebook
from server.accounts.submissions import create_submission
from server.db.engine import make_engine, make_session_factory, transaction
from server.db.models import Assignment, Course, RunStatus, ScorePolicy, Submission, User
from tests.server.seed import seed_world


def grade(sub: Submission, score: float) -> None:
    for run in sub.runs:
        run.status, run.score, run.max_score = RunStatus.DONE, score, 100.0


def test_the_assignment_says_best_or_latest(tmp_path) -> None:
    url = f"sqlite:///{tmp_path / 'db.sqlite'}"
    world = seed_world(url)
    engine = make_engine(url)
    with transaction(make_session_factory(engine)) as db:
        course = db.get(Course, world.courses["course-a"])
        row = db.get(Assignment, world.assignments["course-a", "crossing_swap"])
        assert row.score_policy == ScorePolicy.BEST  # the default, also for old rows
        stu = db.scalar(select(User).where(User.username == "stu_a"))
        first = db.get(Submission, world.submissions["stu_a"])
        grade(first, 80.0)
        second = create_submission(db, row, stu, "print('v2')\n")
        grade(second, 30.0)
        db.flush()

        def cell(policy=None) -> tuple[float, int]:  # noqa: ANN001
            e = build_gradebook(db, course, policy).entries[stu.id, row.id]
            return e.score, e.version

        assert cell() == (80.0, 1)
        row.score_policy = ScorePolicy.LATEST
        assert cell() == (30.0, 2)
        assert cell("best") == (80.0, 1)
    engine.dispose()
