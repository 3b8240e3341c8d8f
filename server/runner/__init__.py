"""Grading runs: a student's script in a sandbox, the simulator and its recording in the host.

``run_sandboxed(script_text, engine_config, limits)`` is the entry point (:mod:`.run`); the
pieces are :mod:`.sandbox` (starting bubblewrap under rlimits), :mod:`.pump` (the host's I/O
loop), :mod:`.host` (the requests a script may make), :mod:`.outcome` (how a run ended) and
:mod:`.guest` (the bootstrap inside the sandbox). Unsandboxed, in this process (``showlab run``):
:mod:`.inprocess` (``fly_script``, also the reference flight) with its :mod:`.watch` thread;
both run the script through :func:`.guest.run_as_main`.
"""
