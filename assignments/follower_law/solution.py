"""Follow the leader, solution: the consensus + artificial-potential-field law of the seeds,
run on board at 10 Hz from each follower's own sensors (no radio link, so no delay, no loss).

For follower i, with x̂_i = x_i − (x_L + r'_i) and v̂_i = v_i − v_L:

    u_i = −Σ_j b_ij [γ0 (x̂_i − x̂_j) + γ1 (v̂_i − v̂_j)] − [γ0 x̂_i + γ1 v̂_i] + f_i

b_ij = 1 for the followers j it senses, f_i the Khatib repulsion from every drone and the
nearest obstacle within r0. Everything comes from ``state.reading`` (positions and velocities
relative to the follower): x̂_i = −(p_L − p_i) − r'_i, x̂_i − x̂_j = −(p_j − p_i) − (r'_i − r'_j),
v̂_i − v̂_j = −(v_j − v_i). u_i is an acceleration, m/s²; the setpoint is v_i + u_i T."""

import numpy as np

from client_api import current_show, parallel, sleep

LEADER = 2
SLOTS = {0: (-3.0, -3.0, 0.0), 1: (-3.0, 0.0, 0.0), 3: (-6.0, 0.0, 0.0), 4: (-3.0, 3.0, 0.0)}
ALTITUDE_M = 4.0
LAND_AT_S = 41.0
PERIOD_S = 0.1
GAMMA0, GAMMA1 = 0.8, 1.6        # 1/s², 1/s: consensus gains on position and velocity errors
K_DRONE, R0_DRONE = 2.0, 1.6     # repulsion between drones: k (m³/s²) and r0 (m)
K_OBST, R0_OBST = 20.0, 3.5      # repulsion from the obstacle surface
MAX_ACCEL = 30.0                 # m/s²: the repulsion is capped (it grows as 1/r³)


def repulsion(rel, k, r0):
    """Khatib: −∇ ½ k (1/r − 1/r0)² for the points ``rel`` (n, 3) m relative to the drone,
    within r0; an acceleration (3,) pointing away."""
    rel = np.asarray(rel, dtype=float).reshape(-1, 3)
    r = np.linalg.norm(rel, axis=1)
    near = (r < r0) & (r > 1e-6)
    mag = k * (1.0 / r[near] - 1.0 / r0) / r[near] ** 2
    return -(mag[:, None] * rel[near] / r[near][:, None]).sum(axis=0)


def around(obstacle, to_slot, k, r0):
    """A push along the obstacle's surface (horizontal), to the side the slot lies on, as
    strong as the repulsion times how squarely the obstacle stands in the way (0 when it is
    beside or behind): a follower meeting an obstacle head-on slides past it instead of
    stopping where repulsion and attraction cancel (APF's local minimum)."""
    if not obstacle:
        return np.zeros(3)
    p = np.asarray(obstacle[0], dtype=float)
    r, reach = np.linalg.norm(p), np.linalg.norm(to_slot)
    if not (1e-6 < r < r0 and reach > 1e-6):
        return np.zeros(3)
    ahead = float(p @ to_slot) / (r * reach)
    if ahead <= 0:
        return np.zeros(3)
    left = to_slot[0] * p[1] - to_slot[1] * p[0] > 0   # the obstacle lies left of the way
    side = np.array([p[1], -p[0], 0.0]) if left else np.array([-p[1], p[0], 0.0])
    return ahead * k * (1.0 / r - 1.0 / r0) / r**2 * side / max(np.linalg.norm(side), 1e-6)


def consensus_apf(me):
    offset = np.array(SLOTS[me])

    def law(state):
        seen = {n.id: n for n in state.reading.neighbours}
        if LEADER not in seen:
            return None
        lead = seen[LEADER]
        x_hat = -np.array(lead.position_m) - offset
        v_hat = -np.array(lead.velocity_mps)
        u = -(GAMMA0 * x_hat + GAMMA1 * v_hat)
        for j, n in seen.items():
            if j in SLOTS:
                dx = -np.array(n.position_m) - (offset - np.array(SLOTS[j]))
                dv = -np.array(n.velocity_mps)
                u -= GAMMA0 * dx + GAMMA1 * dv
        f = repulsion([n.position_m for n in seen.values()], K_DRONE, R0_DRONE)
        seen_obstacles = [o.point_m for o in state.reading.obstacles]
        f += repulsion(seen_obstacles, K_OBST, R0_OBST)
        f += around(seen_obstacles, -x_hat, K_OBST, R0_OBST)
        norm = np.linalg.norm(f)
        u += f if norm <= MAX_ACCEL else f * (MAX_ACCEL / norm)
        return tuple(np.array(state.velocity_mps) + PERIOD_S * u)
    return law


def fly():
    """Take off, let the on-board laws fly the followers behind the leader, land after it."""
    show = current_show()
    followers = {i: show.connect(i) for i in SLOTS}
    with parallel():
        for f in followers.values():
            f.takeoff(ALTITUDE_M)
    for i, f in followers.items():
        f.run_onboard(consensus_apf(i), PERIOD_S)
    sleep(LAND_AT_S - show.time_s)     # the laws run on board meanwhile
    for f in followers.values():
        f.stop_onboard()
    with parallel():
        for f in followers.values():
            f.land()


fly()
