#!/usr/bin/env bash
# Saves a PNG of a voxtrack recording from the rerun viewer run headless (no display needed;
# software Vulkan through Mesa's lavapipe works):
#   crates/voxtrack-viz/scripts/screenshot.sh FILE.rrd OUT.png [WIDTHxHEIGHT]
# Needs `pip install rerun-sdk==0.36.3` (the viewer and the blueprint API).
set -euo pipefail
rrd=$1; png=$2; size=${3:-1280x720}
here=$(cd "$(dirname "$0")" && pwd)
rbl=$(mktemp --suffix=.rbl)
trap 'rm -f "$rbl"' EXIT
python3 "$here/blueprint.py" "$rbl"
# RUST_LOG=error keeps the viewer's notifications (software rasterizer…) off the picture.
RUST_LOG=error timeout 300 rerun --headless --window-size "$size" --screenshot-to "$png" "$rrd" "$rbl"
