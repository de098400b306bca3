#!/usr/bin/env python3
"""OpenCV MOG2 beside our mixture model on the same voxtrack-synth frames, in one run.

Not a build dependency. Needs `pip install opencv-python-headless numpy`.

    python3 crates/voxtrack-silhouette/benches/mog2_compare.py [--frames 300] [--condition all] [--keep DIR]

1. Runs our `quality` example (release build), which renders the condition with
   voxtrack-synth, runs our mixture model (single-threaded, one model per camera, timed
   around `apply` only), and dumps frames, plates and truth masks as PNG plus ours.json.
2. Loads the same PNGs, runs cv2.createBackgroundSubtractorMOG2 (defaults: history 500,
   varThreshold 16, detectShadows on; one per camera; the plate is applied 250 times first,
   so that the automatic rate 1/min(2n, history) has reached 1/500), with
   cv2.setNumThreads(1), timed around `apply` only (thread CPU time, like our figure, so
   other processes on the machine do not count); once with the automatic rate and once
   with our learning rate 0.02 (which can follow the light drift).
3. Scores both against the truth masks (pixels pooled over cameras and frames), raw and
   after the same clean-up (isolated pixels, 3x3 closing, components >= 64 px and >= 10 %
   of the largest; for MOG2 with OpenCV calls), and prints F, ms/frame and the ratios.
"""
import argparse
import glob
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import cv2
import numpy as np

MIN_AREA_PX = 64
KEEP_FRACTION = 0.1
WARM_APPLIES = 250


def cleanup(mask):
    """OpenCV version of our default clean-up."""
    m = mask.astype(np.uint8)
    # Isolated pixels: no set 8-neighbour.
    neighbours = cv2.filter2D(m, -1, np.array([[1, 1, 1], [1, 0, 1], [1, 1, 1]], np.float32),
                              borderType=cv2.BORDER_CONSTANT)
    m = m & (neighbours > 0)
    # Closing 3x3 (dilate outside-empty, erode outside-set).
    kernel = np.ones((3, 3), np.uint8)
    m = cv2.dilate(m, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    m = cv2.erode(m, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=1)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1:
        return m.astype(bool)
    areas = stats[1:, cv2.CC_STAT_AREA]
    threshold = max(MIN_AREA_PX, int(np.ceil(KEEP_FRACTION * areas.max())))
    keep = np.zeros(n, bool)
    keep[1:] = areas >= threshold
    return keep[labels]


def counts(pred, truth):
    tp = int(np.count_nonzero(pred & truth))
    fp = int(np.count_nonzero(pred & ~truth))
    fn = int(np.count_nonzero(~pred & truth))
    return np.array([tp, fp, fn])


def f_measure(c):
    tp, fp, fn = c
    p = tp / (tp + fp) if tp + fp else 1.0
    r = tp / (tp + fn) if tp + fn else 1.0
    return (2 * p * r / (p + r) if p + r else 0.0), p, r


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--condition", default="all")
    ap.add_argument("--keep", help="keep the dumped frames in this directory")
    args = ap.parse_args()

    repo = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", "..", ".."))
    out = args.keep or tempfile.mkdtemp(prefix="voxtrack-mog2-")
    os.makedirs(out, exist_ok=True)
    cmd = ["cargo", "run", "--release", "-q", "-p", "voxtrack-silhouette", "--example", "quality", "--",
           "--frames", str(args.frames), "--condition", args.condition, "--models", "mixture", "--dump", out]
    print("$", " ".join(cmd), file=sys.stderr)
    subprocess.run(cmd, cwd=repo, check=True, stdout=sys.stderr)
    ours = json.load(open(os.path.join(out, "ours.json")))

    cv2.setNumThreads(1)
    cams = sorted(d for d in os.listdir(out) if d.startswith("cam"))
    # (label, learning rate passed to apply; -1 = OpenCV's automatic 1/min(2n, history))
    variants = [("MOG2 default rate", -1.0), ("MOG2 rate 0.02", 0.02)]
    results = {}
    for label, rate in variants:
        raw_c = np.zeros(3, np.int64)
        clean_c = np.zeros(3, np.int64)
        apply_secs = 0.0
        applies = 0
        for cam in cams:
            frames = sorted(glob.glob(os.path.join(out, cam, "*.png")))
            images = [cv2.imread(f, cv2.IMREAD_COLOR) for f in frames]
            truths = [cv2.imread(os.path.join(out, "masks", cam, os.path.basename(f)), cv2.IMREAD_GRAYSCALE) > 127
                      for f in frames]
            plate = cv2.imread(os.path.join(out, "background", cam + ".png"), cv2.IMREAD_COLOR)
            mog = cv2.createBackgroundSubtractorMOG2(history=500, varThreshold=16, detectShadows=True)
            # OpenCV's automatic rate is 1/min(2n, history): apply the plate until it has
            # reached 1/history, or MOG2 learns the person in within its first frames.
            for _ in range(WARM_APPLIES):
                mog.apply(plate)
            for image, truth in zip(images, truths):
                start = time.thread_time()
                mask = mog.apply(image, learningRate=rate)
                apply_secs += time.thread_time() - start
                applies += 1
                fg = mask == 255  # 127 = shadow
                raw_c += counts(fg, truth)
                clean_c += counts(cleanup(fg), truth)
        results[label] = (f_measure(raw_c)[0], f_measure(clean_c)[0], 1e3 * apply_secs / max(applies, 1))

    print(f"condition {ours['condition']}: {ours['frames']} frames x {ours['cameras']} cameras, 640x480, single-threaded")
    print(f"{'':<26} {'F raw':>8} {'F cleaned':>10} {'ms/frame':>9} {'time ours/it':>13}")
    print(f"{'voxtrack mixture':<26} {ours['f_raw']:>8.4f} {ours['f_cleaned']:>10.4f} {ours['ms_per_frame']:>9.3f}")
    summary = {"condition": ours["condition"], "frames": ours["frames"], "ours_ms": ours["ms_per_frame"],
               "ours_f_raw": ours["f_raw"], "ours_f_cleaned": ours["f_cleaned"], "opencv": cv2.__version__}
    for label, (f_raw, f_clean, ms) in results.items():
        print(f"{label + ' (' + cv2.__version__ + ')':<26} {f_raw:>8.4f} {f_clean:>10.4f} {ms:>9.3f} "
              f"{ours['ms_per_frame'] / ms:>13.3f}")
        summary[label] = {"f_raw": f_raw, "f_cleaned": f_clean, "ms": ms, "time_ratio": ours["ms_per_frame"] / ms}
    print(json.dumps(summary))
    if not args.keep:
        shutil.rmtree(out)


if __name__ == "__main__":
    main()
