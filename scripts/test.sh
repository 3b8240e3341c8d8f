#!/usr/bin/env bash
# Set up everything the test suite needs and run all of it.
# Usage: bash scripts/test.sh [pytest args...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" dev
# Debian packages the tests drive: Chromium (browser tests), bubblewrap (the grader's sandbox,
# tests/runner) and PostgreSQL (the database tests run on it as well as on SQLite). Installed
# where we may, as root with apt (as CI is); elsewhere those tests say why they are skipped.
if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    missing=()
    [ -x /usr/bin/chromium ] || missing+=(chromium)
    command -v bwrap >/dev/null || missing+=(bubblewrap)
    command -v pg_ctlcluster >/dev/null || missing+=(postgresql)
    if [ "${#missing[@]}" -gt 0 ]; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
    fi
    # as root the sandbox runs scripts as its own unprivileged account
    # (server.runner.sandbox.ensure_sandbox_user does the same)
    id showlab-sandbox >/dev/null 2>&1 ||
        useradd --system --no-create-home --shell /usr/sbin/nologin showlab-sandbox
    # a PostgreSQL server, a role that may create the tests' throw-away databases, and its URL
    if [ -z "${SHOWLAB_TEST_POSTGRES_URL:-}" ]; then
        pg_version="$(ls /usr/lib/postgresql | sort -n | tail -1)"
        pg_ctlcluster "$pg_version" main start >/dev/null 2>&1 ||
            pg_ctlcluster "$pg_version" main status >/dev/null
        psql_as_postgres() { su postgres -c "psql -qtAc \"$1\""; }
        psql_as_postgres "SELECT 1 FROM pg_roles WHERE rolname='showlab_test'" | grep -q 1 ||
            psql_as_postgres "CREATE ROLE showlab_test LOGIN CREATEDB PASSWORD 'showlab_test'"
        psql_as_postgres "SELECT 1 FROM pg_database WHERE datname='showlab_test'" | grep -q 1 ||
            su postgres -c "createdb -O showlab_test showlab_test"
        export SHOWLAB_TEST_POSTGRES_URL="postgresql+psycopg://showlab_test:showlab_test@127.0.0.1:5432/showlab_test"
    fi
fi
cd "$root"
.venv/bin/python -m ruff check client_api control planner server tests bench examples
exec .venv/bin/python -m pytest "$@"
