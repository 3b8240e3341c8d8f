"""The same follower law flown on board and from the ground, through a link that loses 30 %.

A leader flies a square with gotos; four followers keep a formation behind it with one law,

    v_i = v_L + k_p (x_L + r_i - x_i) + repulsion from neighbours closer than r_safe,

run either **on board** (``drone.run_onboard``: the drone's own sensing, no link) or **from
the ground** (``show.control_loop``: telemetry reads and ``set_velocity`` through the TDMA
link, with its latency and its losses). The table compares formation error and separation::

    python examples/onboard_vs_ground.py            # the table in docs/reactive-control.md
    python examples/onboard_vs_ground.py --fidelity kinematic --seed 3
"""

from __future__ import annotations

import argparse

import numpy as np

from client_api import DroneCrashedError, DroneError, Show

#: Each follower's slot relative to the leader (east, north, up), m: a diamond behind it.
OFFSETS = np.array([(-3.0, 3.0, 0.0), (-3.0, -3.0, 0.0), (-6.0, 0.0, 0.0), (-3.0, 0.0, 0.0)])
ALTITUDE_M = 3.0
SQUARE_M = 12.0  # the leader's square, side length
LEADER_SPEED_MPS = 3.0
PERIOD_S = 0.1  # both controllers run at 10 Hz
K_P = 2.5  # 1/s: gain on the slot error
R_SAFE_M = 1.5  # repulsion acts closer than this
K_REP = 2.0  # m^2/s: repulsion strength
#: A slow radio: 10 ms slots (60 ms frames for 5 drones), 50 ms latency.
LINK = {"slot_s": 0.01, "latency_s": 0.05}


def follower_velocity(to_leader: np.ndarray, leader_vel: np.ndarray, offset: np.ndarray,
                      to_neighbours: np.ndarray) -> tuple[float, float, float]:
    """The law: ``to_leader`` (3,) m is the leader minus the follower, ``leader_vel`` (3,)
    m/s the leader's velocity, ``to_neighbours`` (k, 3) m every other drone minus the
    follower. Returns the velocity setpoint, m/s."""
    u = leader_vel + K_P * (to_leader + offset)
    d = np.linalg.norm(to_neighbours, axis=1)
    close = (d < R_SAFE_M) & (d > 1e-6)
    if close.any():  # push away, growing as 1/d - 1/r_safe (Khatib's potential's gradient)
        push = K_REP * (1.0 / d[close] - 1.0 / R_SAFE_M) / d[close] ** 2
        u -= (push[:, None] * to_neighbours[close]).sum(axis=0)
    return tuple(float(c) for c in u)


def onboard_law(offset: np.ndarray):
    """The law as an on-board controller: everything from the drone's own sensors."""

    def law(state):
        leader = [n for n in state.reading.neighbours if n.id == 0]
        if not leader:
            return None  # the leader is out of sensor range: keep the last setpoint
        (n,) = leader
        to_leader = np.array(n.position_m)
        leader_vel = np.array(state.velocity_mps) + np.array(n.velocity_mps)
        others = np.array([m.position_m for m in state.reading.neighbours]).reshape(-1, 3)
        return follower_velocity(to_leader, leader_vel, offset, others)

    return law


def fly(mode: str, loss: float, fidelity: str, seed: int):
    """One flight: ``mode`` is ``onboard`` or ``ground``; returns (recording, start, end, show)."""
    show = Show.local(n_drones=5, seed=seed, fidelity=fidelity, link={**LINK, "loss_prob": loss},
                      time_limit_s=200.0)
    drones = [show.connect(i) for i in range(5)]
    leader, followers = drones[0], drones[1:]
    with show.parallel():  # each at its own altitude, so the moves into the slots never cross
        for d in drones:
            d.takeoff(ALTITUDE_M + d.id)
    leader.goto(*(show.home_positions[0] + (0.0, 0.0, ALTITUDE_M)))
    start = np.array(leader.get_position())
    with show.parallel():
        for f, r in zip(followers, OFFSETS, strict=True):
            f.goto(*(start + r + (0.0, 0.0, f.id)))
    with show.parallel():
        for f, r in zip(followers, OFFSETS, strict=True):
            f.goto(*(start + r))
    corners = start + SQUARE_M * np.array([(1, 0, 0), (1, 1, 0), (0, 1, 0), (0, 0, 0)])
    t_start = show.time_s
    legs = [leader.goto(*c, speed=LEADER_SPEED_MPS, wait=False) for c in corners]
    if mode == "onboard":
        for f, r in zip(followers, OFFSETS, strict=True):
            f.run_onboard(onboard_law(r), PERIOD_S)
        while not _finished(legs[-1]):
            show.sleep(PERIOD_S)
        for f in followers:
            f.stop_onboard()
    else:
        for _ in show.control_loop(PERIOD_S):
            seen = [d.get_telemetry() for d in drones]  # round trips: they cost show time
            pos = np.array([t.position_m for t in seen])
            lead_v = np.array(seen[0].velocity_mps)
            for k, (f, r) in enumerate(zip(followers, OFFSETS, strict=True), start=1):
                try:
                    f.set_velocity(*follower_velocity(pos[0] - pos[k], lead_v, r,
                                                      np.delete(pos, k, axis=0) - pos[k]))
                except DroneCrashedError:
                    pass  # it collided (its last report may not say so yet)
            if _finished(legs[-1]):
                break
    t_end = show.time_s
    return show.finish(), t_start, t_end, show


def _finished(leg) -> bool:
    """The leader's last leg is over: done, or failed (a collision crashed the leader)."""
    try:
        return leg.done()
    except DroneError:
        return True


def measure(recording, t_start: float, t_end: float) -> dict[str, float]:
    """Formation error (mean and max over followers and samples, m) and the minimum distance
    between any two drones (m) while the leader flew its square; crashes."""
    window = (recording.t >= t_start) & (recording.t <= t_end)
    pos = recording.pos[window].astype(np.float64)
    slots = pos[:, :1, :] + OFFSETS[None, :, :]
    err = np.linalg.norm(pos[:, 1:, :] - slots, axis=2)
    gaps = np.linalg.norm(pos[:, :, None, :] - pos[:, None, :, :], axis=3)
    gaps[:, np.arange(5), np.arange(5)] = np.inf
    crashes = sum(1 for e in recording.events if e.kind == "crash")
    return {"mean_err_m": float(err.mean()), "max_err_m": float(err.max()),
            "min_sep_m": float(gaps.min()), "crashes": crashes}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fidelity", default="dynamic", choices=["dynamic", "kinematic"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--loss", type=float, default=0.3)
    args = parser.parse_args()
    print(f"fidelity {args.fidelity}, seed {args.seed}, link slot {LINK['slot_s'] * 1e3:g} ms, "
          f"latency {LINK['latency_s'] * 1e3:g} ms; law at {1 / PERIOD_S:g} Hz")
    print("| where the law runs | loss | formation error mean / max (m) | min separation (m) "
          "| crashes | setpoints lost |")
    print("|---|---|---|---|---|---|")
    for mode, loss in (("onboard", args.loss), ("ground", 0.0), ("ground", args.loss)):
        recording, t0, t1, show = fly(mode, loss, args.fidelity, args.seed)
        m = measure(recording, t0, t1)
        stream = show.transport.engine.link.stream
        lost = f"{int(stream.lost.sum())} of {int(stream.sent.sum())}" if mode == "ground" \
            else "none sent"
        print(f"| {'on board' if mode == 'onboard' else 'ground'} | {loss:.0%} | "
              f"{m['mean_err_m']:.2f} / {m['max_err_m']:.2f} | {m['min_sep_m']:.2f} | "
              f"{m['crashes']} | {lost} |")


if __name__ == "__main__":
    main()
