"""The reference flight: a script in this process on the embedded simulator, as ``showlab run``
flies it (no pipe, no sandbox). The benchmark's baseline, and what a sandboxed run of the same
script and seed must equal bit for bit."""

from __future__ import annotations

from pathlib import Path

from client_api.show import Show, use_show
from server.runner.inprocess import ScriptEnd, run_student_script


def fly_embedded(script: Path, engine_config) -> tuple[ScriptEnd, object]:
    """Run ``script`` as ``__main__`` on a fresh engine; its outcome and finished Recording."""
    show = Show.from_config(engine_config)
    use_show(show)
    try:
        outcome = run_student_script(script)
    finally:
        use_show(None)
    return outcome, show.finish()
