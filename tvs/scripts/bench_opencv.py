#!/usr/bin/env python3
"""OpenCV's LSD alone on one core: the reference figure `corridor bench tvs --compare-opencv`
prints beside TVS's own, on the same images.

    pip install opencv-python-headless
    python3 tvs/scripts/bench_opencv.py DIR_OF_PNGS [--min-time 1.5] [--json]

Decode and grey conversion are outside the clock (TVS's figure excludes decode too; its own grey
conversion is inside its clock, so this favours OpenCV slightly). Prints img/s, or with --json one
object {"opencv_lsd_img_s": ..., "images": N, "width": W, "height": H, "opencv": version}.
"""
import argparse
import glob
import json
import os
import sys
import time


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--min-time", type=float, default=1.5)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    try:
        import cv2
    except ImportError:
        print("error: OpenCV missing: pip install opencv-python-headless", file=sys.stderr)
        return 1
    cv2.setNumThreads(1)
    paths = sorted(glob.glob(os.path.join(a.dir, "*.png")))
    if not paths:
        print(f"error: no PNG images in {a.dir}", file=sys.stderr)
        return 1
    greys = []
    for p in paths:
        g = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
        if g is None:
            print(f"error: {p}: cannot be decoded", file=sys.stderr)
            return 1
        greys.append(g)
    lsd = cv2.createLineSegmentDetector()  # defaults: refine standard, scale 0.8
    for g in greys:  # warm-up
        lsd.detect(g)
    done, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < a.min_time:
        for g in greys:
            lsd.detect(g)
        done += len(greys)
    rate = done / (time.perf_counter() - t0)
    h, w = greys[0].shape
    if a.json:
        print(json.dumps({"opencv_lsd_img_s": rate, "images": len(greys), "width": w, "height": h,
                          "opencv": cv2.__version__}))
    else:
        print(f"OpenCV {cv2.__version__} LSD, 1 thread, {len(greys)} images {w}x{h}: {rate:.1f} img/s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
