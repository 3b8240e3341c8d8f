"""One drone flies a lit square: a colour per side, a blink while it hovers, then lands.

    showlab run examples/lit_square.py
"""

from client_api import connect

drone = connect(0)
drone.takeoff(3.0)

corners = [(4.0, 0.0), (4.0, 4.0), (0.0, 4.0), (0.0, 0.0)]
colours = [(255, 0, 0), (0, 255, 0), (0, 0, 255), (255, 255, 255)]
for (x, y), (r, g, b) in zip(corners, colours, strict=True):
    drone.set_led(r, g, b)
    drone.goto(x, y, 3.0, speed=2.0)
    print(f"at corner ({x:.0f}, {y:.0f}); the drone reports {drone.get_position()}")

drone.set_led(255, 160, 0, effect="blink", period=0.5)
drone.land()
