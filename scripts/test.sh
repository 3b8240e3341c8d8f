#!/usr/bin/env bash
# Set up everything the test suite needs and run all of it.
# Usage: bash scripts/test.sh [pytest args...]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh" dev
# Browser tests drive Debian's Chromium; install it where we may (root with apt), as CI does.
if [ ! -x /usr/bin/chromium ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null
fi
# The database tests run against PostgreSQL too: Debian's server, a role that may create the
# throw-away databases the tests make, and its URL. Root with apt only; elsewhere set
# SHOWLAB_TEST_POSTGRES_URL yourself (the tests say they are skipped without it).
if [ -z "${SHOWLAB_TEST_POSTGRES_URL:-}" ] && [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    if ! command -v pg_ctlcluster >/dev/null; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq postgresql >/dev/null
    fi
    pg_version="$(ls /usr/lib/postgresql | sort -n | tail -1)"
    pg_ctlcluster "$pg_version" main start >/dev/null 2>&1 || pg_ctlcluster "$pg_version" main status >/dev/null
    su postgres -c "psql -qtAc \"SELECT 1 FROM pg_roles WHERE rolname='showlab_test'\"" | grep -q 1 ||
        su postgres -c "psql -qc \"CREATE ROLE showlab_test LOGIN CREATEDB PASSWORD 'showlab_test'\""
    su postgres -c "psql -qtAc \"SELECT 1 FROM pg_database WHERE datname='showlab_test'\"" | grep -q 1 ||
        su postgres -c "createdb -O showlab_test showlab_test"
    export SHOWLAB_TEST_POSTGRES_URL="postgresql+psycopg://showlab_test:showlab_test@127.0.0.1:5432/showlab_test"
fi
cd "$root"
.venv/bin/python -m ruff check client_api planner server tests bench examples
exec .venv/bin/python -m pytest "$@"
