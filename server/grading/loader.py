"""Read ``assignment.yaml`` files: every problem named with its file, line and location.

The YAML is parsed once: PyYAML's composed node tree keeps a mark (line) per node, and the
data is constructed from that tree; pydantic's error locations
(``("rubric", 2, "check")``) are walked down that tree to the deepest node that exists, so a
missing key points at its parent mapping and an unknown key at itself. Loading a folder keeps
the good assignments and reports the bad ones.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np
import yaml
from pydantic import ValidationError

from server.grading.assignment import Assignment
from server.grading.namespace import known_field

ASSIGNMENT_FILE = "assignment.yaml"
#: Files every assignment folder holds beside its YAML.
BESIDE = ("README.md", "starter.py", "solution.py")


@dataclass(frozen=True)
class Problem:
    """One thing wrong in a file: ``line`` is 1-based (None: the file as a whole)."""

    path: Path
    line: int | None
    where: str
    message: str

    def __str__(self) -> str:
        at = f"{self.path}:{self.line}" if self.line else str(self.path)
        return f"{at}: {self.where + ': ' if self.where else ''}{self.message}"


class AssignmentFileError(ValueError):
    """A bad assignment file; ``problems`` lists each one (str: one per line)."""

    def __init__(self, problems: list[Problem]):
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


@dataclass(frozen=True)
class LoadedAssignment:
    """An assignment that validated, with its folder (formation files, README, scripts)."""

    slug: str
    folder: Path
    spec: Assignment

    def read(self, name: str) -> str:
        return (self.folder / name).read_text(encoding="utf-8")

    @cached_property
    def start_points(self) -> np.ndarray | None:
        """(N, 3) m of the ``start`` formation (None without one), built once per loaded
        assignment and shared read-only by every run graded against it (a changed folder is
        a new :class:`LoadedAssignment`)."""
        return None if self.spec.start is None else _frozen(
            self.spec.start_points(self.folder))

    @cached_property
    def target_points(self) -> np.ndarray:
        """(M, 3) m of the ``target`` formation, built once as :attr:`start_points`."""
        return _frozen(self.spec.target_points(self.folder))


def _frozen(points: np.ndarray) -> np.ndarray:
    points = np.array(points, dtype=np.float64)
    points.flags.writeable = False
    return points


@dataclass
class Catalogue:
    """The result of loading a folder of assignments: the good ones by slug and the bad."""

    assignments: dict[str, LoadedAssignment] = field(default_factory=dict)
    errors: list[AssignmentFileError] = field(default_factory=list)


def load_assignment(folder: str | Path) -> LoadedAssignment:
    """Load ``folder/assignment.yaml``; :class:`AssignmentFileError` listing every problem."""
    folder = Path(folder)
    path = folder / ASSIGNMENT_FILE
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        problem = Problem(path, None, "", f"cannot be read: {exc.strerror}")
        raise AssignmentFileError([problem]) from None
    loader = yaml.SafeLoader(text)  # parsed once: the node tree (lines) and the data from it
    try:
        node = loader.get_single_node()
        data = None if node is None else loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        problem = Problem(path, mark.line + 1 if mark else None, "",
                          f"not valid YAML: {exc.problem or exc.context}")
        raise AssignmentFileError([problem]) from None
    finally:
        loader.dispose()
    if not isinstance(data, dict):
        raise AssignmentFileError([Problem(path, 1, "", "must be a mapping of fields "
                                                        "(title: ..., drones: ..., ...)")])
    try:
        spec = Assignment.model_validate(data)
    except ValidationError as exc:
        raise AssignmentFileError([
            Problem(path, _line(node, err["loc"]), _where(err["loc"]), error_message(err))
            for err in exc.errors()]) from None
    problems = [Problem(path, _line(node, loc), _where(loc), msg)
                for loc, msg in spec.problems(folder, known_field)]
    problems += [Problem(folder / name, None, "", "is missing (every assignment has "
                         f"{', '.join(BESIDE)})") for name in BESIDE
                 if not (folder / name).is_file()]
    if problems:
        raise AssignmentFileError(problems)
    return LoadedAssignment(folder.name, folder, spec)


def load_assignments(root: str | Path) -> Catalogue:
    """Every ``root/<slug>/assignment.yaml``: the good ones, and an error per bad one."""
    out = Catalogue()
    for folder in sorted(p.parent for p in Path(root).glob(f"*/{ASSIGNMENT_FILE}")):
        try:
            loaded = load_assignment(folder)
        except AssignmentFileError as exc:
            out.errors.append(exc)
        else:
            out.assignments[loaded.slug] = loaded
    return out


def _line(node: yaml.Node | None, loc: tuple) -> int | None:
    """1-based line of the deepest node along ``loc``: a scalar's own line, a mapping's or
    list's key line (where ``target:`` is written, not its first entry)."""
    if node is None:
        return None
    line = node.start_mark.line
    for part in loc:
        found = _child(node, part)
        if found is None:
            break
        key, node = found
        scalar = isinstance(node, yaml.ScalarNode)
        line = node.start_mark.line if scalar or key is None else key.start_mark.line
    return line + 1


def _child(node: yaml.Node, part: object) -> tuple[yaml.Node | None, yaml.Node] | None:
    """``(key node or None, value node)`` of ``part`` in a mapping or sequence node."""
    if isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            if key.value == str(part):
                return key, value
    if isinstance(node, yaml.SequenceNode) and isinstance(part, int) and part < len(node.value):
        return None, node.value[part]
    return None


def _where(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def error_message(err: dict) -> str:
    """One pydantic error as a sentence an instructor can act on."""
    msg = err["msg"].removeprefix("Value error, ")
    if err["type"] == "extra_forbidden":
        return "unknown field (a typo?)"
    if err["type"] == "missing":
        return "is required"
    if not isinstance(err.get("input"), dict | list):
        return f"{msg} (got {err['input']!r})"
    return msg
