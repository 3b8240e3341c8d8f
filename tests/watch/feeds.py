"""A show whose frames the test pushes: what a :class:`~server.watch.show.WatchedShow` needs
(subscribe, unsubscribe), without a simulator."""

from __future__ import annotations

import threading

import numpy as np

from planner.recording import DroneState
from server.sim.engine import FrameListener
from server.sim.recorder import Frame
from server.watch.show import WatchedShow


class FrameFeed:
    """Listeners subscribed like an Engine's; :meth:`push` hands each a frame."""

    def __init__(self, n_drones: int) -> None:
        self.n_drones = n_drones
        self.listeners: list[FrameListener] = []
        self._lock = threading.Lock()

    def subscribe(self, listener: FrameListener) -> None:
        with self._lock:
            self.listeners.append(listener)

    def unsubscribe(self, listener: FrameListener) -> None:
        with self._lock:
            self.listeners = [fn for fn in self.listeners if fn != listener]

    def push(self, t_s: float, z_m: float = 5.0) -> Frame:
        """A frame of the drones in a row 3 m apart at height ``z_m``, lit green."""
        pos = np.zeros((self.n_drones, 3), np.float32)
        pos[:, 0] = 3.0 * np.arange(self.n_drones)
        pos[:, 2] = z_m
        led = np.tile(np.array([0, 255, 0], np.uint8), (self.n_drones, 1))
        frame = Frame(t_s, pos, led, np.full(self.n_drones, DroneState.FLYING, np.uint8))
        with self._lock:
            listeners = list(self.listeners)
        for fn in listeners:
            fn(frame)
        return frame

    def show(self, show_id: str = "s1", owner_id: int = 1, course_id: int | None = None
             ) -> WatchedShow:
        courses = frozenset() if course_id is None else frozenset({course_id})
        return WatchedShow(show_id, owner_id, courses, self.n_drones, self.subscribe,
                           self.unsubscribe)
