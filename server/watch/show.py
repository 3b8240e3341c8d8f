"""What the watch registry needs to know about a live show: :class:`WatchedShow`.

The live sessions (``server/sessions``) describe each running show with one of these when they
register it; the registry never reaches into the session itself. Frames arrive through
``subscribe``: ``listener(frame)`` is called on the simulation's thread at the record rate
with a :class:`server.sim.recorder.Frame` (``t_s`` s, ``pos`` (N,3) float32 m, ``led`` (N,3)
uint8, ``state`` (N,) uint8) until ``unsubscribe(listener)``. Both may be called from any
thread. A session whose simulator runs in another process forwards its frames through a queue
and passes functions that add and remove listeners of its own.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from planner.limits import Geofence, ScoringParams
from planner.obstacles import Cylinder, Sphere

if TYPE_CHECKING:  # the course server imports this module; the simulator only when it flies
    from server.sim.engine import Engine, FrameListener


@dataclass(frozen=True)
class WatchedShow:
    """A live show as the watchers see it.

    ``id`` is the session id of ``/sessions/{id}/view`` (letters, digits, ``-`` and ``_``);
    ``owner_id`` the user id of the session's owner; ``course_ids`` the courses whose staff
    may watch too (empty: only the owner and admins). ``params`` and ``geofence`` are what the
    viewer scores and draws against (proximity colours, the fence box); ``obstacles`` the
    show's obstacles it draws (the engine's ``config.world_obstacles``).
    """

    id: str
    owner_id: int
    course_ids: frozenset[int]
    n_drones: int
    subscribe: Callable[[FrameListener], None] = field(repr=False)
    unsubscribe: Callable[[FrameListener], None] = field(repr=False)
    params: ScoringParams = field(default_factory=ScoringParams)
    geofence: Geofence = field(default_factory=Geofence)
    obstacles: tuple[Cylinder | Sphere, ...] = ()

    def __post_init__(self) -> None:
        if not self.id or not all(c.isascii() and (c.isalnum() or c in "-_") for c in self.id):
            raise ValueError(f"session id {self.id!r}: use letters, digits, '-' and '_' only "
                             "(it is a part of the /sessions/{id}/view address)")
        if self.n_drones < 1:
            raise ValueError(f"a watched show needs at least one drone, not {self.n_drones}")

    @classmethod
    def of_engine(cls, id: str, engine: Engine, *, owner_id: int,
                  course_ids: Iterable[int] = (), params: ScoringParams | None = None
                  ) -> WatchedShow:
        """The show flown by ``engine`` in this process (frames from its frame listeners,
        the geofence from its configuration)."""
        return cls(id=id, owner_id=owner_id, course_ids=frozenset(course_ids),
                   n_drones=engine.n_drones,
                   subscribe=engine.add_frame_listener,
                   unsubscribe=engine.remove_frame_listener,
                   params=params or ScoringParams(), geofence=engine.config.geofence,
                   obstacles=engine.config.world_obstacles)

    @classmethod
    def of_hub(cls, id: str, hub, *, n_drones: int, owner_id: int,
               course_ids: Iterable[int] = (), params: ScoringParams | None = None,
               geofence: Geofence | None = None,
               obstacles: tuple[Cylinder | Sphere, ...] = ()) -> WatchedShow:
        """A show whose frames are published to ``hub`` (a live session's frame hub, whose
        simulator may run in another thread or process); see :mod:`server.watch.feed`."""
        from server.watch.feed import HubFeed

        feed = HubFeed(hub)
        return cls(id=id, owner_id=owner_id, course_ids=frozenset(course_ids), n_drones=n_drones,
                   subscribe=feed.subscribe, unsubscribe=feed.unsubscribe,
                   params=params or ScoringParams(), geofence=geofence or Geofence(),
                   obstacles=obstacles)
