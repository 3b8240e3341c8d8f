"""Seeded Monte Carlo evaluation of leader policies → a Markdown and a CSV table.

A policy is ``apf`` (the pure-APF leader), a shipped policy's name (``control.learn.shipped``)
or the path of a trained ``leader.zip``. Every (policy, followers, scenario) row flies
``episodes`` worlds drawn from ``seed`` (the same worlds for every policy), the leader with
followers in the default diamond (``control.learn.mission``) flying ``consensus`` (the seeds'
consensus-APF law) or ``apf`` (``control.apf_followers``, the seeds' "APF for all" baseline),
so the table is deterministic for a seed.
"""

from __future__ import annotations

from itertools import product
from pathlib import Path

import numpy as np

from control import consensus
from control.apf_followers import ApfFollowers
from control.learn.fleet import LeaderFleet
from control.learn.mission import FollowerLaw, Policy, fly
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS
from control.learn.shipped import shipped_names, shipped_path
from control.vehicles import vehicle

#: The follower laws by the names the command line uses.
FOLLOWERS = ("consensus", "apf")

COLUMNS = ("policy", "followers", "scenario", "episodes", "success_%", "collision_free_%",
           "completion_s", "formation_error_m")


def load_policy(spec: str) -> Policy:
    """``apf``, a shipped policy's name, or a Stable-Baselines3 checkpoint (greedy-ddpg and
    ddpg load alike)."""
    if spec == "apf":
        return apf_leader
    path = shipped_path(spec) or Path(spec)
    if not path.is_file():
        raise FileNotFoundError(f"no policy file {spec!r}: give 'apf', a shipped policy "
                                f"({', '.join(shipped_names())}) or the leader.zip that "
                                f"'showlab learn train' wrote")
    from stable_baselines3 import DDPG
    model = DDPG.load(path, device="cpu", custom_objects={"learning_rate": 0.0})
    return lambda obs: model.predict(obs, deterministic=True)[0].reshape(-1)


def follower_law(name: str, fleet: LeaderFleet) -> FollowerLaw:
    """The follower law ``name`` (one of ``FOLLOWERS``) for ``fleet``'s vehicle and task."""
    if name == "consensus":
        return consensus.follower_control
    if name == "apf":
        c = fleet.cfg
        return ApfFollowers(c.dt, fleet.vehicle.v_max, c.k_att, c.d_star_m, c.k_v)
    raise ValueError(f"unknown follower law {name!r}; choose one of {', '.join(FOLLOWERS)}")


def evaluate(policies: dict[str, Policy], scenarios: list[str], episodes: int, seed: int,
             vehicle_name: str = "fixed-wing", followers: tuple[str, ...] = ("consensus",)
             ) -> list[dict[str, float | str]]:
    """One row per (policy, follower law, scenario): the module's metrics over ``episodes``
    seeded worlds, leader and followers flying ``vehicle_name`` (``control.vehicles``)."""
    rows = []
    for (name, policy), law, sc in product(policies.items(), followers, scenarios):
        fleet = LeaderFleet(episodes, SCENARIOS[sc], vehicle(vehicle_name))
        o = fly(fleet, policy, seed, consensus.diamond(), law=follower_law(law, fleet))
        rows.append({"policy": name, "followers": law, "scenario": sc, "episodes": episodes,
                     "success_%": 100 * o.success.mean(),
                     "collision_free_%": 100 * o.collision_free.mean(),
                     "completion_s": float(np.nanmean(o.time_s)) if o.success.any()
                     else float("nan"),
                     "formation_error_m": float(o.formation_error_m.mean())})
    return rows


def _cell(v) -> str:
    return f"{v:.1f}" if isinstance(v, float) else str(v)


def write_tables(rows: list[dict], out: Path) -> tuple[Path, Path]:
    """``out``/eval.md and ``out``/eval.csv."""
    out.mkdir(parents=True, exist_ok=True)
    md, csv = out / "eval.md", out / "eval.csv"
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    md.write_text("\n".join(lines) + "\n")
    csv.write_text(",".join(COLUMNS) + "\n"
                   + "".join(",".join(_cell(r[c]) for c in COLUMNS) + "\n" for r in rows))
    return md, csv
