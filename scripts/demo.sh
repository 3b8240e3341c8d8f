#!/usr/bin/env bash
# Set up Showlab and fly the example show: 16 drones from a ground grid to a ring, watched live
# in the browser 3D view (http://localhost:8080), then kept there for playback. Ctrl+C quits.
# Usage: bash scripts/demo.sh [extra showlab run options]
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/scripts/setup.sh"
cd "$root"
exec .venv/bin/showlab run examples/grid_to_ring.py --drones 16 --view "$@"
