#!/usr/bin/env python3
"""Re-read a `voxtrack track` C3D file with the Python `c3d` and/or `ezc3d` packages.

Usage: check_c3d.py OUT_DIR            (reads OUT_DIR/track.c3d and OUT_DIR/track.json)

Not a build dependency: install into a throwaway environment, e.g.
    python3 -m venv /tmp/c3dcheck && /tmp/c3dcheck/bin/pip install c3d==0.6.0 ezc3d==1.7.2
    /tmp/c3dcheck/bin/python crates/voxtrack-export/scripts/check_c3d.py out

For each package found it prints the labels, units, rate and frame count, and the largest
distance (mm) between the file's points and track.json's joints over tracked frames.
Exits non-zero when a reader fails, a count disagrees or an error exceeds 0.01 mm.
"""
import json
import math
import sys
from pathlib import Path

TOLERANCE_MM = 0.01


def load_track(out):
    track = json.loads((out / "track.json").read_text())
    order = track["joints"]
    frames = []
    for f in track["frames"]:
        frames.append(None if f["lost"] or f["positions"] is None else dict(zip(order, f["positions"])))
    return frames


def compare(name, labels, points, valid, track):
    """points[f][k] = (x, y, z) mm; valid[f][k] bool."""
    worst = 0.0
    checked = 0
    for f, joints in enumerate(track[: len(points)]):
        for k, label in enumerate(labels):
            if joints is None:
                if valid[f][k]:
                    raise SystemExit(f"{name}: frame {f} is lost in track.json but point {label} is valid")
                continue
            if not valid[f][k]:
                raise SystemExit(f"{name}: frame {f} point {label} is invalid but tracked in track.json")
            x, y, z = (1000.0 * v for v in joints[label])
            p = points[f][k]
            worst = max(worst, math.dist((x, y, z), p))
            checked += 1
    return worst, checked


def check_c3d(path, track):
    import c3d  # noqa: PLC0415

    with open(path, "rb") as handle:
        reader = c3d.Reader(handle)
        labels = [s.strip() for s in reader.point_labels]
        units = reader.get("POINT:UNITS").string_value.strip()
        points, valid = [], []
        for _, pts, _ in reader.read_frames():
            points.append([tuple(map(float, p[:3])) for p in pts])
            valid.append([float(p[3]) >= 0.0 for p in pts])
        rate = reader.point_rate
        header_frames = reader.last_frame - reader.first_frame + 1
    worst, checked = compare("c3d", labels, points, valid, track)
    print(f"c3d {c3d.__version__}: {len(points)} frames (header {header_frames}), {len(labels)} points "
          f"{labels[:3]}..., units {units}, rate {rate} Hz; max error vs track.json {worst:.4f} mm over {checked} points")
    return len(points), worst


def check_ezc3d(path, track):
    import ezc3d  # noqa: PLC0415

    data = ezc3d.c3d(str(path))
    labels = [s.strip() for s in data["parameters"]["POINT"]["LABELS"]["value"]]
    units = data["parameters"]["POINT"]["UNITS"]["value"][0].strip()
    rate = float(data["parameters"]["POINT"]["RATE"]["value"][0])
    pts = data["data"]["points"]  # 4 x points x frames, NaN where invalid
    frames = pts.shape[2]
    points = [[tuple(float(pts[a, k, f]) for a in range(3)) for k in range(pts.shape[1])] for f in range(frames)]
    valid = [[not math.isnan(pts[0, k, f]) for k in range(pts.shape[1])] for f in range(frames)]
    worst, checked = compare("ezc3d", labels, points, valid, track)
    print(f"ezc3d {ezc3d.__version__ if hasattr(ezc3d, '__version__') else ''}: {frames} frames, {len(labels)} points, "
          f"units {units}, rate {rate} Hz; max error vs track.json {worst:.4f} mm over {checked} points")
    return frames, worst


def main():
    if len(sys.argv) != 2:
        raise SystemExit(__doc__)
    out = Path(sys.argv[1])
    path = out / "track.c3d"
    track = load_track(out)
    results = []
    for name, check in (("c3d", check_c3d), ("ezc3d", check_ezc3d)):
        try:
            __import__(name)
        except ImportError:
            print(f"{name}: not installed, skipped")
            continue
        results.append(check(path, track))
    if not results:
        raise SystemExit("neither c3d nor ezc3d is installed")
    for frames, worst in results:
        if worst > TOLERANCE_MM:
            raise SystemExit(f"error {worst:.4f} mm over the tolerance {TOLERANCE_MM} mm")
        if abs(frames - len(track)) > 1:
            raise SystemExit(f"{frames} frames in the C3D, {len(track)} in track.json")
    print("ok")


if __name__ == "__main__":
    main()
