#!/usr/bin/env bash
# The main job: set up, run the three thesis deployments (center, single, double; 20 s each)
# and the 120 s capture with gain-scheduled PD tension control and station-keeping; print the
# indices and verdicts, and write CSV + plots under out/deploy/ and out/capture/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/tnet deploy all --out out/deploy "$@"
.venv/bin/tnet capture gain_scheduled_station_keeping --out out/capture
