"""Where the browser tests write the screenshots the docs show.

Into ``docs/images`` only when asked (``SHOWLAB_UPDATE_DOCS_IMAGES=1``); otherwise into a
scratch folder removed when the test process exits, so a test run leaves the tree clean.
"""

from __future__ import annotations

import atexit
import os
import shutil
import tempfile
from pathlib import Path

DOCS_IMAGES = Path(__file__).resolve().parents[1] / "docs" / "images"
UPDATE_DOCS_IMAGES = os.environ.get("SHOWLAB_UPDATE_DOCS_IMAGES") == "1"
_scratch: Path | None = None


def images_folder(sub: str = "") -> Path:
    """``docs/images/<sub>`` when updating the docs' images, else the same folder in this
    process's scratch space; it exists."""
    global _scratch
    if UPDATE_DOCS_IMAGES:
        base = DOCS_IMAGES
    else:
        if _scratch is None:
            _scratch = Path(tempfile.mkdtemp(prefix="showlab-docs-images-"))
            atexit.register(shutil.rmtree, _scratch, True)
        base = _scratch
    folder = base / sub
    folder.mkdir(parents=True, exist_ok=True)
    return folder
