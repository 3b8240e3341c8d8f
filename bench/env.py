"""Leader-env steps per second: K worlds as one fleet vs the same env one world at a time.

For the fixed wing (kinematic) and the point-mass quadrotor (dynamic), 1 and 64 worlds: the
vectorized ``LeaderVectorEnv`` (one numpy call per step for all K) against K single-world
``LeaderEnv`` stepped in a Python loop, in the same run. Random actions; ended worlds reset.
Prints JSON lines ``{"vehicle", "worlds", "mode", "env_steps_per_s"}``; goal ≥ 20 000 env
steps/s for 64 kinematic worlds. Usage: python -m bench.env [--seconds S]
"""

from __future__ import annotations

import argparse
import itertools
import json
import time

import numpy as np

from control.fixed_wing import FixedWing
from control.learn.env import LeaderEnv, LeaderVectorEnv
from control.point_mass import PointMass


def _rate(step, worlds: int, seconds: float) -> float:
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        step()
        n += 1
    return n * worlds / (time.perf_counter() - t0)


def vectorized(vehicle, worlds: int, seconds: float) -> float:
    env = LeaderVectorEnv(worlds, vehicle=vehicle)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-1, 1, (256, worlds, 1)).astype(np.float32)
    i = itertools.count()
    return _rate(lambda: env.step(actions[next(i) % 256]), worlds, seconds)


def one_at_a_time(vehicle, worlds: int, seconds: float) -> float:
    envs = [LeaderEnv(vehicle=vehicle) for _ in range(worlds)]
    for s, e in enumerate(envs):
        e.reset(seed=s)
    action = np.zeros(1, dtype=np.float32)

    def step():
        for e in envs:
            _, _, term, trunc, _ = e.step(action)
            if term or trunc:
                e.reset()
    return _rate(step, worlds, seconds)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=2.0, help="per measurement")
    args = parser.parse_args()
    for name, vehicle in (("fixed_wing", FixedWing()), ("point_mass", PointMass())):
        for worlds in (1, 64):
            for mode, fn in (("vectorized", vectorized), ("one_at_a_time", one_at_a_time)):
                rate = fn(vehicle, worlds, args.seconds)
                print(json.dumps({"vehicle": name, "worlds": worlds, "mode": mode,
                                  "env_steps_per_s": round(rate)}), flush=True)


if __name__ == "__main__":
    main()
