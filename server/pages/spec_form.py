"""The assignment editor's spec fields: a spec document (``Assignment.spec``) as form values,
and a posted form back as a spec document for ``server.assignments.overrides.save_spec``.

Field names are the spec's paths joined by dots (``drones``, ``start.spacing_m``,
``constraints.d_safe_m``, ``scenarios.1.seed``, ``rubric.2.weight``), so a problem's location
— pydantic's or ``Assignment.problems``' — names the field it is shown beside
(:func:`field_of`: the longest field along the location; the form's row numbers, which stay
put when a row is removed). Values go to the model as typed (it parses numbers and refuses
what is not one, with its own message); an empty field takes the model's default. Rows:
every scenario and criterion plus one blank row to add one; a row whose name is emptied is
removed. What the form does not show (a scenario's link and wind, the reference values,
obstacles, what the assignment accepts) is kept from the spec it edits, per row number.
"""

from __future__ import annotations

import copy
import json
import re
from typing import Any

from starlette.datastructures import FormData

from server.grading.assignment import GENERATORS
from server.pages.forms import FormErrors

FORMATIONS = ("start", "target")
#: A formation's source besides a generator's name: a file of the folder, or (start only)
#: the landed home grid.
FILE, HOME = "file", "home"
SCENARIO_FIELDS = ("name", "kind", "seed")
CRITERION_FIELDS = ("name", "weight", "check", "partial", "scale", "description")
GEOFENCE = ("min_xyz", "max_xyz")
#: Rows a form may post per table (a longer one is refused).
MAX_ROWS = 50
MAX_TEXT = 2000


def sources(key: str) -> list[str]:
    """The choices of a formation's source: the generators, a file, and home for start."""
    return [*GENERATORS, FILE, *([HOME] if key == "start" else [])]


def spec_values(spec: dict[str, Any], constraint_keys: list[str]) -> dict[str, str]:
    """The form's values as ``spec`` fills them (a blank last row in each table)."""
    out = {"drones": str(spec["drones"])}
    for key in FORMATIONS:
        f = spec.get(key)
        out[f"{key}.source"] = HOME if f is None else (f.get("shape") or FILE)
        f = f or {}
        out[f"{key}.file"] = f.get("file") or ""
        out[f"{key}.spacing_m"] = _text(f.get("spacing_m"))
        out[f"{key}.count"] = _text(f.get("count"))
        out[f"{key}.params"] = json.dumps(f["params"]) if f.get("params") else ""
    c = spec["constraints"]
    out |= {f"constraints.{k}": _text(c.get(k)) for k in constraint_keys}
    out |= {f"constraints.geofence.{k}": ", ".join(_text(v) for v in c["geofence"][k])
            for k in GEOFENCE}
    for table, fields in (("scenarios", SCENARIO_FIELDS), ("rubric", CRITERION_FIELDS)):
        for i, item in enumerate([*spec[table], {}]):
            out |= {f"{table}.{i}.{name}": _text(item.get(name)) for name in fields}
    return out


def row_count(values: dict[str, str], table: str) -> int:
    """How many rows ``values`` (a form's, or :func:`spec_values`') hold in ``table``."""
    found = [int(m.group(1)) for k in values if (m := re.fullmatch(rf"{table}\.(\d+)\.name", k))]
    return 1 + max(found, default=-1)


class SpecForm:
    """A posted spec form read into a spec document (:attr:`doc`), with :attr:`errors` for
    what cannot even be given to the model (params that are not JSON, too many rows)."""

    def __init__(self, form: FormData, base: dict[str, Any], constraint_keys: list[str]):
        self.values = {k: v.strip() for k, v in form.items() if isinstance(v, str)}
        self.errors = FormErrors()
        self._rows: dict[str, list[int]] = {}  # table -> form row of each document row
        doc = copy.deepcopy(base)
        doc["drones"] = self._get("drones")
        for key in FORMATIONS:
            doc[key] = self._formation(key)
        c = doc["constraints"]
        for k in constraint_keys:
            c[k] = self._get(f"constraints.{k}")
        for k in GEOFENCE:
            raw = self._get(f"constraints.geofence.{k}")
            c["geofence"][k] = None if raw is None else [v.strip() for v in raw.split(",")]
        doc["scenarios"] = self._table("scenarios", SCENARIO_FIELDS, base["scenarios"])
        doc["rubric"] = self._table("rubric", CRITERION_FIELDS, base["rubric"])
        self.doc = _without_empty(doc)

    def _get(self, name: str) -> str | None:
        value = self.values.get(name, "")
        if len(value) > MAX_TEXT:
            self.errors.add(name, f"at most {MAX_TEXT} characters")
        return value or None

    def _formation(self, key: str) -> dict[str, Any] | None:
        source = self._get(f"{key}.source")
        if source == HOME and key == "start":
            return None
        out: dict[str, Any] = {"spacing_m": self._get(f"{key}.spacing_m"),
                               "count": self._get(f"{key}.count")}
        if source == FILE:
            return out | {"file": self._get(f"{key}.file")}
        if source not in GENERATORS:
            self.errors.add(f"{key}.source", f"choose one of {', '.join(sources(key))}")
        params = self._get(f"{key}.params")
        try:
            parsed = {} if params is None else json.loads(params)
        except json.JSONDecodeError as exc:
            self.errors.add(f"{key}.params", f"not JSON ({exc.msg}): write the generator's "
                                             'parameters as {"length_m": 17.5}')
            parsed = {}
        if not isinstance(parsed, dict):
            self.errors.add(f"{key}.params", 'write an object of parameters: {"length_m": 17.5}')
            parsed = {}
        return out | {"shape": source, "params": parsed}

    def _table(self, table: str, fields: tuple[str, ...], base: list[dict]) -> list[dict]:
        n = row_count(self.values, table)
        if n > MAX_ROWS:
            self.errors.add(None, f"at most {MAX_ROWS} {table} rows")
            n = MAX_ROWS
        rows, kept = [], []
        for i in range(n):
            item = {name: self._get(f"{table}.{i}.{name}") for name in fields}
            if item["name"] is None:
                continue
            rows.append({**(base[i] if i < len(base) else {}), **item})
            kept.append(i)
        self._rows[table] = kept
        return rows

    def field_of(self, loc: tuple) -> str | None:
        """The form field a problem at ``loc`` (a location in :attr:`doc`) is shown beside
        (a formation's own problem: its source; a row's: its name), or None (above the
        form) when no field lies along it."""
        parts = [str(p) for p in loc]
        if len(loc) > 1 and loc[0] in self._rows and isinstance(loc[1], int):
            kept = self._rows[loc[0]]
            parts[1] = str(kept[loc[1]]) if loc[1] < len(kept) else parts[1]
        if len(parts) > 1 and parts[0] in FORMATIONS and parts[1] in ("shape", "file") \
                and f"{parts[0]}.file" in self.values:
            parts[1] = "source" if parts[1] == "shape" else "file"
        for end in range(len(parts), 0, -1):
            name = ".".join(parts[:end])
            # a formation's own problem goes beside its source, a row's beside its name
            for field in (name, f"{name}.source", f"{name}.name"):
                if field in self.values:
                    return field
        return None

    def add_problems(self, problems: list[tuple[tuple, str]]) -> None:
        """Each problem next to its field (or above the form, saying where)."""
        for loc, message in problems:
            name = self.field_of(loc)
            where = ".".join(str(p) for p in loc)
            self.errors.add(name, message if name else f"{where or 'the spec'}: {message}")


def _text(value: Any) -> str:
    if value is None:
        return ""
    return f"{value:g}" if isinstance(value, float) else str(value)


def _without_empty(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` without the ``None`` an empty field left (the model's default then holds;
    ``start: None`` stays: the home grid)."""
    def clean(value: Any) -> Any:
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items() if v is not None}
        if isinstance(value, list):
            return [clean(v) for v in value]
        return value
    return {k: (v if k == "start" and v is None else clean(v)) for k, v in doc.items()}
