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
# The grader's sandbox (tests/runner) runs scripts under bubblewrap and, when we are root, as
# its own unprivileged account (server.runner.sandbox.ensure_sandbox_user does the same).
if [ "$(id -u)" = 0 ]; then
    if ! command -v bwrap >/dev/null && command -v apt-get >/dev/null; then
        apt-get update -qq
        DEBIAN_FRONTEND=noninteractive apt-get install -y -qq bubblewrap >/dev/null
    fi
    id showlab-sandbox >/dev/null 2>&1 ||
        useradd --system --no-create-home --shell /usr/sbin/nologin showlab-sandbox
fi
cd "$root"
.venv/bin/python -m ruff check client_api planner server tests bench examples
exec .venv/bin/python -m pytest "$@"
