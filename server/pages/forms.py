"""Server-side form validation: read a field, and collect a message per field for the
template to show next to it (``errors.of("name")``) or above the form (``errors.general``).

Every page form validates here (the browser's own checks are a convenience, never trusted);
a form with errors is shown again with what was typed and answers 4xx, never 500.
"""

from __future__ import annotations

from starlette.datastructures import FormData


class FormErrors:
    """Messages by field name; ``None`` is the form as a whole."""

    def __init__(self) -> None:
        self._by_field: dict[str | None, list[str]] = {}

    def add(self, field: str | None, message: str) -> None:
        self._by_field.setdefault(field, []).append(message)

    def of(self, field: str) -> str | None:
        """The first message of ``field`` (None: it is fine)."""
        found = self._by_field.get(field)
        return found[0] if found else None

    @property
    def general(self) -> list[str]:
        return self._by_field.get(None, [])

    def __bool__(self) -> bool:
        return bool(self._by_field)


def text_field(form: FormData, name: str, errors: FormErrors, required: str | None = None,
               *, max_length: int = 1000, strip: bool = True) -> str:
    """The text of field ``name`` ("" when absent or a file). ``required``: the message
    when it is empty; longer than ``max_length`` is an error too."""
    raw = form.get(name)
    value = raw if isinstance(raw, str) else ""
    value = value.strip() if strip else value
    if required and not value:
        errors.add(name, required)
    elif len(value) > max_length:
        errors.add(name, f"at most {max_length} characters")
    return value
