"""``showlab learn view``: one seeded evaluation episode of the learning lab in the 3D view.

``learn view [--policy apf|PATH|NAME] [--scenario random|large-sparse|small-dense] [--seed S]
[--vehicle fixed-wing|quadrotor] [--forces] [--export DIR] [--port P] [--host H]`` flies the
episode ``showlab learn eval --episodes 1 --seed S`` flies (:mod:`control.learn.trace`) and
serves it (:mod:`server.viewer.learn_scene`), or with ``--export DIR`` writes its static replay
(open DIR/index.html). A checkpoint policy needs the ``[learn]`` extra; ``apf`` does not. Exit
status 0, or 2 when the policy cannot be loaded.
"""

from __future__ import annotations

import argparse
import sys

from control.learn.scenarios import SCENARIOS
from control.vehicles import VEHICLES
from server.cli.view import add_viewer_options, serve_until_interrupted

EXIT_BAD_INPUT = 2


def scenario_name(text: str) -> str:
    """A scenario as typed (``large-sparse`` or ``large_sparse``) → its name in SCENARIOS."""
    return text.replace("-", "_")


def register(cmds: argparse._SubParsersAction) -> None:
    """Add ``view`` to the ``showlab learn`` actions."""
    p = cmds.add_parser("view", help="play one seeded evaluation episode in the 3D view",
                        description=__doc__)
    p.add_argument("--policy", default="apf",
                   help="'apf', a leader.zip that 'showlab learn train' wrote, or a shipped "
                        "policy's name (default apf)")
    p.add_argument("--scenario", type=scenario_name, choices=sorted(SCENARIOS),
                   default="random", metavar="|".join(s.replace("_", "-") for s in SCENARIOS))
    p.add_argument("--seed", type=int, default=0, help="the episode's world (default 0)")
    p.add_argument("--vehicle", choices=sorted(VEHICLES), default="fixed-wing")
    p.add_argument("--forces", action="store_true",
                   help="draw the APF repulsion on each drone as an arrow")
    add_viewer_options(p)
    p.set_defaults(func=run_view)


def run_view(args: argparse.Namespace) -> int:
    from control.learn.evaluate import load_policy
    from control.learn.trace import trace_episode

    try:
        policy = load_policy(args.policy)
    except ImportError as error:
        from server.cli.learn import MISSING
        print(MISSING.format(error=error), file=sys.stderr)
        return EXIT_BAD_INPUT
    except (FileNotFoundError, ValueError) as error:
        print(f"showlab learn view: {error}", file=sys.stderr)
        return EXIT_BAD_INPUT
    trace = trace_episode(policy, args.scenario, args.seed, args.vehicle)
    o = trace.outcome
    print(f"episode {args.scenario} seed {args.seed}: success {bool(o.success[0])}, "
          f"collision-free {bool(o.collision_free[0])}, "
          f"formation error {float(o.formation_error_m[0]):.1f} m, "
          f"{len(trace.t_s) - 1} steps of {trace.dt_s:g} s")
    from server.viewer.learn_scene import export_learn_view, open_learn_view

    if args.export is not None:
        result = export_learn_view(trace, args.export, forces=args.forces)
        print(f"wrote {args.export} ({result.frames} frames, {result.scene_bytes / 1e6:.2f} MB): "
              f"open {result.index_html} in a browser")
        return 0
    session = open_learn_view(trace, args.policy, forces=args.forces, host=args.host,
                              port=args.port).session
    print(f"viewer: http://localhost:{session.server.get_port()} (Ctrl+C to quit)", flush=True)
    return serve_until_interrupted(session)
