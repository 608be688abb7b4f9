#!/usr/bin/env bash
# The main job: set up, run the three thesis deployments (center, single, double; 20 s each)
# and the 120 s capture with gain-scheduled PD tension control and station-keeping through the
# ROS 2 node graph (physics, gain-scheduled and station-keeping nodes as processes over DDS);
# print the indices and verdicts, and write CSV + plots under out/deploy/ and out/graph/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/tnet deploy all --out out/deploy "$@"
.venv/bin/tnet graph gain_scheduled_station_keeping --out out/graph --plots
