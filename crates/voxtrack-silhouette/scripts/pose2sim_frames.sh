#!/usr/bin/env bash
# Extracts every 4th frame of the pose2sim-demo videos (25 per camera, full size) as PNG for
# the `recording_plate` example.
#   crates/voxtrack-silhouette/scripts/pose2sim_frames.sh [OUT_DIR]   (default /tmp/voxtrack-pose2sim)
# Needs Debian's ffmpeg (apt-get update && apt-get install -y ffmpeg).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../../../../shared/data/multiview/pose2sim-demo/videos"
out="${1:-/tmp/voxtrack-pose2sim}"
if [ ! -d "$data" ]; then
    echo "skipped: ../shared/data missing ($data)" >&2
    exit 0
fi
command -v ffmpeg >/dev/null || { echo "ffmpeg not found: apt-get update && apt-get install -y ffmpeg" >&2; exit 1; }
for cam in 01 02 03 04; do
    dir="$out/cam$cam"
    mkdir -p "$dir"
    if [ -z "$(ls -A "$dir")" ]; then
        ffmpeg -loglevel fatal -i "$data/cam$cam.mp4" -vf "select=not(mod(n\,4))" -fps_mode passthrough \
            -pix_fmt rgb24 "$dir/%04d.png"
    fi
done
echo "$out"
