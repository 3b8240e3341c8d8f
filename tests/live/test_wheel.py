"""The student library's wheel: ``client_api`` alone with the project's base requirements, a
RECORD whose hashes and sizes are the files', the same bytes every build, served without a
login at the file name the install command names."""

from __future__ import annotations

import base64
import hashlib
import io
import zipfile

from server.sessions.wheel import PACKAGE, Wheel, client_wheel, project, wheel_filename
from tests.live.test_light_install import base_requirements

VERSION = project()["version"]
DIST_INFO = f"showlab_client-{VERSION}.dist-info"


def _entries(wheel: Wheel) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(wheel.data)) as zf:
        return {name: zf.read(name) for name in zf.namelist()}


def test_the_wheel_holds_client_api_and_its_metadata_only():
    entries = _entries(client_wheel())
    assert wheel_filename() == f"showlab_client-{VERSION}-py3-none-any.whl"
    tops = {name.split("/")[0] for name in entries}
    assert tops == {PACKAGE, DIST_INFO}
    assert f"{PACKAGE}/transports/remote.py" in entries
    assert not [n for n in entries if "__pycache__" in n or n.endswith(".pyc")]
    metadata = entries[f"{DIST_INFO}/METADATA"].decode().splitlines()
    assert "Name: showlab-client" in metadata and f"Version: {VERSION}" in metadata
    assert [line.removeprefix("Requires-Dist: ") for line in metadata
            if line.startswith("Requires-Dist:")] == [str(r) for r in base_requirements()]
    assert "Tag: py3-none-any" in entries[f"{DIST_INFO}/WHEEL"].decode()


def test_the_record_lists_every_file_with_its_hash_and_size():
    entries = _entries(client_wheel())
    rows = [line.split(",") for line in entries[f"{DIST_INFO}/RECORD"].decode().splitlines()]
    assert sorted(r[0] for r in rows) == sorted(entries)
    for name, digest, size in rows:
        if name == f"{DIST_INFO}/RECORD":
            assert (digest, size) == ("", "")
            continue
        data = entries[name]
        expected = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=")
        assert digest == f"sha256={expected.decode()}" and int(size) == len(data)


def test_the_wheel_is_the_same_bytes_every_build():
    client_wheel.cache_clear()
    first = client_wheel()
    client_wheel.cache_clear()
    assert client_wheel().data == first.data


def test_the_server_serves_it_without_a_login(server):
    import httpx

    with httpx.Client(base_url=server.url) as anonymous:
        got = anonymous.get(f"/client/{wheel_filename()}")
        assert got.status_code == 200 and got.content == client_wheel().data
        wrong = anonymous.get("/client/showlab_client-0.0.1-py3-none-any.whl")
    assert wrong.status_code == 404 and wheel_filename() in wrong.text  # names the right one
