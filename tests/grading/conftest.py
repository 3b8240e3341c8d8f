"""Shared pieces of the grading tests: the real assignments, and the marker that skips
sandboxed grading where bubblewrap is not installed."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

ASSIGNMENTS = Path(__file__).resolve().parents[2] / "assignments"

needs_bwrap = pytest.mark.skipif(
    shutil.which("bwrap") is None,
    reason="bubblewrap is not installed (apt-get install -y bubblewrap; scripts/test.sh does "
           "it as root, as CI does): grading runs every script in the real sandbox")
