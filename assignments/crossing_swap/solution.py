"""Crossing swap, solved: the drones are paired with the row's slots by the assignment with
the least sum of squared distances (CAPT), and fly there together, arriving at once."""

import math

from client_api import current_show, parallel
from planner.assignment import min_sum_squares
from planner.formations import line

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
row_a = line(show.n_drones, 2.4, length_m=17.5, plane="vertical", center_m=(0, 0, 4)).points
row_b = row_a + (1.5, 0.0, 3.0)


def fly_together(goals, seconds):
    """Every drone to goals[its slot] in a straight line, all arriving after ``seconds``."""
    here = [d.get_position() for d in drones]
    with parallel():
        for d, p, g in zip(drones, here, goals, strict=True):
            speed = max(0.2, math.dist(p, g) / seconds)
            d.goto(*g, speed=speed)


with parallel():
    for d in drones:
        d.takeoff(2.0)
        d.set_led(255, 80, 0)
home = [d.get_position() for d in drones]
fly_together(row_a[min_sum_squares(home, row_a).goal_of], 6.0)
here = [d.get_position() for d in drones]
for d in drones:
    d.set_led(0, 120, 255)
fly_together(row_b[min_sum_squares(here, row_b).goal_of], 4.0)
with parallel():
    for d in drones:
        d.land()
