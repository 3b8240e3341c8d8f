"""Grid to ring, solved: slots by the least sum of squared distances, every drone arriving
at the same moment (speed proportional to its distance), the ring held for 3 s."""

import numpy as np

from client_api import current_show, parallel, sleep
from planner.assignment import min_sum_squares
from planner.formations import ring

FLIGHT_S = 4.0

show = current_show()
fleet = [show.connect(i) for i in range(show.n_drones)]
ring_slots = ring(len(fleet), 2.0, radius_m=6.0, plane="horizontal", center_m=(0, 0, 6)).points

with parallel():
    for d in fleet:
        d.takeoff(3.0)
airborne = np.array([d.get_position() for d in fleet])
goals = ring_slots[min_sum_squares(airborne, ring_slots).goal_of]
speeds = np.maximum(0.2, np.linalg.norm(goals - airborne, axis=1) / FLIGHT_S)
with parallel():
    for d, goal, speed in zip(fleet, goals, speeds, strict=True):
        d.set_led(255, 255, 255)
        d.goto(*goal, speed=float(speed))
sleep(3.0)
with parallel():
    for d in fleet:
        d.land()
