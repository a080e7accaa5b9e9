#!/usr/bin/env bash
# The main job: the paper's recovery scenario through the ROS 2 graph (lockstep, loopback-only DDS),
# recorded to a rosbag2 MCAP bag and analysed into metrics, figures and a report.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$root/tools/setup-venv.sh"
out="${1:-$root/runs/$(date +%Y%m%d-%H%M%S)}"
exec "$root/.venv/bin/auv-sync" run --out "$out"
