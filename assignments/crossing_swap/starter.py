"""Crossing swap, starter: row A forms well; the swap into row B pairs each drone with the
nearest free slot, greedily. Run it, read the report's hotspots, then replace the greedy
pairing of step 2 with one that keeps every pair apart (see README.md)."""

import math

from client_api import current_show, parallel
from planner.assignment import greedy, min_sum_squares
from planner.formations import line

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
row_a = line(show.n_drones, 2.4, length_m=17.5, plane="vertical", center_m=(0, 0, 4)).points
row_b = row_a + (1.5, 0.0, 3.0)


def fly_to(slots, seconds):
    """Each drone in a straight line to its slot; arrival after about ``seconds``."""
    start = [d.get_position() for d in drones]
    with parallel():
        for drone, p, q in zip(drones, start, slots, strict=True):
            drone.goto(*q, speed=max(0.2, math.dist(p, q) / seconds))


# step 1 (given): take off, and form row A
with parallel():
    for d in drones:
        d.takeoff(2.0)
        d.set_led(255, 80, 0)
fly_to(row_a[min_sum_squares([d.get_position() for d in drones], row_a).goal_of], 6.0)

# step 2 (yours): swap into row B. Greedy pairs the closest drone and slot first...
for d in drones:
    d.set_led(0, 120, 255)
fly_to(row_b[greedy([d.get_position() for d in drones], row_b).goal_of], 4.0)

with parallel():
    for d in drones:
        d.land()
