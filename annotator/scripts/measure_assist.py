#!/usr/bin/env python3
"""Keys + clicks and seconds per image, with and without proposals, in a real window.

    annotator/scripts/measure_assist.py [--count 20] [--seed 1] [--size 640x480] [--shots DIR]

Renders `corridor synth --count N --seed S --size WxH` corridors, hides their exact
annotations (the truth), and lets a scripted annotator work through the folder twice in a real
corridor-annotator window under Xvfb, driven with xdotool:

  manual    no proposals: click the VP and a median-line point (2 clicks), N for the next image;
            U for an unreliable image.
  assisted  after `corridor propose DIR`: a proposal that agrees with the truth (VP within 4 px,
            median line within 1 deg) is accepted with Enter; one within 20 px / 5 deg is
            fixed by dragging its handles onto the truth (1 drag each) and N; any other is
            replaced by 2 clicks and N. An unreliable image: Enter if the proposal says
            unreliable, else U.

The scripted annotator takes human-like time: LOOK s to look at each image, CHECK s more to
judge a proposal, AIM s to aim each click or drag, KEY s per key. Seconds per image are the
records' `elapsed_ms` (the app's own active-time clock), so they include the app's latency as
well as those pauses. Prints a Markdown table; with --shots, saves screenshots of a proposal on
screen and of the review grid sorted by disagreement with the proposals.

Needs Xvfb, xdotool, ImageMagick; CORRIDOR_BIN / ANNOTATOR_BIN (else built with cargo).
"""

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

LOOK, CHECK, AIM, KEY = 1.0, 0.8, 1.2, 0.3


def sh(*args, **kw):
    return subprocess.run(args, check=True, **kw)


def binaries():
    c, a = os.environ.get("CORRIDOR_BIN"), os.environ.get("ANNOTATOR_BIN")
    if c and a:
        return c, a
    target = os.environ.get("CARGO_TARGET_DIR", os.path.expanduser("~/.cache/corridor-target"))
    sh("cargo", "build", "--release", "-q", "-p", "corridor", "-p", "corridor-annotator",
       env=dict(os.environ, CARGO_TARGET_DIR=target))
    return f"{target}/release/corridor", f"{target}/release/corridor-annotator"


def read_jsonl(path):
    if not os.path.exists(path):
        return []
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def angle(vp, med):
    return math.atan2(med[0] - vp[0], med[1] - vp[1])


class Window:
    """The annotator in an Xvfb window; `canvas(k)` waits for the k-th image on screen."""

    def __init__(self, annotator_bin, folder, name, display):
        self.log = open(os.path.join(tempfile.gettempdir(), f"annotator-{name}-{os.getpid()}.log"), "w+")
        env = dict(os.environ, DISPLAY=display, CORRIDOR_ANNOTATOR_PRINT_CANVAS="1")
        self.proc = subprocess.Popen([annotator_bin, folder, "--annotator", name], env=env,
                                     stdout=self.log, stderr=subprocess.STDOUT)
        self.env = env
        out = subprocess.run(["xdotool", "search", "--sync", "--onlyvisible", "--name", "corridor-annotator"],
                             env=env, capture_output=True, text=True, check=True)
        self.wid = out.stdout.split()[0]
        self.x("windowmove", "--sync", self.wid, "0", "0", "windowsize", "--sync", self.wid, "1280", "820",
               "windowfocus", "--sync", self.wid)

    def x(self, *args):
        subprocess.run(["xdotool", *args], env=self.env, check=True)

    def canvas(self, k, timeout=30):
        t0 = time.time()
        while time.time() - t0 < timeout:
            self.log.seek(0)
            lines = [l.split() for l in self.log.read().splitlines() if l.startswith("canvas ")]
            if len(lines) >= k:
                _, x0, y0, x1, y1, _, w, h = lines[k - 1]
                return [float(x0), float(y0), float(x1), float(y1)], (int(w), int(h))
            time.sleep(0.05)
        raise SystemExit(f"image {k} never appeared")

    @staticmethod
    def at(rect, size, p):
        x0, y0, x1, y1 = rect
        s = 0.9 * min((x1 - x0) / size[0], (y1 - y0) / size[1])
        return (round((x0 + x1) / 2 + (p[0] - size[0] / 2) * s), round((y0 + y1) / 2 + (p[1] - size[1] / 2) * s))

    def click(self, rect, size, p):
        x, y = self.at(rect, size, p)
        self.x("mousemove", "--window", self.wid, str(x), str(y))
        time.sleep(AIM)
        self.x("click", "1")
        time.sleep(0.1)

    def drag(self, rect, size, a, b):
        (ax, ay), (bx, by) = self.at(rect, size, a), self.at(rect, size, b)
        self.x("mousemove", "--window", self.wid, str(ax), str(ay))
        time.sleep(AIM / 2)
        self.x("mousedown", "1")
        for t in (0.25, 0.5, 0.75, 1.0):
            self.x("mousemove", "--window", self.wid, str(round(ax + (bx - ax) * t)), str(round(ay + (by - ay) * t)))
            time.sleep(0.05)
        time.sleep(AIM / 2)
        self.x("mouseup", "1")
        time.sleep(0.1)

    def key(self, k):
        time.sleep(KEY)
        self.x("key", k)

    def close(self):
        self.proc.kill()
        self.proc.wait()


def run(mode, corridor_bin, annotator_bin, images_src, truth, display, shots):
    folder = tempfile.mkdtemp(prefix=f"assist-{mode}-")
    shutil.copytree(images_src, os.path.join(folder, "images"))
    proposals = {}
    if mode == "assisted":
        sh(corridor_bin, "propose", folder, stderr=subprocess.DEVNULL)
        proposals = {r["image"]: r for r in read_jsonl(os.path.join(folder, "proposals.jsonl"))}
    journal = os.path.join(folder, "annotations.jsonl")
    w = Window(annotator_bin, folder, mode, display)
    keys = clicks = 0
    paths = {"accepted": 0, "edited": 0, "replaced": 0, "own": 0}
    order = sorted(truth)
    for k, image in enumerate(order, start=1):
        rect, size = w.canvas(k)
        t = truth[image]
        p = proposals.get(image)
        time.sleep(LOOK)
        if p is not None:
            time.sleep(CHECK)
        if k == 1 and shots and p is not None:
            w.x("mousemove", "--window", w.wid, "300", "560")
            time.sleep(0.4)
            sh("import", "-window", "root", os.path.join(shots, "annotator-proposal.png"), env=w.env)
        before = len(read_jsonl(journal))
        if t["status"] == "unreliable":
            if p is not None and p["status"] == "unreliable":
                w.key("Return")
                paths["accepted"] += 1
            else:
                w.key("u")
                paths["own" if p is None else "replaced"] += 1
            keys += 1
        else:
            vp_t, med_t = t["vp"], t["median"]
            good = close = False
            if p is not None and p["status"] == "annotated":
                e_vp = math.dist(p["vp"], vp_t)
                e_th = abs(math.degrees(angle(p["vp"], p["median"]) - angle(vp_t, med_t)))
                good = e_vp <= 4 and e_th <= 1
                close = e_vp <= 20 and e_th <= 5
            if good:
                w.key("Return")
                keys += 1
                paths["accepted"] += 1
            elif close:
                # Drag the proposal's VP onto the truth, then its median handle onto the true
                # line at the same row.
                moved = 0
                if math.dist(p["vp"], vp_t) > 1.5:
                    w.drag(rect, size, p["vp"], vp_t)
                    moved += 1
                v = p["median"][1]
                u = vp_t[0] + (med_t[0] - vp_t[0]) * (v - vp_t[1]) / (med_t[1] - vp_t[1])
                if abs(u - p["median"][0]) > 1.5 or moved == 0:
                    w.drag(rect, size, p["median"], [u, v])
                    moved += 1
                clicks += moved
                w.key("n")
                keys += 1
                paths["edited"] += 1
            else:
                w.click(rect, size, vp_t)
                w.click(rect, size, med_t)
                clicks += 2
                w.key("n")
                keys += 1
                paths["own" if p is None else "replaced"] += 1
        t0 = time.time()
        while len(read_jsonl(journal)) <= before and time.time() - t0 < 10:
            time.sleep(0.05)
    # Let the last record land.
    time.sleep(0.5)
    if shots and mode == "assisted":
        w.key("g")
        w.key("o")
        w.key("o")
        time.sleep(4)  # thumbnails decode in the background
        sh("import", "-window", "root", os.path.join(shots, "review-grid.png"), env=w.env)
    w.close()
    recs = read_jsonl(journal)
    last = {}
    for r in recs:
        last[r["image"]] = r
    secs = [r["elapsed_ms"] / 1000 for r in last.values() if r["status"] in ("annotated", "unreliable")]
    stats = json.loads(subprocess.run([corridor_bin, "stats", folder, "--json"], capture_output=True, text=True).stdout)
    return {
        "mode": mode,
        "images": len(order),
        "decided": len(secs),
        "keys": keys,
        "clicks": clicks,
        "actions_per_image": (keys + clicks) / len(order),
        "median_s": statistics.median(secs),
        "mean_s": statistics.mean(secs),
        "paths": paths,
        "stats": stats,
        "folder": folder,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--size", default="640x480")
    ap.add_argument("--shots", help="folder for annotator-proposal.png and review-grid.png")
    a = ap.parse_args()
    corridor_bin, annotator_bin = binaries()
    tmp = tempfile.mkdtemp(prefix="assist-")
    src = os.path.join(tmp, "src")
    sh(corridor_bin, "synth", "--out", src, "--count", str(a.count), "--seed", str(a.seed), "--size", a.size,
       stderr=subprocess.DEVNULL)
    truth = {r["image"]: r for r in read_jsonl(os.path.join(src, "annotations.jsonl"))}
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "1280x820x24", "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL)
    display = ":" + xvfb.stdout.readline().decode().strip()
    try:
        if a.shots:
            os.makedirs(a.shots, exist_ok=True)
        results = [run(m, corridor_bin, annotator_bin, os.path.join(src, "images"), truth, display, a.shots)
                   for m in ("manual", "assisted")]
    finally:
        xvfb.kill()
    print(f"{a.count} synthetic corridors ({a.size}, seed {a.seed}); pauses: look {LOOK} s, "
          f"check a proposal {CHECK} s, aim a click {AIM} s, key {KEY} s\n")
    print("| run | keys + clicks per image | median s / image | mean s / image | accepted / edited / replaced |")
    print("|---|---|---|---|---|")
    for r in results:
        p = r["paths"]
        print(f"| {r['mode']} | {r['actions_per_image']:.2f} ({r['keys']} keys, {r['clicks']} clicks) | "
              f"{r['median_s']:.1f} | {r['mean_s']:.1f} | {p['accepted']} / {p['edited']} / {p['replaced']} |")
    print()
    json.dump(results, sys.stdout, indent=1, default=str)
    print()


if __name__ == "__main__":
    main()
