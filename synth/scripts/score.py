#!/usr/bin/env python3
"""Score a trained run on a `corridor synth` folder the way held-out photos are scored: each
image through `corridor predict RUN IMAGES --json`, against the exact ω of truth.csv.

    python3 synth/scripts/score.py RUN SYNTH_DIR [--corridor target/release/corridor] [--json]

Prints, over all the folder's images, its reliable ones (VP in the frame) and its unreliable ones:
  r2            R² of the predicted ω against truth.csv's ω (control law at the true VP)
  sign_acc      share of images with |yaw| > 5° whose predicted turn direction is right
  mirror_r2     R² of the prediction on the horizontally flipped image against −ω
  mirror_gap    mean |ω(image) + ω(flipped image)|: 0 for a perfectly mirror-symmetric model
Needs Pillow for the flipped copies (pip install pillow).
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

from PIL import Image, ImageOps


def r2(pred, truth):
    mean = sum(truth) / len(truth)
    ss_tot = sum((t - mean) ** 2 for t in truth)
    ss_res = sum((p - t) ** 2 for p, t in zip(pred, truth))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def predict(corridor, run, paths):
    out = {}
    for i in range(0, len(paths), 400):
        chunk = paths[i : i + 400]
        res = subprocess.run([corridor, "predict", run, *chunk, "--json"], check=True, capture_output=True, text=True)
        for r in json.loads(res.stdout):
            out[r["image"]] = r["omega"]
    return [out[p] for p in paths]


def scores(rows, pred, flip):
    omega = [float(r["omega"]) for r in rows]
    turning = [i for i, r in enumerate(rows) if abs(math.degrees(float(r["yaw_rad"]))) > 5.0]
    avg = [(a - b) / 2 for a, b in zip(pred, flip)]
    right = sum(1 for i in turning if (pred[i] > 0) == (omega[i] > 0))
    return {
        "n": len(rows),
        "r2": r2(pred, omega),
        "sign_acc": right / len(turning) if turning else float("nan"),
        "sign_n": len(turning),
        "mirror_r2": r2(flip, [-w for w in omega]),
        "mirror_gap": sum(abs(a + b) for a, b in zip(pred, flip)) / len(rows),
        # What the image and its mirror agree on, (ω(x) − ω(flip x)) / 2: mirror-symmetric by
        # construction (what `corridor predict` answers for a run trained with --hflip).
        "mirror_avg_r2": r2(avg, omega),
        "mirror_avg_sign_acc": sum(1 for i in turning if (avg[i] > 0) == (omega[i] > 0)) / len(turning)
        if turning
        else float("nan"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run")
    ap.add_argument("synth_dir")
    ap.add_argument("--corridor", default="target/release/corridor")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    with open(os.path.join(a.synth_dir, "truth.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    paths = [os.path.join(a.synth_dir, r["image"]) for r in rows]
    pred = predict(a.corridor, a.run, paths)
    with tempfile.TemporaryDirectory() as tmp:
        flipped = []
        for i, p in enumerate(paths):
            q = os.path.join(tmp, f"{i:06d}.png")
            ImageOps.mirror(Image.open(p).convert("RGB")).save(q)
            flipped.append(q)
        flip = predict(a.corridor, a.run, flipped)
    rel = [i for i, r in enumerate(rows) if r["reliable"] == "true"]
    result = {"all": scores(rows, pred, flip)}
    if rel and len(rel) < len(rows):
        result["reliable"] = scores([rows[i] for i in rel], [pred[i] for i in rel], [flip[i] for i in rel])
        unrel = [i for i in range(len(rows)) if rows[i]["reliable"] != "true"]
        # The VP out of view: the turn direction is what matters (their raw ω can be huge).
        result["unreliable"] = scores([rows[i] for i in unrel], [pred[i] for i in unrel], [flip[i] for i in unrel])
    if a.json:
        print(json.dumps(result))
    else:
        for k, s in result.items():
            print(
                f"{k:<9} n={s['n']:<5} R² {s['r2']:.3f}  turn direction right {100 * s['sign_acc']:.1f} % "
                f"of {s['sign_n']} with |yaw| > 5°  mirrored: R² {s['mirror_r2']:.3f} vs −ω, "
                f"mean |ω + ω_flip| {s['mirror_gap']:.3f}"
            )


if __name__ == "__main__":
    sys.exit(main())
