#!/usr/bin/env bash
# Stops a real `voxtrack track` mid-run, first with SIGKILL, then with SIGINT (Ctrl-C), and
# re-reads what it left with independent readers (export-check; the Python C3D check when
# PYTHON names an interpreter with `c3d` or `ezc3d`).
#
#   cargo build -p voxtrack-cli -p voxtrack-export
#   bash crates/voxtrack-export/scripts/kill_check.sh [WORK_DIR]
#   PYTHON=/tmp/c3dcheck/bin/python bash crates/voxtrack-export/scripts/kill_check.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
BIN=${VOXTRACK:-target/debug/voxtrack}
CHECK=${EXPORT_CHECK:-target/debug/export-check}
WORK=${1:-/tmp/voxtrack-kill-check}
AFTER=${AFTER_FRAMES:-10}
mkdir -p "$WORK"
if [ ! -f "$WORK/data/truth.json" ]; then
  "$BIN" synth --motion demo --out "$WORK/data" --frames 90 --width 320 --height 240 >/dev/null 2>&1
fi

frames_in() { local n; n=$(grep -c '"index"' "$1/track.json" 2>/dev/null) || true; echo "${n:-0}"; }

run_and_stop() { # SIGNAL OUT
  local signal=$1 out=$2
  rm -rf "$out"
  "$BIN" track "$WORK/data" --out "$out" --no-progress --save-hull --save-masks >"$out.stdout" 2>"$out.stderr" &
  local pid=$!
  until [ "$(frames_in "$out")" -ge "$AFTER" ]; do
    if ! kill -0 "$pid" 2>/dev/null; then echo "track ended before $AFTER frames"; cat "$out.stderr"; exit 1; fi
    sleep 0.05
  done
  kill "-$signal" "$pid"
  local rc=0
  wait "$pid" || rc=$?
  echo "== SIG$signal after >= $AFTER frames: exit status $rc"
  "$CHECK" "$out"
  echo "hull files: $(ls "$out/hull" | grep -c '\.ply$'), partial: $(ls -a "$out/hull" | grep -c '\.part$' || true)"
  if [ -n "${PYTHON:-}" ]; then "$PYTHON" crates/voxtrack-export/scripts/check_c3d.py "$out" 2>/dev/null; fi
  return 0
}

run_and_stop KILL "$WORK/killed"
run_and_stop INT "$WORK/interrupted"
echo "== stdout of the interrupted run:"
cat "$WORK/interrupted.stdout"
