"""docker-compose.yml and the Dockerfile, checked without Docker: the services, the named
volumes, the health checks and their order, a scalable worker with what the sandbox needs,
settings that are real ``Settings`` fields, and commands the ``showlab`` CLI accepts."""

from __future__ import annotations

import re
import shlex

import pytest
import yaml

from server.cli import COMMANDS, build_parser
from server.settings import Settings
from tests.server.live import ROOT

COMPOSE = yaml.safe_load((ROOT / "docker-compose.yml").read_text())
DOCKERFILE = (ROOT / "Dockerfile").read_text()
SERVICES = COMPOSE["services"]


def _instructions() -> list[tuple[str, str]]:
    """The Dockerfile's (instruction, arguments), continued lines joined, comments dropped."""
    lines = [ln for ln in DOCKERFILE.splitlines() if not ln.lstrip().startswith("#")]
    joined = re.sub(r"\\\n", " ", "\n".join(lines))
    return [(ln.split(None, 1)[0], ln.split(None, 1)[1]) for ln in joined.splitlines()
            if ln.strip()]


INSTRUCTIONS = _instructions()


def _args(instruction: str) -> list[str]:
    return [a for i, a in INSTRUCTIONS if i == instruction]


def _showlab_commands() -> list[list[str]]:
    """Every ``showlab ...`` command line of the compose file and the Dockerfile."""
    lines = [s["command"] for s in SERVICES.values() if "command" in s]
    lines += [yaml.safe_load(a) for a in _args("CMD")]
    return [line for line in lines if line[0] == "showlab"]


def test_services_volumes_and_health_checks() -> None:
    assert set(SERVICES) == {"db", "server", "worker"}
    db, server, worker = SERVICES["db"], SERVICES["server"], SERVICES["worker"]
    assert db["image"] == "postgres:15"
    assert "pg_isready" in " ".join(db["healthcheck"]["test"])
    assert any(v.startswith("pgdata:") for v in db["volumes"])
    assert "/api/v1/healthz" in " ".join(server["healthcheck"]["test"])
    assert server["depends_on"]["db"]["condition"] == "service_healthy"
    assert worker["depends_on"]["db"]["condition"] == "service_healthy"
    assert set(COMPOSE["volumes"]) == {"pgdata", "showlab-data"}
    # the server and the workers share the data folder the artefacts are in
    data_dir = server["environment"]["SHOWLAB_DATA_DIR"]
    assert worker["environment"]["SHOWLAB_DATA_DIR"] == data_dir
    for s in (server, worker):
        assert f"showlab-data:{data_dir}" in s["volumes"]


def test_the_worker_scales_and_may_use_namespaces() -> None:
    worker = SERVICES["worker"]
    # `--scale worker=N` needs no fixed name and no host port
    assert "container_name" not in worker and "ports" not in worker
    assert {"seccomp=unconfined", "apparmor=unconfined",
            "systempaths=unconfined"} <= set(worker["security_opt"])
    assert not worker.get("privileged", False)


@pytest.mark.parametrize("service", ["server", "worker"])
def test_every_setting_is_a_settings_field(service: str) -> None:
    env = SERVICES[service]["environment"]
    assert env["SHOWLAB_QUEUE"] == "procrastinate"
    assert env["SHOWLAB_DATABASE_URL"].startswith("postgresql+psycopg://")
    assert env["SHOWLAB_DATABASE_URL"] == SERVICES["server"]["environment"][
        "SHOWLAB_DATABASE_URL"]
    for name in env:
        assert name.startswith("SHOWLAB_"), name
        assert name.removeprefix("SHOWLAB_").lower() in Settings.model_fields, name
    for name in re.findall(r"\b(SHOWLAB_\w+)=", " ".join(_args("ENV"))):
        assert name.removeprefix("SHOWLAB_").lower() in Settings.model_fields, name


def test_the_commands_exist() -> None:
    commands = _showlab_commands()
    assert {c[1] for c in commands} == {"serve", "worker"}
    parser = build_parser()
    for line in commands:
        assert line[1] in COMMANDS
        parser.parse_args(line[1:])  # SystemExit on an unknown option


def test_the_image_has_the_sandbox_and_the_project() -> None:
    assert _args("FROM") == ["python:3.11-slim"]
    runs = [shlex.split(a) for a in _args("RUN")]
    words = [w for run in runs for w in run]
    assert "apt-get" in words and "bubblewrap" in words
    assert " ".join(words).count("pip install --no-cache-dir -e .[server]") == 1
    # the sandbox's interpreter (server.runner.sandbox.guest_python) is /usr/bin/python3.11
    assert "/usr/bin/python3.11" in words
    for copied in _args("COPY"):
        for source in copied.split()[:-1]:
            assert (ROOT / source).exists(), source
