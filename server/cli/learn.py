"""``showlab learn``: train a leader policy and evaluate leaders (the control.learn lab).

``learn train leader --algo greedy-ddpg|ddpg [--episodes N] [--seed S] [--out DIR]`` and
``learn eval [--policy apf|NAME|PATH ...] [--followers consensus|apf ...] [--episodes N]
[--seed S] [--out DIR]`` (NAME a shipped policy, ``control/policies/MANIFEST.toml``). They need the
optional ``[learn]`` extra (PyTorch, Gymnasium, Stable-Baselines3), imported only when run.
``learn view`` (one episode in the 3D view) is :mod:`server.cli.learn_view`.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from control.learn.evaluate import FOLLOWERS
from control.learn.scenarios import PAPER_SCENARIOS, SCENARIOS
from control.vehicles import VEHICLES
from server.cli import learn_view

MISSING = ("showlab learn needs the learning extra: pip install torch==2.13.0 && "
           "pip install -e '.[learn]'  ({error})")


def register(learn: argparse.ArgumentParser) -> None:
    cmds = learn.add_subparsers(dest="learn_command", metavar="ACTION", required=True)
    train = cmds.add_parser("train", help="train a leader policy")
    train.add_argument("role", choices=["leader"], help="what to train (the leader)")
    train.add_argument("--algo", choices=["greedy-ddpg", "ddpg"], default="greedy-ddpg")
    train.add_argument("--episodes", type=int, default=200)
    train.add_argument("--seed", type=int, default=0)
    train.add_argument("--scenario", choices=sorted(SCENARIOS), default="random")
    train.add_argument("--vehicle", choices=sorted(VEHICLES), default="fixed-wing")
    train.add_argument("--checkpoint-every", type=int, default=50, metavar="N",
                       help="write checkpoint_<episode>.zip every N episodes (default 50)")
    train.add_argument("--out", type=Path, default=None,
                       help="output folder (default runs/learn/ALGO-seedS)")
    train.set_defaults(func=run_train)
    ev = cmds.add_parser("eval", help="seeded Monte Carlo evaluation → Markdown + CSV")
    ev.add_argument("--policy", action="append", default=None,
                    help="'apf', a shipped policy (greedy-ddpg, ddpg) or a leader.zip "
                         "(repeatable; default apf)")
    ev.add_argument("--followers", action="append", choices=FOLLOWERS,
                    default=None, help="the followers' law: the seeds' consensus-APF or pure "
                                       "APF, 'APF for all' (repeatable; default consensus)")
    ev.add_argument("--scenario", action="append", choices=sorted(SCENARIOS), default=None,
                    help="repeatable; default the seeds' three fields")
    ev.add_argument("--vehicle", choices=sorted(VEHICLES), default="fixed-wing",
                    help="what the leader and the followers fly")
    ev.add_argument("--episodes", type=int, default=200)
    ev.add_argument("--seed", type=int, default=0)
    ev.add_argument("--out", type=Path, default=Path("runs/learn/eval"))
    ev.set_defaults(func=run_eval)
    learn_view.register(cmds)


def _positive(n: int, what: str) -> None:
    if n < 1:
        raise SystemExit(f"showlab learn: {what} must be at least 1, got {n}")


def run_train(args: argparse.Namespace) -> int:
    _positive(args.episodes, "--episodes")
    try:
        from control.learn.train import train
    except ImportError as error:
        print(MISSING.format(error=error), file=sys.stderr)
        return 2
    out = args.out or Path("runs/learn") / f"{args.algo}-seed{args.seed}"
    command = shlex.join(["showlab", "learn", "train", "leader", "--algo", args.algo,
                          "--episodes", str(args.episodes), "--seed", str(args.seed),
                          "--scenario", args.scenario, "--vehicle", args.vehicle,
                          "--checkpoint-every", str(args.checkpoint_every), "--out", str(out)])
    _positive(args.checkpoint_every, "--checkpoint-every")
    rows = train(args.algo, args.episodes, args.seed, out, args.scenario, args.vehicle,
                 checkpoint_every=args.checkpoint_every, command=command,
                 report=lambda line: print(line, flush=True))
    wins = sum(r[2] for r in rows)
    print(f"trained {len(rows)} episodes ({wins} reached the goal) → {out}/leader.zip, "
          f"{out}/curve.csv, {out}/curve.png")
    return 0


def run_eval(args: argparse.Namespace) -> int:
    _positive(args.episodes, "--episodes")
    specs = args.policy or ["apf"]
    try:
        from control.learn.evaluate import fly_all, load_policy, summarize, write_tables
        policies = {spec: load_policy(spec) for spec in specs}
    except ImportError as error:
        print(MISSING.format(error=error), file=sys.stderr)
        return 2
    except FileNotFoundError as error:
        print(f"showlab learn eval: {error}", file=sys.stderr)
        return 2
    flown = fly_all(policies, args.scenario or list(PAPER_SCENARIOS), args.episodes,
                    args.seed, args.vehicle, tuple(args.followers or ["consensus"]))
    md, csv = write_tables(summarize(flown), args.out, flown)
    print(md.read_text(), end="")
    print(f"→ {md}, {csv}, {args.out / 'episodes.csv'}")
    return 0
