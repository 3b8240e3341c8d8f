"""16 drones rise from their 4 x 4 ground grid and form a ring, all together.

    showlab run examples/grid_to_ring.py --drones 16
"""

import math

from client_api import current_show, parallel, sleep

show = current_show()
drones = [show.connect(i) for i in range(show.n_drones)]
home = show.home_positions

# Drones take ring slots in the order of their bearing from the centre, the first slot at the
# first drone's own bearing: everyone flies outwards and no two paths cross.
bearings = [math.atan2(y, x) for x, y, _ in home]
order = sorted(range(len(drones)), key=lambda i: bearings[i])
start_angle = bearings[order[0]]
radius = max(6.0, 2.5 * len(drones) / (2 * math.pi))  # at least 2.5 m between neighbours

with parallel():
    for d in drones:
        d.takeoff(3.0)
        d.set_led(40, 40, 255)

with parallel():
    for slot, i in enumerate(order):
        angle = start_angle + 2 * math.pi * slot / len(drones)
        drones[i].goto(radius * math.cos(angle), radius * math.sin(angle), 6.0, speed=3.0)
        hue = slot / len(drones)
        drones[i].set_led(int(255 * (1 - hue)), int(255 * hue), 200, effect="pulse", period=2.0)

sleep(3.0)
with parallel():
    for d in drones:
        d.set_led(255, 255, 255, effect="rainbow", period=3.0)
        d.land()
