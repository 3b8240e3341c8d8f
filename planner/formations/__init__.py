"""Formations: N points in space with a colour each, and the generators that make them."""

from planner.formations.base import Formation

__all__ = ["Formation"]
