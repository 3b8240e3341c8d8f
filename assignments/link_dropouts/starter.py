"""Link dropouts, starter: the show as if the radio never failed. Any command the link gives
up on raises LinkLostError and ends the script; the grader then lands every drone. Make the
show survive the hidden lossy scenarios (see README.md)."""

from client_api import current_show, parallel, sleep
from planner.assignment import min_sum_squares
from planner.formations import ring

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
slots = ring(show.n_drones, 2.0, radius_m=5.0, plane="horizontal", center_m=(0, 0, 5)).points
slots = slots[min_sum_squares(show.home_positions, slots).goal_of]  # slots[i]: drone i's

with parallel():
    for d in drones:
        d.takeoff(2.0)
        d.set_led(0, 255, 120)
# each drone flies out to its ring slot
with parallel():
    for d in drones:
        d.goto(*slots[d.id], speed=2.0)
sleep(2.0)
with parallel():
    for d in drones:
        d.land()
