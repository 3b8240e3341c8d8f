"""Two drones fly head-on through the same point: they collide, crash and stay down.

    showlab run examples/collide.py --drones 2
"""

from client_api import DroneCrashedError, connect, parallel

a, b = connect(0), connect(1)
with parallel():
    a.takeoff(3.0)
    b.takeoff(3.0)
a.set_led(255, 0, 0)
b.set_led(0, 0, 255)

ax, ay, _ = a.get_position()
bx, by, _ = b.get_position()
try:
    with parallel():  # each flies to the other's spot: they meet in the middle
        a.goto(bx, by, 3.0, speed=3.0)
        b.goto(ax, ay, 3.0, speed=3.0)
except DroneCrashedError as exc:
    print(f"as planned, they collided: {exc}")

try:
    a.land()
except DroneCrashedError as exc:
    print(f"and a crashed drone takes no more commands: {exc}")
