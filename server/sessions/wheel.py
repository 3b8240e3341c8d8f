"""The student library as a wheel built from this tree, for ``pip install <server>/client/...``.

A pure-Python wheel (``py3-none-any``) of the ``client_api`` package alone, distribution
``showlab-client`` at the project's version, requiring the project's base dependencies (those
of ``pyproject.toml``'s ``[project] dependencies``: numpy, pydantic, websockets — the server's
packages are the ``[server]`` extra). Built in memory with :mod:`zipfile` (the wheel format is
a zip with ``METADATA``, ``WHEEL`` and a ``RECORD`` of SHA-256 hashes; no build backend is
needed, and none but setuptools — which would package the whole tree — is installed), so a
course server needs no build step. Deterministic: the same tree gives the same bytes (fixed
timestamps, sorted entries). Built once per process, on first use.
"""

from __future__ import annotations

import base64
import hashlib
import io
import tomllib
import zipfile
from dataclasses import dataclass
from functools import cache
from pathlib import Path

#: The tree the wheel is built from (client_api and pyproject.toml are in it).
ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "client_api"
DISTRIBUTION = "showlab-client"
#: Where the server serves it; the file name follows.
URL_PATH = "/client"
#: Every entry's timestamp (zip's earliest), so the bytes depend on the contents only.
_EPOCH = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True)
class Wheel:
    filename: str
    data: bytes


def project() -> dict:
    """``pyproject.toml``'s ``[project]`` table."""
    with open(ROOT / "pyproject.toml", "rb") as f:
        return tomllib.load(f)["project"]


def wheel_filename() -> str:
    """``showlab_client-<version>-py3-none-any.whl``."""
    return f"{DISTRIBUTION.replace('-', '_')}-{project()['version']}-py3-none-any.whl"


def install_command(base_url: str) -> str:
    """The one command that installs the student library from the server at ``base_url``."""
    return f"pip install {base_url.rstrip('/')}{URL_PATH}/{wheel_filename()}"


@cache
def client_wheel() -> Wheel:
    """The wheel of this tree's ``client_api`` (built on the first call, then kept)."""
    meta = project()
    dist_info = f"{DISTRIBUTION.replace('-', '_')}-{meta['version']}.dist-info"
    files: list[tuple[str, bytes]] = [
        (path.relative_to(ROOT).as_posix(), path.read_bytes())
        for path in sorted((ROOT / PACKAGE).rglob("*.py")) if "__pycache__" not in path.parts]
    files.append((f"{dist_info}/METADATA", _metadata(meta).encode()))
    files.append((f"{dist_info}/WHEEL", b"Wheel-Version: 1.0\nGenerator: showlab "
                  b"(server.sessions.wheel)\nRoot-Is-Purelib: true\nTag: py3-none-any\n"))
    files.append((f"{dist_info}/top_level.txt", f"{PACKAGE}\n".encode()))
    record = "".join(f"{name},sha256={_digest(data)},{len(data)}\n" for name, data in files)
    files.append((f"{dist_info}/RECORD", (record + f"{dist_info}/RECORD,,\n").encode()))
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in files:
            info = zipfile.ZipInfo(name, _EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    return Wheel(wheel_filename(), buffer.getvalue())


def _metadata(meta: dict) -> str:
    lines = ["Metadata-Version: 2.1", f"Name: {DISTRIBUTION}", f"Version: {meta['version']}",
             "Summary: Showlab's student library: fly drone light shows on a course server",
             f"Requires-Python: {meta['requires-python']}"]
    lines += [f"Requires-Dist: {requirement}" for requirement in meta["dependencies"]]
    return "\n".join(lines) + "\n"


def _digest(data: bytes) -> str:
    """RECORD's hash: urlsafe base64 of the SHA-256, without padding."""
    return base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
