#!/usr/bin/env bash
# Create (or reuse) .venv with Python 3.11+ and install Showlab with its pinned dependencies.
# Usage: source scripts/setup.sh [extra]   (extra: "dev" for the test tools; the server's
# packages, extra "server", are always installed here)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-python3}"
if [ ! -x "$root/.venv/bin/python" ]; then
    "$python" -m venv "$root/.venv"
fi
stamp="$root/.venv/.installed-${1:-base}"
if [ ! -f "$stamp" ] || [ "$root/pyproject.toml" -nt "$stamp" ]; then
    "$root/.venv/bin/python" -m pip install --quiet --upgrade pip
    spec="$root[server${1:+,$1}]"
    if [ "${1:-}" = dev ]; then
        # the tests run the learning lab too: its [learn] extra needs the CPU build of torch
        # installed first (any other torch spec pulls a multi-GB CUDA build)
        "$root/.venv/bin/python" -m pip install --quiet torch==2.13.0
        spec="$root[server,dev,learn]"
    fi
    "$root/.venv/bin/python" -m pip install --quiet -e "$spec"
    # compile the simulator's kernels now (about 10 s, once) rather than in the first show
    (cd "$root" && "$root/.venv/bin/python" -m server.sim.kernels)
    touch "$stamp"
fi
