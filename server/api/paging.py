"""One page of a list answer (``{"items", "total", "offset", "limit"}``), from a database
query or from a list already in memory; every list route answers through these."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from sqlalchemy import Select, func, select
from sqlalchemy.orm import Session as DbSession

from server.api.deps import PageParams
from server.api.schemas import Page

T = TypeVar("T")
P = TypeVar("P", bound=Page)


def paginate(db: DbSession, query: Select, page: PageParams, to_out: Callable[[Any], T],
             out: type[P] = Page, **fields: Any) -> P:
    """The ``page`` of ``query``'s rows (it sets the order), each made an item by ``to_out``,
    with ``total`` the count of all its rows. A query of one entity or column gives ``to_out``
    that value, a query of several their row (a tuple). ``out`` is the answer's model
    (a subclass of ``Page`` with ``fields`` for its extra fields)."""
    total = db.scalar(select(func.count()).select_from(query.order_by(None).subquery())) or 0
    sliced = query.offset(page.offset).limit(page.limit)
    rows = db.scalars(sliced) if len(query.column_descriptions) == 1 else db.execute(sliced)
    return out(items=[to_out(r) for r in rows], total=total, offset=page.offset,
               limit=page.limit, **fields)


def paginate_list(items: Sequence[Any], page: PageParams, to_out: Callable[[Any], T]) -> Page:
    """The ``page`` of ``items`` (already in order), each made an item by ``to_out``."""
    return Page(items=[to_out(x) for x in items[page.offset:page.offset + page.limit]],
                total=len(items), offset=page.offset, limit=page.limit)
