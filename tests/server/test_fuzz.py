"""Fuzz every route of the OpenAPI schema (schemathesis): whatever a client sends, no route
answers 500, and every answer is what the schema says (status codes, content types,
bodies). Authenticated as a student with an API token, so routes get past the login."""

from __future__ import annotations

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, given, settings

from server.api import create_app
from tests.server.conftest import fast_settings
from tests.server.seed import PASSWORD, seed_world


@pytest.fixture(scope="module")
def api(tmp_path_factory):
    config = fast_settings(tmp_path_factory.mktemp("fuzz") / "data", demo=False)
    seed_world(config.database)
    app = create_app(config)
    with TestClient(app) as client:
        login = client.post("/api/v1/auth/login",
                            json={"username": "stu_a", "password": PASSWORD}).json()
        token = client.post("/api/v1/tokens", json={"name": "fuzz"},
                            headers={"X-CSRF-Token": login["csrf_token"]}).json()["secret"]
    app.state.fuzz_headers = {"Authorization": f"Bearer {token}"}
    return schemathesis.openapi.from_asgi("/api/v1/openapi.json", app)


def test_no_route_fails_or_breaks_its_schema(api) -> None:
    headers = api.app.state.fuzz_headers
    operations = [result.ok() for result in api.get_all_operations()]
    assert len(operations) >= 12
    for operation in operations:
        @given(operation.as_strategy())
        @settings(max_examples=20, deadline=None, derandomize=True, database=None,
                  suppress_health_check=list(HealthCheck))
        def fuzz(case) -> None:
            case.call_and_validate(headers=headers)

        fuzz()
