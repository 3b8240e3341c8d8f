"""Lit shape, starter: one drone traces the lit diamond, but only half of it so far.
Finish the outline (see README.md): every point of the diamond, lit, then land."""

from client_api import connect
from planner.formations import polygon

diamond = polygon(8, 2.0, sides=4, radius_m=4.0, plane="vertical", center_m=(0, 0, 6)).points

drone = connect(0)
drone.set_led(255, 200, 0)
drone.takeoff(2.0)                    # the bottom point, right above the drone
for x, y, z in diamond[[5, 6, 7, 0]]:  # up the right-hand side to the top
    drone.goto(x, y, z, speed=2.0)
drone.land()
