#!/usr/bin/env bash
# Extracts the Utrecht 4-camera frames (plates and video) as PNG for the `utrecht` example.
#   crates/voxtrack-silhouette/scripts/utrecht_frames.sh [OUT_DIR]   (default /tmp/voxtrack-utrecht)
# Needs Debian's ffmpeg (apt-get update && apt-get install -y ffmpeg).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
data="$here/../../../../shared/data/multiview/utrecht-4cam"
out="${1:-/tmp/voxtrack-utrecht}"
if [ ! -d "$data" ]; then
    echo "skipped: ../shared/data missing ($data)" >&2
    exit 0
fi
command -v ffmpeg >/dev/null || { echo "ffmpeg not found: apt-get update && apt-get install -y ffmpeg" >&2; exit 1; }
for cam in 1 2 3 4; do
    for clip in background video; do
        dir="$out/cam$cam/$clip"
        mkdir -p "$dir"
        if [ -z "$(ls -A "$dir")" ]; then
            ffmpeg -loglevel fatal -i "$data/cam$cam/$clip.avi" -fps_mode passthrough -pix_fmt rgb24 "$dir/%06d.png"
        fi
    done
done
echo "$out"
