"""Imported once by the session workers' forkserver (``server.sessions.process.PRELOAD``):
loads the session side (:mod:`server.sessions.flight`) and runs every simulator kernel once
(:func:`server.sim.kernels.__main__.warm_up`), so each session's process, forked from it,
starts with its kernels loaded instead of loading them again (~2 s each on a busy machine)."""

from server.sessions import flight  # noqa: F401 - imported for the forked processes
from server.sim.kernels.__main__ import warm_up

warm_up()
