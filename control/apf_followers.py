"""The seeds' baseline followers, "APF for all": each follower flies the APF leader's law
towards its own slot, with no consensus terms.

For follower i with slot p_i = x_L + r'_i (the same offsets as ``control.consensus``):

    F_i  = F_att(x_i → p_i) + f_i
    v*_i = s_i F_i / ‖F_i‖,   s_i = min(k_v ‖x_i − p_i‖, v_max)
    u_i  = (v*_i − v_i) / dt

F_att is Khatib's attraction (``control.apf.attraction``: quadratic within d*, conic beyond),
f_i the very repulsion the consensus followers feel (``control.consensus.repulsion``), and the
speed comes from the attractive field as the leader's does (``control.learn.fleet``). What it
lacks against the consensus law is the leader's velocity (no v̂ term: a follower on its slot
asks for speed 0 while the slot moves on) and any coupling to its neighbours, which is the
difference the seeds' comparison is about. The vehicle's own limits (v_min of a fixed wing,
turn rate, acceleration) apply after u. Units m, m/s, m/s².
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from control import apf, consensus


@dataclass(frozen=True)
class ApfFollowers:
    """The law's constants: the leader task's k_att (1/s²), d* (m), k_v (1/s); v_max (m/s) the
    vehicle's top speed; dt (s) the control period the command u is held for."""

    dt: float
    v_max: float
    k_att: float = 0.02
    d_star_m: float = 50.0
    k_v: float = 0.1

    def __call__(self, x: np.ndarray, v: np.ndarray, x_leader: np.ndarray,
                 v_leader: np.ndarray, r_offsets: np.ndarray, gains: consensus.ConsensusGains,
                 centers: np.ndarray | None = None, radii: np.ndarray | None = None
                 ) -> np.ndarray:
        """u (K, n, D); the arguments as ``control.consensus.follower_control`` takes them
        (``v_leader`` unused: pure APF does not know the leader's velocity)."""
        slot = x_leader[:, None, :] + r_offsets
        f = apf.attraction(x, slot, self.k_att, self.d_star_m) + consensus.repulsion(
            x, x_leader, gains, centers, radii)
        norm = np.linalg.norm(f, axis=-1, keepdims=True)
        speed = np.minimum(self.k_v * np.linalg.norm(x - slot, axis=-1, keepdims=True),
                           self.v_max)
        want = speed * f / np.maximum(norm, apf.R_MIN)
        return (want - v) / self.dt
