"""Lit shape, solved: the whole diamond, a colour per side, then a blink and a landing."""

from client_api import connect
from planner.formations import polygon

diamond = polygon(8, 2.0, sides=4, radius_m=4.0, plane="vertical", center_m=(0, 0, 6)).points
side_colours = [(255, 0, 0), (0, 255, 0), (0, 80, 255), (255, 255, 255)]

drone = connect(0)
drone.set_led(*side_colours[0])
drone.takeoff(2.0)
for k in [5, 6, 7, 0, 1, 2, 3, 4]:     # anticlockwise from the bottom, back to it
    drone.set_led(*side_colours[(k - 4) % 8 // 2])
    drone.goto(*diamond[k], speed=2.0)
drone.set_led(255, 160, 0, effect="blink", period=0.5)
drone.land()
