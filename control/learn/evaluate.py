"""Seeded Monte Carlo evaluation of leader policies → a Markdown and a CSV table.

A policy is ``apf`` (the pure-APF leader) or the path of a trained ``leader.zip``. Every
(policy, scenario) row flies ``episodes`` worlds drawn from ``seed`` (the same worlds for every
policy), the leader with consensus-APF followers in the default diamond
(``control.learn.mission``), so the table is deterministic for a seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from control import consensus
from control.learn.fleet import LeaderFleet
from control.learn.mission import Policy, fly
from control.learn.policies import apf_leader
from control.learn.scenarios import SCENARIOS
from control.vehicles import vehicle

COLUMNS = ("policy", "scenario", "episodes", "success_%", "collision_free_%",
           "completion_s", "formation_error_m")


def load_policy(spec: str) -> Policy:
    """``apf`` or a Stable-Baselines3 checkpoint (greedy-ddpg and ddpg load alike)."""
    if spec == "apf":
        return apf_leader
    path = Path(spec)
    if not path.is_file():
        raise FileNotFoundError(f"no policy file {spec!r}: give 'apf' or the leader.zip that "
                                f"'showlab learn train' wrote")
    from stable_baselines3 import DDPG
    model = DDPG.load(path, device="cpu", custom_objects={"learning_rate": 0.0})
    return lambda obs: model.predict(obs, deterministic=True)[0].reshape(-1)


def evaluate(policies: dict[str, Policy], scenarios: list[str], episodes: int, seed: int,
             vehicle_name: str = "fixed-wing") -> list[dict[str, float | str]]:
    """One row per (policy, scenario): the module's metrics over ``episodes`` seeded worlds,
    leader and followers flying ``vehicle_name`` (``control.vehicles``)."""
    rows = []
    for name, policy in policies.items():
        for sc in scenarios:
            o = fly(LeaderFleet(episodes, SCENARIOS[sc], vehicle(vehicle_name)), policy, seed,
                    consensus.diamond())
            rows.append({"policy": name, "scenario": sc, "episodes": episodes,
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
