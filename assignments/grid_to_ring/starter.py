"""Grid to ring, starter: 16 drones rise from their 4 x 4 grid and form a ring. Drone i simply
takes slot i, so paths cross in the middle. Give each drone a slot that keeps every pair
apart (see README.md), and hold the ring before landing."""

from client_api import current_show, parallel, sleep
from planner.formations import ring

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
slots = ring(show.n_drones, 2.0, radius_m=6.0, plane="horizontal", center_m=(0, 0, 6)).points

with parallel():
    for d in drones:
        d.takeoff(3.0)
        d.set_led(40, 40, 255)
with parallel():
    for d in drones:
        d.goto(*slots[d.id], speed=3.0)
sleep(1.0)
with parallel():
    for d in drones:
        d.land()
