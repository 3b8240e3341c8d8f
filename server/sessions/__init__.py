"""Live sessions: a student's script on their own machine flies the server's simulator over
``WS /api/v1/sessions`` (docs/live.md). ``registry`` is the in-process API (find a session,
subscribe to its frames); ``session`` runs one show in a worker thread; ``frames`` fans its
samples out; ``limits``, ``shows`` and ``people`` decide what may be opened, and by whom."""
