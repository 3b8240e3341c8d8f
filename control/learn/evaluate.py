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
from control.learn.mission import FollowerLaw, Outcome, Policy, fly
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS
from control.learn.shipped import shipped_names, shipped_path
from control.vehicles import vehicle

#: The follower laws by the names the command line uses.
FOLLOWERS = ("consensus", "apf")

COLUMNS = ("policy", "followers", "scenario", "episodes", "success_%", "collision_free_%",
           "completion_s", "formation_error_m", "formation_rms_m", "leader_clearance_m")
#: ``episodes.csv``: one line per episode (``Outcome``'s fields).
EPISODE_COLUMNS = ("policy", "followers", "scenario", "episode", "success", "collision_free",
                   "time_s", "formation_error_m", "formation_rms_m", "leader_clearance_m")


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


def fly_all(policies: dict[str, Policy], scenarios: list[str], episodes: int, seed: int,
            vehicle_name: str = "fixed-wing", followers: tuple[str, ...] = ("consensus",)
            ) -> list[tuple[str, str, str, Outcome]]:
    """(policy, follower law, scenario, ``Outcome``) for every combination: ``episodes``
    worlds drawn from ``seed`` each, leader and followers flying ``vehicle_name``."""
    flown = []
    for (name, policy), law, sc in product(policies.items(), followers, scenarios):
        fleet = LeaderFleet(episodes, SCENARIOS[sc], vehicle(vehicle_name))
        flown.append((name, law, sc, fly(fleet, policy, seed, consensus.diamond(),
                                         law=follower_law(law, fleet))))
    return flown


def summarize(flown: list[tuple[str, str, str, Outcome]]) -> list[dict[str, float | str]]:
    """One ``COLUMNS`` row per ``fly_all`` entry; the leader's clearance is the mean over
    episodes of each episode's minimum."""
    rows = []
    for name, law, sc, o in flown:
        rows.append({"policy": name, "followers": law, "scenario": sc,
                     "episodes": len(o.success),
                     "success_%": 100 * o.success.mean(),
                     "collision_free_%": 100 * o.collision_free.mean(),
                     "completion_s": float(np.nanmean(o.time_s)) if o.success.any()
                     else float("nan"),
                     "formation_error_m": float(o.formation_error_m.mean()),
                     "formation_rms_m": float(o.formation_rms_m.mean()),
                     "leader_clearance_m": float(o.leader_clearance_m.mean())})
    return rows


def evaluate(policies: dict[str, Policy], scenarios: list[str], episodes: int, seed: int,
             vehicle_name: str = "fixed-wing", followers: tuple[str, ...] = ("consensus",)
             ) -> list[dict[str, float | str]]:
    """One row per (policy, follower law, scenario): ``summarize(fly_all(...))``."""
    return summarize(fly_all(policies, scenarios, episodes, seed, vehicle_name, followers))


def _cell(v) -> str:
    return f"{v:.1f}" if isinstance(v, float) else str(v)


def write_tables(rows: list[dict], out: Path,
                 flown: list[tuple[str, str, str, Outcome]] | None = None) -> tuple[Path, Path]:
    """``out``/eval.md and ``out``/eval.csv (returned), and with ``flown`` (``fly_all``'s
    result) ``out``/episodes.csv, one line per episode."""
    out.mkdir(parents=True, exist_ok=True)
    md, csv = out / "eval.md", out / "eval.csv"
    lines = ["| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    lines += ["| " + " | ".join(_cell(r[c]) for c in COLUMNS) + " |" for r in rows]
    md.write_text("\n".join(lines) + "\n")
    csv.write_text(",".join(COLUMNS) + "\n"
                   + "".join(",".join(_cell(r[c]) for c in COLUMNS) + "\n" for r in rows))
    if flown is not None:
        with open(out / "episodes.csv", "w") as f:
            f.write(",".join(EPISODE_COLUMNS) + "\n")
            for name, law, sc, o in flown:
                per = zip(o.success, o.collision_free, o.time_s, o.formation_error_m,
                          o.formation_rms_m, o.leader_clearance_m, strict=True)
                f.writelines(f"{name},{law},{sc},{i}," + ",".join(f"{float(v):.3f}" for v in vals)
                             + "\n" for i, vals in enumerate(per))
    return md, csv
