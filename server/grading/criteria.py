"""The rubric's criterion language: a field path, a comparison, a threshold. No ``eval``.

A check is one of (whitespace between tokens)::

    FIELD                      the field is true              completed
    not FIELD                  the field is false             not crashed
    FIELD OP OPERAND           a comparison                   max_p_coll < epsilon
    FIELD contains WORD        a list holds WORD              warning_codes contains failsafe
    FIELD excludes WORD        a list does not hold WORD      warning_codes excludes not_landed

``FIELD`` is a dotted path into the graded namespace (the report's fields plus the grader's
own, see :mod:`server.grading.grade`), e.g. ``script.outcome`` or ``target.visited``.
``OP`` is one of ``< <= > >= == !=``. ``OPERAND`` is a number (``1e-9``), a name
(``epsilon``, ``constraints.d_safe_m``, ``reference.makespan_m``), a number times a name
(``1.2 * reference.makespan_m``), or a quoted string for ``==``/``!=`` (``"ok"``).

Partial credit: a failed ``<``/``<=``/``>``/``>=`` check with ``partial`` (an operand: the
value at which the credit reaches zero) earns credit linearly between the threshold (full)
and ``partial`` (none), on a ``log10`` scale when ``scale: log10`` (for probabilities).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Literal

Scale = Literal["linear", "log10"]
COMPARISONS = ("<=", ">=", "==", "!=", "<", ">")
LIST_OPS = ("contains", "excludes")

_PATH = r"[A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*"
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_PATH_RE = re.compile(rf"^{_PATH}$")
_NUMBER_RE = re.compile(rf"^{_NUMBER}$")
_SCALED_RE = re.compile(rf"^({_NUMBER})\s*\*\s*({_PATH})$")
_STRING_RE = re.compile(r"""^(?:"([^"]*)"|'([^']*)')$""")
_WORD_RE = re.compile(r"^[A-Za-z0-9_.-]+$")
_COMPARE_RE = re.compile(rf"^({_PATH})\s*(<=|>=|==|!=|<|>)\s*(.+)$")
_LIST_RE = re.compile(rf"^({_PATH})\s+(contains|excludes)\s+(\S+)$")


class CriterionSyntaxError(ValueError):
    """A check or operand that is not in the language; the message says what is allowed."""


@dataclass(frozen=True)
class Operand:
    """A threshold: ``factor * <name>`` (``name`` None: ``factor`` itself), or a string."""

    factor: float = 1.0
    name: str | None = None
    text: str | None = None

    def value(self, names: dict[str, float]) -> float | str:
        """The threshold given the known ``names`` (constraints and reference values)."""
        if self.text is not None:
            return self.text
        if self.name is None:
            return self.factor
        if self.name not in names:
            raise KeyError(self.name)
        return self.factor * names[self.name]

    def describe(self, names: dict[str, float]) -> str:
        if self.text is not None:
            return repr(self.text)
        if self.name is None:
            return f"{self.factor:g}"
        named = self.name if self.factor == 1.0 else f"{self.factor:g} x {self.name}"
        return f"{named} ({_fmt(self.value(names))})"


@dataclass(frozen=True)
class Check:
    """A parsed check: ``field``, ``op`` (a comparison, ``truthy``, ``falsy``, ``contains``,
    ``excludes``) and the ``operand`` (None for truthy/falsy; a string for list checks)."""

    field: str
    op: str
    operand: Operand | None = None


def parse_operand(text: str) -> Operand:
    """``1.5``, ``epsilon``, ``1.2 * reference.makespan_m`` or ``"ok"``."""
    text = text.strip()
    if _NUMBER_RE.match(text):
        return Operand(factor=float(text))
    if m := _SCALED_RE.match(text):
        return Operand(factor=float(m.group(1)), name=_canonical(m.group(2)))
    if _PATH_RE.match(text):
        return Operand(name=_canonical(text))
    if m := _STRING_RE.match(text):
        return Operand(text=m.group(1) if m.group(1) is not None else m.group(2))
    raise CriterionSyntaxError(
        f"{text!r} is not a threshold: write a number (1e-9), a name (epsilon, "
        f"reference.makespan_m), a number times a name (1.2 * reference.makespan_m) or a "
        f"quoted string (\"ok\")")


def parse_check(text: str) -> Check:
    """Parse one check (see the module docstring) or raise :class:`CriterionSyntaxError`."""
    text = " ".join(text.split())
    if _PATH_RE.match(text):
        return Check(text, "truthy")
    if text.startswith("not ") and _PATH_RE.match(text[4:]):
        return Check(text[4:], "falsy")
    if m := _LIST_RE.match(text):
        if not _WORD_RE.match(m.group(3)):
            raise CriterionSyntaxError(f"{m.group(3)!r} is not a word to look for in a list")
        return Check(m.group(1), m.group(2), Operand(text=m.group(3)))
    if m := _COMPARE_RE.match(text):
        operand = parse_operand(m.group(3))
        if operand.text is not None and m.group(2) not in ("==", "!="):
            raise CriterionSyntaxError(f"a string can only be compared with == or !=: {text!r}")
        return Check(m.group(1), m.group(2), operand)
    raise CriterionSyntaxError(
        f"{text!r} is not a check: write 'FIELD', 'not FIELD', 'FIELD OP THRESHOLD' (OP one of "
        f"{' '.join(COMPARISONS)}) or 'FIELD contains|excludes WORD'")


def _canonical(name: str) -> str:
    """``constraints.epsilon`` and ``epsilon`` name the same value."""
    return name.removeprefix("constraints.")


class MissingField(LookupError):
    """The field is not in the namespace, or has no value (null) in this show."""


def resolve(namespace: dict[str, Any], path: str) -> Any:
    """The value at a dotted ``path``; :class:`MissingField` naming the part that is missing."""
    value: Any = namespace
    walked: list[str] = []
    for part in path.split("."):
        walked.append(part)
        if not isinstance(value, dict) or part not in value:
            raise MissingField(f"the report has no field {'.'.join(walked)!r}")
        value = value[part]
    if value is None:
        raise MissingField(f"{path} has no value in this show (null)")
    return value


@dataclass(frozen=True)
class Verdict:
    """``credit`` in [0, 1]; ``value`` the field's value (None when missing); ``message`` for
    the student."""

    credit: float
    passed: bool
    value: Any
    message: str


def evaluate(check: Check, namespace: dict[str, Any], names: dict[str, float],
             partial: Operand | None = None, scale: Scale = "linear") -> Verdict:
    """Evaluate ``check`` against ``namespace``; ``names`` are the constraint and reference
    values operands may name. A missing field earns nothing and says which one."""
    try:
        value = resolve(namespace, check.field)
    except MissingField as exc:
        return Verdict(0.0, False, None, f"not graded: {exc}")
    if check.op in ("truthy", "falsy"):
        want = check.op == "truthy"
        ok = bool(value) is want
        return Verdict(float(ok), ok, value,
                       f"{check.field} is {_fmt(value)}{'' if ok else f', wanted {want}'}")
    if check.op in LIST_OPS:
        word = check.operand.text
        present = word in value
        ok = present is (check.op == "contains")
        return Verdict(float(ok), ok, value,
                       f"{check.field} {'contains' if present else 'does not contain'} {word}"
                       + ("" if ok else f" ({', '.join(map(str, value)) or 'empty'})"))
    threshold = check.operand.value(names)
    described = check.operand.describe(names)
    ok = _compare(value, check.op, threshold)
    head = f"{check.field} = {_fmt(value)}, wanted {check.op} {described}"
    if ok:
        return Verdict(1.0, True, value, head)
    if partial is None or check.op in ("==", "!="):
        return Verdict(0.0, False, value, head)
    zero = partial.value(names)
    check_partial_side(check.op, float(threshold), float(zero))
    credit = _linear_credit(float(value), float(threshold), float(zero), scale)
    return Verdict(credit, False, value,
                   f"{head}; no credit at {partial.describe(names)}: {credit:.0%} credit")


def check_partial_side(op: str, threshold: float, zero: float) -> None:
    """ValueError unless ``zero`` (no credit) lies on the failing side of ``threshold``."""
    if (op in ("<", "<=") and zero <= threshold) or (op in (">", ">=") and zero >= threshold):
        side = "above" if op in ("<", "<=") else "below"
        raise ValueError(f"partial: the no-credit value {zero:g} must lie {side} the threshold "
                         f"{threshold:g} of a '{op}' check")


def _compare(value: Any, op: str, threshold: Any) -> bool:
    if isinstance(threshold, str):
        return (str(value) == threshold) is (op == "==")
    v = float(value)
    return {"<": v < threshold, "<=": v <= threshold, ">": v > threshold,
            ">=": v >= threshold, "==": v == threshold, "!=": v != threshold}[op]


def _linear_credit(value: float, full: float, zero: float, scale: Scale) -> float:
    """1 at ``full``, 0 at ``zero`` and beyond, linear between (in log10 when asked)."""
    if scale == "log10":
        if min(full, zero) <= 0:
            raise ValueError("a log10 partial credit needs positive thresholds")
        value, full, zero = (math.log10(value) if value > 0 else -math.inf,
                             math.log10(full), math.log10(zero))
    if full == zero:
        return 0.0
    credit = (zero - value) / (zero - full)
    return 0.0 if math.isnan(credit) else min(1.0, max(0.0, credit))


def _fmt(value: Any) -> str:
    if isinstance(value, bool) or not isinstance(value, float):
        return str(value)
    return f"{value:.3g}"
