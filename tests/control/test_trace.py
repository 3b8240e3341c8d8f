"""control.learn.trace: one seeded episode with its trajectory, the one evaluation flies."""

from __future__ import annotations

import numpy as np
import pytest

from control import consensus
from control.learn.evaluate import evaluate
from control.learn.policies import apf_leader
from control.learn.trace import trace_episode


def test_the_trace_is_deterministic_for_a_seed_and_differs_between_seeds():
    a, b = trace_episode(apf_leader, "random", 4), trace_episode(apf_leader, "random", 4)
    for field in ("leader", "followers", "slots", "repulsion", "centers", "radii", "goal"):
        np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
    for x, y in zip(vars(a.outcome).values(), vars(b.outcome).values(), strict=True):
        np.testing.assert_array_equal(x, y)  # NaN (no completion time) equals NaN here
    other = trace_episode(apf_leader, "random", 5)
    assert not np.array_equal(a.goal, other.goal)


@pytest.mark.parametrize("scenario", ["random", "small_dense"])
def test_the_trace_is_the_episode_evaluation_flies(scenario):
    trace = trace_episode(apf_leader, scenario, 7)
    row = evaluate({"apf": apf_leader}, [scenario], episodes=1, seed=7)[0]
    o = trace.outcome
    assert row["success_%"] == 100 * float(o.success[0])
    assert row["collision_free_%"] == 100 * float(o.collision_free[0])
    assert row["formation_error_m"] == pytest.approx(float(o.formation_error_m[0]))
    # the taped states are the ones scored: the mean slot error over the steps after the start
    err = np.linalg.norm(trace.followers - trace.slots, axis=-1).mean(-1)[1:].mean()
    assert err == pytest.approx(float(o.formation_error_m[0]))


def test_the_trace_starts_in_formation_at_the_origin_and_its_slots_follow_the_leader():
    trace = trace_episode(apf_leader, "random", 1)
    steps = len(trace.t_s) - 1
    assert trace.leader.shape == (steps + 1, 2) and trace.followers.shape == (steps + 1, 4, 2)
    np.testing.assert_array_equal(trace.leader[0], [0.0, 0.0])
    offs = consensus.offsets(consensus.diamond())
    np.testing.assert_allclose(trace.slots, trace.leader[:, None] + offs)
    np.testing.assert_allclose(trace.followers[0], trace.slots[0])
    if trace.outcome.success[0]:
        assert trace.outcome.time_s[0] == pytest.approx(steps * trace.dt_s)
        assert np.linalg.norm(trace.leader[-1] - trace.goal) < 2 * trace.goal_radius_m
    assert trace.repulsion.shape == (steps + 1, 5, 2) and np.isfinite(trace.repulsion).all()
