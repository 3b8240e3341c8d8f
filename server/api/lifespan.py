"""Work an app does as it stops, in its lifespan's shutdown.

uvicorn ends a server stopped by SIGTERM by raising the signal again once its own shutdown
(the lifespan's included) is done, so code after ``uvicorn.run`` never runs then: what must
happen when the server stops belongs here.
"""

from __future__ import annotations

import contextlib
from collections.abc import AsyncIterator, Callable
from typing import Any

from starlette.concurrency import run_in_threadpool


def at_shutdown(app: Any, stop: Callable[[], None]) -> None:
    """Call ``stop()`` (in a worker thread: it may block) when ``app``'s lifespan ends, after
    what was registered before it."""
    inner = app.router.lifespan_context

    @contextlib.asynccontextmanager
    async def lifespan(a: Any) -> AsyncIterator[Any]:
        async with inner(a) as value:
            try:
                yield value
            finally:
                await run_in_threadpool(stop)

    app.router.lifespan_context = lifespan
