"""Trained leader policies shipped with Showlab, by name (``control/policies/MANIFEST.toml``).

Each MANIFEST table is one name (``greedy-ddpg``, ``ddpg``) with the policy's ``file`` (beside
the MANIFEST), the exact ``command`` and ``commit`` that trained it, and why that seed was
chosen. ``showlab learn eval --policy NAME`` resolves a name here before trying it as a path.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

#: Where the shipped policies and their MANIFEST live.
POLICY_DIR = Path(__file__).resolve().parent.parent / "policies"


def manifest(folder: Path = POLICY_DIR) -> dict[str, dict]:
    """The MANIFEST's tables by policy name ({} when there is none)."""
    path = folder / "MANIFEST.toml"
    return tomllib.loads(path.read_text()) if path.is_file() else {}


def shipped_names(folder: Path = POLICY_DIR) -> list[str]:
    """The shipped policies' names, sorted."""
    return sorted(manifest(folder))


def shipped_path(name: str, folder: Path = POLICY_DIR) -> Path | None:
    """The file of the shipped policy ``name``, or None if no policy ships by that name."""
    entry = manifest(folder).get(name)
    return folder / entry["file"] if entry else None
