"""A script of reactive calls — on-board code reading its sensors, velocity setpoints sent
from the ground in a control loop, sense() — flown embedded and live by the tests."""

from client_api import Show, connect, current_show, parallel

show: Show = current_show()
drones = [connect(i) for i in range(show.n_drones)]
with parallel():
    for d in drones:
        d.takeoff(2.0)
lead, followers = drones[0], drones[1:]


def keep_place(start):
    """An on-board law: keep the leader where it was seen first (``start``: the leader's
    relative position then), from the drone's own reading only."""
    def law(state):
        seen = [n for n in state.reading.neighbours if n.id == lead.id]
        if not seen:
            return (0.0, 0.0, 0.0)  # the leader out of range: stop
        rel, vel = seen[0].position_m, seen[0].velocity_mps
        return tuple(0.8 * (rel[k] - start[k]) + vel[k] for k in range(3))
    return law


for f in followers:
    first = next(n for n in f.sense().neighbours if n.id == lead.id)
    f.run_onboard(keep_place(first.position_m), 0.1)
for tick in show.control_loop(0.2, duration_s=4.0):
    lead.set_velocity(1.0, 0.3 if tick.index % 5 else -0.3, 0.0)  # a weave, each second
seen = lead.sense()
print("lead sees", sorted(n.id for n in seen.neighbours), round(show.time_s, 3))
lead.set_velocity(0.0, 0.0, 0.0)
with parallel():
    for d in drones:
        d.land()
