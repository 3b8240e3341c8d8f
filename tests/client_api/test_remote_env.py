"""Choosing a course-server show from the environment, before any connection is made."""

from __future__ import annotations

import pytest

from client_api import Show, TransportError
from client_api.remote_env import remote_arguments
from client_api.transports.remote import sessions_url

SERVER = {"SHOWLAB_SERVER": "https://showlab.example.org"}


def test_a_server_without_a_token_says_how_to_get_one():
    with pytest.raises(TransportError, match="SHOWLAB_TOKEN is not: make an API token on the "
                                             "course server"):
        Show.from_env(SERVER)


def test_the_simulators_variables_go_to_the_server_as_they_are():
    args = remote_arguments({**SERVER, "SHOWLAB_TOKEN": "slt_x", "SHOWLAB_DRONES": "12",
                             "SHOWLAB_LOSS": "0.1", "SHOWLAB_HOME": "/elsewhere",
                             "SHOWLAB_SPEED": "0", "SHOWLAB_KEEP": "yes",
                             "SHOWLAB_ASSIGNMENT": "3", "SHOWLAB_SCENARIO": "calm"})
    assert args["environment"] == {"SHOWLAB_DRONES": "12", "SHOWLAB_LOSS": "0.1"}
    assert (args["speed"], args["keep"], args["assignment"], args["scenario"]) == (
        0.0, True, 3, "calm")
    defaults = remote_arguments({**SERVER, "SHOWLAB_TOKEN": "slt_x"})
    assert (defaults["speed"], defaults["keep"], defaults["assignment"]) == (1.0, False, None)


@pytest.mark.parametrize(("name", "value", "expected"), [
    ("SHOWLAB_SPEED", "fast", "expected a speed factor >= 0"),
    ("SHOWLAB_SPEED", "-1", "expected a speed factor >= 0"),
    ("SHOWLAB_ASSIGNMENT", "crossing", "expected an assignment id"),
    ("SHOWLAB_KEEP", "maybe", "expected 1 or 0")])
def test_a_malformed_setting_names_the_variable(name, value, expected):
    with pytest.raises(TransportError, match=f"{name}='{value}' is not valid: {expected}"):
        remote_arguments({**SERVER, "SHOWLAB_TOKEN": "slt_x", name: value})


def test_the_sessions_endpoint_of_a_server_address():
    assert sessions_url("http://127.0.0.1:8000") == "ws://127.0.0.1:8000/api/v1/sessions"
    assert sessions_url("https://lab.example.org/showlab/") == (
        "wss://lab.example.org/showlab/api/v1/sessions")
    with pytest.raises(TransportError, match="like https://showlab.example.org"):
        sessions_url("showlab.example.org")


def test_an_unreachable_server_is_a_transport_error():
    from tests.server.live import free_port

    with pytest.raises(TransportError, match="could not reach the course server"):
        Show.remote(f"http://127.0.0.1:{free_port()}", "slt_x")
