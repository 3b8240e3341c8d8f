"""Link dropouts, solved: every command is sent to all drones at once and each one the link
gave up on (LinkLostError) is sent again, so one lost packet never ends the show. A drone in
failsafe (FailsafeError: it lands by itself) is left out of the rest of the show."""

from client_api import FailsafeError, LinkLostError, current_show, sleep
from planner.assignment import min_sum_squares
from planner.formations import ring

RESENDS = 20

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
slots = ring(show.n_drones, 2.0, radius_m=5.0, plane="horizontal", center_m=(0, 0, 5)).points
slots = slots[min_sum_squares(show.home_positions, slots).goal_of]  # slots[i]: drone i's


def out_of_show(drone, why):
    print(f"drone {drone.id} is out of the show: {why}")
    drones.remove(drone)


def all_drones(order):
    """``order(drone, wait=False)`` for every drone at once, then each failed one again."""
    todo = list(drones)
    for _ in range(RESENDS):
        handles = {}
        for d in todo:
            try:
                handles[d] = order(d, wait=False)
            except FailsafeError as exc:
                out_of_show(d, exc)
        todo = []
        for d, handle in handles.items():
            try:
                handle.wait()
            except LinkLostError:
                todo.append(d)
            except FailsafeError as exc:
                out_of_show(d, exc)
        if not todo:
            return
        print(f"resending to drones {[d.id for d in todo]}")
    raise LinkLostError(f"drones {[d.id for d in todo]} unreachable after {RESENDS} resends")


all_drones(lambda d, wait: d.set_led(0, 255, 120, wait=wait))
all_drones(lambda d, wait: d.takeoff(2.0, wait=wait))
all_drones(lambda d, wait: d.goto(*slots[d.id], speed=2.0, wait=wait))
sleep(2.0)
all_drones(lambda d, wait: d.land(wait=wait))
