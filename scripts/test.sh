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
cd "$root"
.venv/bin/python -m ruff check client_api planner server tests bench examples
exec .venv/bin/python -m pytest "$@"
