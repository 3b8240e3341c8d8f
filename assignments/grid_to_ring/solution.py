"""Grid to ring, solved: slots by the least sum of squared distances, every drone arriving
at the same moment (speed proportional to its distance), the ring held for 3 s."""

import math

from client_api import current_show, parallel, sleep
from planner.assignment import min_sum_squares
from planner.formations import ring

FLIGHT_S = 4.0

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
slots = ring(show.n_drones, 2.0, radius_m=6.0, plane="horizontal", center_m=(0, 0, 6)).points

with parallel():
    for d in drones:
        d.takeoff(3.0)
        d.set_led(40, 40, 255)
here = [d.get_position() for d in drones]
goals = slots[min_sum_squares(here, slots).goal_of]
with parallel():
    for d, p, g in zip(drones, here, goals, strict=True):
        d.goto(*g, speed=max(0.2, math.dist(p, g) / FLIGHT_S))
        d.set_led(255, 255, 255)
sleep(3.0)
with parallel():
    for d in drones:
        d.land()
