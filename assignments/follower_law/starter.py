"""Follow the leader, starter: pure pursuit. Each follower flies at the leader's velocity plus
a pull towards its slot, on board from its own sensors. It ignores the other followers and the
obstacles: it flies straight through whatever stands in its slot's way. Give it consensus and
repulsion (see README.md)."""

import numpy as np

from client_api import DroneCrashedError, current_show, parallel, sleep

LEADER = 2                                   # the grader flies it; you cannot connect to it
SLOTS = {0: (-3.0, -3.0, 0.0), 1: (-3.0, 0.0, 0.0), 3: (-6.0, 0.0, 0.0), 4: (-3.0, 3.0, 0.0)}
ALTITUDE_M = 4.0                             # the leader's altitude
LAND_AT_S = 41.0                             # the leader stops holding at 40.1 s and lands
PERIOD_S = 0.1                               # the on-board law runs at 10 Hz
K_P = 1.0                                    # 1/s: pull towards the slot

show = current_show()
followers = [show.connect(i) for i in SLOTS]


def pursuit(offset):
    """The law for the follower whose slot is ``offset`` m from the leader."""
    def law(state):
        leader = [n for n in state.reading.neighbours if n.id == LEADER]
        if not leader:
            return None                      # the leader is out of sensor range
        to_leader, rel_vel = np.array(leader[0].position_m), np.array(leader[0].velocity_mps)
        leader_vel = np.array(state.velocity_mps) + rel_vel
        return tuple(leader_vel + K_P * (to_leader + np.array(offset)))
    return law


with parallel():
    for f in followers:
        f.takeoff(ALTITUDE_M)
for f in followers:
    f.run_onboard(pursuit(SLOTS[f.id]), PERIOD_S)
sleep(LAND_AT_S - show.time_s)
for f in followers:
    try:
        f.stop_onboard()
        f.land(wait=False)
    except DroneCrashedError:
        print(f"drone {f.id} crashed")        # it hit something: nothing to land
sleep(4.0)                                    # the landings take about 2 s
