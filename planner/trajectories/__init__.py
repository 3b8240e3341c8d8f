"""Transition planning: Plans (piecewise paths with LED keyframes) and the methods that make them.

Layers (each module imports only those below it): ``plan`` and ``timing`` (the data contract);
``goals`` and ``shortfall`` (the refusal of a plan that comes too close); the methods ``capt``,
``staged``, ``astar``, ``genetic``; ``methods`` (by name, and ``auto``); ``show`` (whole
flights: ``plan_show``, ``flight_plan``); ``script`` (Plan -> client_api script).
"""

from planner.ground import ground_grid
from planner.trajectories.astar import space_time_astar
from planner.trajectories.capt import straight_synchronized
from planner.trajectories.genetic import GeneticResult, genetic
from planner.trajectories.methods import METHODS, plan_transition
from planner.trajectories.plan import Plan, closest_approach, concatenate, from_moves
from planner.trajectories.script import script_text, write_script
from planner.trajectories.shortfall import SeparationShortfall
from planner.trajectories.show import ShowSpec, flight_plan, plan_show
from planner.trajectories.staged import staged

__all__ = [
    "METHODS", "GeneticResult", "Plan", "SeparationShortfall", "ShowSpec", "closest_approach",
    "concatenate", "flight_plan", "from_moves", "genetic", "ground_grid", "plan_show",
    "plan_transition", "script_text", "space_time_astar", "staged", "straight_synchronized",
    "write_script",
]
