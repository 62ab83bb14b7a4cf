#!/usr/bin/env python3
"""AUC@10° of the corridor's vanishing point on `corridor synth` images (truth.csv), for
`corridor tvs --json` outputs and for lu-vp-detect (Lu et al. 2017) run on the same images.

    pip install lu-vp-detect opencv-python-headless
    corridor tvs DIR/images/*.png --json > uncal.jsonl
    corridor tvs DIR/images/*.png --json --intrinsics FX,FY,CX,CY > cal.jsonl   # or --journal
    python3 tvs/scripts/vp_auc.py DIR --tvs uncalibrated=uncal.jsonl --tvs calibrated=cal.jsonl --lu

Angular error: the angle between the rays K⁻¹(u, v, 1) of the found and the true VP (true K from
truth.csv), as lines (sign-free). AUC@10° = ∫₀¹⁰ share(error < t) dt / 10 = mean(max(0, 1 − e/10°)),
an unanswered image counting as a miss. Scored on the reliable images (VP inside the frame);
an image counts as answered when its status is ok or partial ("vp reported" also counts a NIL
record that still carries a VP, e.g. vp_outside_frame). lu-vp-detect always answers; its
corridor VP is the non-vertical one of its three nearest the optical axis (the rule TVS's
calibrated mode uses too).
"""
import argparse
import csv
import json
import math
import os
import sys
import time


def ray(u, v, k):
    fx, fy, cx, cy = k
    x, y = (u - cx) / fx, (v - cy) / fy
    n = math.sqrt(x * x + y * y + 1.0)
    return (x / n, y / n, 1.0 / n)


def ang_err(p, q, k):
    a, b = ray(p[0], p[1], k), ray(q[0], q[1], k)
    c = abs(sum(x * y for x, y in zip(a, b)))
    return math.degrees(math.acos(min(1.0, c)))


def auc(errs, n, limit=10.0):
    return sum(max(0.0, 1.0 - e / limit) for e in errs) / n if n else float("nan")


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else float("nan")


def lu_detector(k, length_thresh, seed):
    import cv2
    from lu_vp_detect import VPDetection

    det = VPDetection(length_thresh=length_thresh, principal_point=(k[2], k[3]), focal_length=k[0], seed=seed)

    def detect_lines(img):
        g = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        lines = cv2.createLineSegmentDetector(0).detect(g)[0]
        lines = lines.reshape(-1, 4)  # OpenCV ≥ 4.5 / 5 LSD output shape
        dx, dy = lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1]
        lines = lines[(dx * dx + dy * dy) >= length_thresh ** 2]
        det._VPDetection__lines = lines
        return lines

    det._VPDetection__detect_lines = detect_lines
    return det


def lu_corridor_vp(det, path):
    import numpy as np

    det.find_vps(path)
    d = np.asarray(det.vps, dtype=float)
    v2 = np.asarray(det.vps_2D, dtype=float)
    vert = int(np.argmax(np.abs(d[:, 1])))
    rest = [i for i in range(3) if i != vert]
    c = max(rest, key=lambda i: abs(d[i, 2]))
    return (float(v2[c, 0]), float(v2[c, 1]))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="a `corridor synth` output folder (truth.csv, images/)")
    ap.add_argument("--tvs", action="append", default=[], metavar="NAME=FILE.jsonl")
    ap.add_argument("--lu", action="store_true", help="also run lu-vp-detect (true intrinsics)")
    ap.add_argument("--images-from", help="score only images of this truth.csv's reliable rows (default: all reliable)")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    truth = {}
    with open(os.path.join(a.dir, "truth.csv"), newline="") as f:
        for r in csv.DictReader(f):
            if r["reliable"] != "true":
                continue
            truth[os.path.basename(r["image"])] = (
                (float(r["vp_u"]), float(r["vp_v"])),
                (float(r["fx"]), float(r["fy"]), float(r["cx"]), float(r["cy"])),
                int(r["width"]),
            )
    if not truth:
        print(f"error: {a.dir}/truth.csv: no reliable rows", file=sys.stderr)
        return 1
    n = len(truth)
    rows = []
    for spec in a.tvs:
        name, _, path = spec.partition("=")
        errs, errs_reported, status = [], [], {"ok": 0, "partial": 0, "nil": 0}
        with open(path) as f:
            for line_no, line in enumerate(f, 1):
                if not line.strip():
                    continue
                try:
                    rec = json.loads(line)
                except json.JSONDecodeError as e:
                    print(f"error: {path}:{line_no}: {e}", file=sys.stderr)
                    return 1
                key = os.path.basename(rec["image"])
                if key not in truth:
                    continue
                st = rec.get("status", "nil")
                status[st] = status.get(st, 0) + 1
                if rec.get("vp") is None:
                    continue
                e = ang_err(rec["vp"], truth[key][0], truth[key][1])
                errs_reported.append(e)
                if st in ("ok", "partial"):
                    errs.append(e)
        rows.append((name, auc(errs, n), auc(errs_reported, n), median(errs), status, None))
    if a.lu:
        errs, t, failed = [], 0.0, 0
        for key, (vp, k, w) in sorted(truth.items()):
            det = lu_detector(k, 30.0 * w / 640.0, 0)
            t0 = time.perf_counter()
            try:
                got = lu_corridor_vp(det, os.path.join(a.dir, "images", key))
            except ValueError:
                # Too few lines for its two-line hypotheses (it raises instead of answering): a miss.
                got = None
                failed += 1
            t += time.perf_counter() - t0
            if got is not None:
                errs.append(ang_err(got, vp, k))
        rows.append(("lu-vp-detect", auc(errs, n), auc(errs, n), median(errs),
                     {"ok": n - failed, "partial": 0, "nil": failed}, 1000 * t / n))
    if a.json:
        print(json.dumps([{"method": r[0], "auc10": r[1], "auc10_vp_reported": r[2], "median_err_deg": r[3],
                           "status": r[4], "ms_per_image": r[5]} for r in rows]))
    else:
        print(f"{n} reliable images of {a.dir}")
        print(f"{'method':<16} {'AUC@10':>7} {'(vp reported)':>13} {'median err':>10}  ok/partial/nil")
        for name, au, aur, med, st, ms in rows:
            extra = f"  {ms:.0f} ms/img" if ms else ""
            print(f"{name:<16} {au:7.3f} {aur:13.3f} {med:9.2f}°  {st['ok']}/{st['partial']}/{st['nil']}{extra}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
