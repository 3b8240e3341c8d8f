"""The simulator: physics, setpoint segments, collisions, the TDMA link, the engine, recording.

Start with :class:`server.sim.engine.Engine` and :class:`server.sim.config.EngineConfig`
(imported lazily by ``client_api.transports.local``; this package imports nothing on load).
"""
