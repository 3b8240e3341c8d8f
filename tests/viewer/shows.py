"""Small synthetic shows for the viewer tests: a ring of drones, optionally with a near miss."""

from __future__ import annotations

import numpy as np

from planner.recording import DroneState, Recording

RATE_HZ = 25.0
#: LED colour of the ring drones: pure green, far from every hotspot colour.
RING_RGB = (0, 255, 0)
#: A cool palette (no red in it, so it never looks like a hotspot), cycled along the ring.
COOL_PALETTE = np.array([[0, 255, 0], [0, 220, 255], [70, 110, 255], [0, 255, 170],
                         [150, 90, 255]], dtype=np.uint8)


def ring_show(n: int = 12, samples: int = 100, radius_m: float = 8.0, altitude_m: float = 10.0,
              near_miss_m: float | None = None, palette: np.ndarray | None = None) -> Recording:
    """``n`` drones circling slowly at ``altitude_m``, lit :data:`RING_RGB` (or cycling through
    ``palette``). With ``near_miss_m``, drone 1 closes in on drone 0 until they are
    ``near_miss_m`` apart at the middle sample, then backs off."""
    t = np.arange(samples) / RATE_HZ
    angle = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)[None, :] + 0.05 * t[:, None]
    pos = np.stack([radius_m * np.cos(angle), radius_m * np.sin(angle),
                    np.full_like(angle, altitude_m)], axis=2)
    if near_miss_m is not None:
        gap0 = np.linalg.norm(pos[:, 1] - pos[:, 0], axis=1)  # constant on the ring
        closeness = 1.0 - np.abs(t - t[samples // 2]) / t[samples // 2]
        want = gap0 - closeness * (gap0 - near_miss_m)
        direction = (pos[:, 1] - pos[:, 0]) / gap0[:, None]
        pos[:, 1] = pos[:, 0] + direction * want[:, None]
    vel = np.gradient(pos, t, axis=0)
    colors = np.array([RING_RGB], np.uint8) if palette is None else palette
    led = np.broadcast_to(colors[np.arange(n) % len(colors)], (samples, n, 3)).copy()
    state = np.full((samples, n), DroneState.FLYING, np.uint8)
    link = {"sent": np.arange(n) + 10, "delivered": np.arange(n) + 9, "lost": np.ones(n),
            "resent": np.ones(n), "failed": np.zeros(n), "latency_mean_s": np.full(n, 0.025)}
    return Recording(t, pos, vel, led, state, meta={"sample_rate_hz": RATE_HZ}, link=link,
                     targets=pos[-1].astype(np.float64))
