"""Train a leader (``greedy-ddpg`` or ``ddpg``) for N episodes; write its curve and checkpoints.

Files in ``out``: ``leader.zip`` (the final policy), ``checkpoint_<episode>.zip`` every
``checkpoint_every`` episodes, ``curve.csv`` (episode, return, success, steps), ``curve.png``
(return per episode and its 10-episode mean) and ``command.txt`` (the exact command line).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from PIL import Image, ImageDraw
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure as configure_sb3_logger

from control.learn.env import LeaderEnv
from control.learn.greedy import make
from control.vehicles import vehicle


class EpisodeLog(BaseCallback):
    """Records each finished episode, reports it, checkpoints, and stops after ``episodes``."""

    def __init__(self, episodes: int, out: Path, checkpoint_every: int,
                 report: Callable[[str], None]) -> None:
        super().__init__()
        self.episodes, self.out, self.every, self.report = episodes, out, checkpoint_every, report
        self.rows: list[tuple[int, float, int, int]] = []
        self._ret, self._steps = 0.0, 0

    def _on_step(self) -> bool:
        self._ret += float(self.locals["rewards"][0])
        self._steps += 1
        if not self.locals["dones"][0]:
            return True
        info = self.locals["infos"][0]
        self.rows.append((len(self.rows) + 1, self._ret, int(info.get("success", False)),
                          self._steps))
        self._ret, self._steps = 0.0, 0
        n = len(self.rows)
        recent = self.rows[-20:]
        self.report(f"episode {n}/{self.episodes}  return {self.rows[-1][1]:9.1f}  "
                    f"success(last {len(recent)}) {100 * np.mean([r[2] for r in recent]):5.1f} %")
        if self.every and n % self.every == 0:
            self.model.save(self.out / f"checkpoint_{n}.zip")
        return n < self.episodes


def plot_curve(returns: np.ndarray, path: Path, size: tuple[int, int] = (640, 360)) -> None:
    """A PNG of the returns (grey) and their 10-episode running mean (blue)."""
    w, h, pad = size[0], size[1], 40
    img = Image.new("RGB", size, "white")
    draw = ImageDraw.Draw(img)
    lo, hi = float(returns.min()), float(returns.max())
    hi = hi if hi > lo else lo + 1.0
    mean = np.array([returns[max(0, i - 9):i + 1].mean() for i in range(len(returns))])

    def xy(vals):
        xs = pad + (w - 2 * pad) * np.arange(len(vals)) / max(len(vals) - 1, 1)
        ys = h - pad - (h - 2 * pad) * (vals - lo) / (hi - lo)
        return list(zip(xs.tolist(), ys.tolist(), strict=True))
    draw.rectangle([pad, pad, w - pad, h - pad], outline="black")
    if len(returns) > 1:
        draw.line(xy(returns), fill=(170, 170, 170), width=1)
        draw.line(xy(mean), fill=(30, 90, 200), width=2)
    draw.text((pad, 10), f"return per episode (min {lo:.0f}, max {hi:.0f})", fill="black")
    draw.text((pad, h - pad + 10), f"episodes 1..{len(returns)}", fill="black")
    img.save(path)


def train(algo: str, episodes: int, seed: int, out: Path, scenario_name: str = "random",
          vehicle_name: str = "fixed-wing", checkpoint_every: int = 50, command: str = "",
          report: Callable[[str], None] = print,
          **overrides) -> list[tuple[int, float, int, int]]:
    """Train and write ``out``'s files; returns the (episode, return, success, steps) rows."""
    out.mkdir(parents=True, exist_ok=True)
    env = LeaderEnv(scenario_name, vehicle(vehicle_name))
    env.reset(seed=seed)
    model = make(algo, env, seed, **overrides)
    log = EpisodeLog(episodes, out, checkpoint_every, report)
    # SB3's default logger makes a folder under /tmp on every run; ours writes nothing there
    model.set_logger(configure_sb3_logger(str(out), format_strings=[]))
    model.learn(total_timesteps=episodes * env.fleet.cfg.max_steps, callback=log)
    model.save(out / "leader.zip")
    with open(out / "curve.csv", "w") as f:
        f.write("episode,return,success,steps\n")
        f.writelines(f"{e},{r:.3f},{s},{n}\n" for e, r, s, n in log.rows)
    if log.rows:
        plot_curve(np.array([r[1] for r in log.rows]), out / "curve.png")
    (out / "command.txt").write_text(command + "\n")
    return log.rows
