"""The tables of greedy-ddpg.md from the runs it quotes (``runs/learn/...``), printed as Markdown.

    python docs/reproduction/greedy_ddpg_tables.py [RUNS_DIR]     # default runs/learn

Reads each training run's ``curve.csv`` and each evaluation's ``eval.csv``/``episodes.csv``;
across the training seeds it prints the mean, the sample standard deviation and the range.
Pure numpy and the standard library; nothing here changes a number, it only gathers them.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

ALGOS = ("greedy-ddpg", "ddpg")
SEEDS = (0, 1, 2)
SCENARIOS = ("random", "large_sparse", "small_dense")
METRICS = ("success_%", "collision_free_%", "completion_s", "formation_error_m",
           "formation_rms_m", "leader_clearance_m")


def rows(path: Path) -> list[dict[str, str]]:
    with open(path) as f:
        return list(csv.DictReader(f))


def training(runs: Path) -> None:
    print("| run | episodes | reached goal | success, last 20 | mean return, first 20 | "
          "mean return, last 20 | first episode with 8 of the last 10 at the goal |")
    print("|---|---|---|---|---|---|---|")
    for algo in ALGOS:
        for seed in SEEDS:
            c = rows(runs / f"{algo}-seed{seed}" / "curve.csv")
            ret = np.array([float(r["return"]) for r in c])
            win = np.array([int(r["success"]) for r in c])
            run10 = np.convolve(win, np.ones(10), "valid")
            first = int(np.argmax(run10 >= 8)) + 10 if (run10 >= 8).any() else None
            print(f"| {algo} seed {seed} | {len(c)} | {win.sum()} | {100 * win[-20:].mean():.0f} % "
                  f"| {ret[:20].mean():.0f} | {ret[-20:].mean():.0f} | {first or 'never'} |")


def evaluation(runs: Path) -> None:
    print("| leader | scenario | " + " | ".join(METRICS) + " |")
    print("|---|---|" + "---|" * len(METRICS))
    for algo in ALGOS:
        per_seed = [{r["scenario"]: r for r in rows(runs / "eval" / f"{algo}-seed{s}" / "eval.csv")}
                    for s in SEEDS]
        for sc in SCENARIOS:
            cells = []
            for m in METRICS:
                v = np.array([float(p[sc][m]) for p in per_seed])
                v = v[np.isfinite(v)]                  # completion: seeds with a success only
                some = f" [{len(v)} seeds]" if len(v) < len(SEEDS) else ""
                cells.append("–" if len(v) == 0 else
                             f"{v.mean():.1f} ± {v.std(ddof=1) if len(v) > 1 else 0:.1f} "
                             f"({v.min():.1f}–{v.max():.1f}){some}")
            print(f"| {algo} | {sc} | " + " | ".join(cells) + " |")


def per_seed(runs: Path) -> None:
    """Each training run's evaluation, the three scenarios side by side (random / large
    sparse / small dense)."""
    shown = ("success_%", "collision_free_%", "completion_s", "formation_error_m",
             "leader_clearance_m")
    print("| run | " + " | ".join(shown) + " |")
    print("|---|" + "---|" * len(shown))
    for algo in ALGOS:
        for seed in SEEDS:
            by = {r["scenario"]: r for r in rows(runs / "eval" / f"{algo}-seed{seed}" / "eval.csv")}
            cells = [" / ".join(f"{float(by[sc][m]):.1f}" for sc in SCENARIOS) for m in shown]
            print(f"| {algo} seed {seed} | " + " | ".join(cells) + " |")


def contact_by_leader_clearance(runs: Path) -> None:
    """Consensus followers' collision-free share by the leader's closest pass: every
    evaluated leader's episodes that reached the goal (so the leader itself did not crash)."""
    eps = []
    for d in sorted((runs / "eval").iterdir()):
        eps += [r for r in rows(d / "episodes.csv")
                if r["followers"] == "consensus" and float(r["success"]) > 0.5]
    clr = np.array([float(r["leader_clearance_m"]) for r in eps])
    free = np.array([float(r["collision_free"]) for r in eps]) > 0.5
    print("| leader's closest pass (m) | episodes | collision-free |")
    print("|---|---|---|")
    for lo, hi in [(-np.inf, 5), (5, 10), (10, 15), (15, 20), (20, np.inf)]:
        m = (clr > lo) & (clr <= hi)
        share = f"{100 * free[m].mean():.0f} %" if m.any() else "–"
        print(f"| {lo:g} to {hi:g} | {m.sum()} | {share} |")


if __name__ == "__main__":
    base = Path(sys.argv[1] if len(sys.argv) > 1 else "runs/learn")
    training(base)
    print()
    evaluation(base)
    print()
    per_seed(base)
    print()
    contact_by_leader_clearance(base)
