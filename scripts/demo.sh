#!/usr/bin/env bash
# Set up Showlab and start the course server on its embedded default (SQLite in ./showlab-data)
# with demo data: an instructor, two students and a course holding the assignments of
# assignments/. Open the printed address (http://127.0.0.1:8000/) and log in with a printed
# login (also kept in showlab-data/demo-logins.txt). Ctrl+C stops it; a restart keeps all data.
# Usage: bash scripts/demo.sh [showlab serve options, e.g. --port 8001 --workers 1]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
exec .venv/bin/showlab serve "$@"
