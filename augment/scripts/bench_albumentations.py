#!/usr/bin/env python3
"""The alternative a user would pick for `corridor bench augment`: albumentations (OpenCV
underneath) on the same kind of input — one 640×480 RGB8 image in memory, one thread, each
figure the best of several short batches (img/s). Run it right after `corridor bench augment
--threads 1` for a same-run comparison:

    pip install albumentations
    python3 augment/scripts/bench_albumentations.py [--json]
"""
import json
import sys
import time

import cv2
import numpy as np
import albumentations as A

cv2.setNumThreads(1)
rng = np.random.default_rng(0)
# A corridor-like image: smooth gradients plus texture, so JPEG has real work to do.
y, x = np.mgrid[0:480, 0:640]
base = np.stack([(x * 0.3) % 255, (y * 0.5) % 255, ((x + y) * 0.2) % 255], axis=-1)
img = np.clip(base + rng.normal(0, 12, base.shape), 0, 255).astype(np.uint8)

ops = {
    "gaussian_sigma1": A.GaussianBlur(blur_limit=0, sigma_limit=(1.0, 1.0), p=1.0),
    "gaussian_sigma3": A.GaussianBlur(blur_limit=0, sigma_limit=(3.0, 3.0), p=1.0),
    "motion_len15": A.MotionBlur(blur_limit=(15, 15), p=1.0),
    "jpeg_q25": A.ImageCompression(quality_range=(25, 25), p=1.0),
}
figures = {}
for name, op in ops.items():
    op(image=img)  # warm-up
    best = 0.0
    for _ in range(15):
        n, t = 20, time.perf_counter()
        for _ in range(n):
            op(image=img)
        best = max(best, n / (time.perf_counter() - t))
    figures[name] = best
if "--json" in sys.argv:
    print(json.dumps(figures))
else:
    for k, v in figures.items():
        print(f"{k:<18} {v:8.1f} img/s (albumentations {A.__version__}, OpenCV {cv2.__version__}, 1 thread)")
