"""Transition planning: Plans (piecewise paths with LED keyframes) and the methods that make them.

``straight_synchronized`` (CAPT), ``staged``, ``space_time_astar`` and ``genetic`` plan one
transition; ``plan_show`` plans a whole show (takeoff, formations, landing).
"""

from planner.trajectories.astar import space_time_astar
from planner.trajectories.capt import straight_synchronized
from planner.trajectories.genetic import GeneticResult, genetic
from planner.trajectories.methods import METHODS, plan_transition
from planner.trajectories.plan import Plan, concatenate, from_moves
from planner.trajectories.show import ShowSpec, flight_plan, ground_grid, plan_show
from planner.trajectories.staged import staged

__all__ = [
    "METHODS", "GeneticResult", "Plan", "ShowSpec", "concatenate", "flight_plan", "from_moves",
    "genetic", "ground_grid", "plan_show", "plan_transition", "space_time_astar", "staged",
    "straight_synchronized",
]
