"""Typed fields of the staff forms, read on the server with a message per field
(:class:`server.pages.forms.FormErrors`): dates, numbers, whole numbers, check boxes.

Dates are UTC (the server stores UTC; the pages say so): ``2026-12-24T17:00`` as a
``datetime-local`` input sends it, with or without seconds, or a space instead of ``T``. An
empty field is ``None`` ("no date", "no limit") unless the field is required.
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

from starlette.datastructures import FormData

from server.pages.forms import FormErrors, text_field

#: How a date goes back into a ``datetime-local`` input.
INPUT_FORMAT = "%Y-%m-%dT%H:%M"


def date_input(value: datetime | None) -> str:
    """``value`` (UTC) as a ``datetime-local`` input's value ("" for none)."""
    return "" if value is None else value.astimezone(UTC).strftime(INPUT_FORMAT)


def date_field(form: FormData, name: str, errors: FormErrors,
               required: str | None = None) -> datetime | None:
    """A UTC date and time, or None when empty (``required``: the message then)."""
    raw = text_field(form, name, errors, required, max_length=40)
    if not raw:
        return None
    try:
        value = datetime.fromisoformat(raw.replace(" ", "T"))
    except ValueError:
        errors.add(name, f"“{raw}” is not a date and time: write it as 2026-12-24T17:00 (UTC)")
        return None
    return value.replace(tzinfo=UTC) if value.tzinfo is None else value.astimezone(UTC)


def number_field(form: FormData, name: str, errors: FormErrors, *, low: float, high: float,
                 empty: float | None = None) -> float | None:
    """A finite number in ``[low, high]``; ``empty`` when the field is empty."""
    raw = text_field(form, name, errors, max_length=40)
    if not raw:
        return empty
    try:
        value = float(raw)
    except ValueError:
        errors.add(name, f"“{raw}” is not a number")
        return None
    if not math.isfinite(value) or not low <= value <= high:
        errors.add(name, f"must be from {low:g} to {high:g}")
        return None
    return value


def count_field(form: FormData, name: str, errors: FormErrors, *, low: int,
                high: int) -> int | None:
    """A whole number in ``[low, high]``, or None when empty (no limit)."""
    raw = text_field(form, name, errors, max_length=40)
    if not raw:
        return None
    if not raw.isdigit() or not low <= int(raw) <= high:
        errors.add(name, f"give a whole number from {low} to {high}, or leave it empty")
        return None
    return int(raw)


def checkbox(form: FormData, name: str) -> bool:
    return form.get(name) in {"on", "1", "true", "yes"}
