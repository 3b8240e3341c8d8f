"""Crossing swap, solved: for each leg the drones are paired with the slots by the assignment
with the least sum of squared distances (CAPT) and fly straight, all arriving at once (speed
proportional to distance): such paths never cross."""

import math

from client_api import current_show, parallel
from planner.assignment import min_sum_squares
from planner.formations import line

show = current_show()
fleet = [show.connect(i) for i in range(show.n_drones)]
row_a = line(len(fleet), 2.4, length_m=17.5, plane="vertical", center_m=(0, 0, 4)).points
legs = [(row_a, 6.0, (255, 80, 0)), (row_a + (1.5, 0.0, 3.0), 4.0, (0, 120, 255))]

with parallel():
    for d in fleet:
        d.takeoff(2.0)
for slots, seconds, colour in legs:
    positions = [d.get_position() for d in fleet]
    with parallel():
        for d, p, k in zip(fleet, positions, min_sum_squares(positions, slots).goal_of,
                           strict=True):
            d.set_led(*colour)
            d.goto(*slots[k], speed=max(0.2, math.dist(p, slots[k]) / seconds))
with parallel():
    for d in fleet:
        d.land()
