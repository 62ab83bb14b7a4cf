#!/usr/bin/env python3
"""PyTorch's side of `corridor bench infer|train --compare-torch` (issue 18).

The same figures as corridor_trainer::bench, measured the same way: ResNet-18 (torchvision, fc
replaced by 512 -> 1) at 224x224, random weights and random inputs, images per second after one
warm-up pass, on N intra-op threads.

  infer_b1, infer_b8: eval mode, torch.inference_mode(), 12 passes at batch 1, 3 at batch 8
  train_b8:           train mode, MSE loss, backward, SGD(lr 0.005, momentum 0.9, wd 0.005) step,
                      12 steps at batch 8

Usage:  pip install torch torchvision --index-url https://download.pytorch.org/whl/cpu
        python3 bench_torch.py infer --threads 2 --json
        python3 bench_torch.py train --threads 2
Prints one JSON object {"infer_b1": ..., "infer_b8": ...} (or {"train_b8": ...}) with --json,
else a table. `corridor bench STAGE --compare-torch` runs this script itself (from its own copy,
so any working directory works) and prints both columns side by side.
"""
import argparse
import json
import time

import torch
import torchvision


def model(train: bool) -> torch.nn.Module:
    torch.manual_seed(0)
    m = torchvision.models.resnet18(weights=None)
    m.fc = torch.nn.Linear(512, 1)
    return m.train() if train else m.eval()


def infer(batch: int, iters: int, size: int) -> float:
    m = model(False)
    x = torch.randn(batch, 3, size, size)
    with torch.inference_mode():
        m(x)  # warm-up
        t0 = time.perf_counter()
        for _ in range(iters):
            m(x)
        return iters * batch / (time.perf_counter() - t0)


def train(batch: int, steps: int, size: int) -> float:
    m = model(True)
    opt = torch.optim.SGD(m.parameters(), lr=0.005, momentum=0.9, weight_decay=0.005)

    def step() -> None:
        x = torch.randn(batch, 3, size, size)
        y = torch.randn(batch, 1)
        loss = torch.nn.functional.mse_loss(m(x), y)
        loss.item()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()

    step()  # warm-up
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return steps * batch / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("stage", choices=["infer", "train"])
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--size", type=int, default=224)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    torch.set_num_interop_threads(1)
    if a.stage == "infer":
        figures = {"infer_b1": infer(1, 12, a.size), "infer_b8": infer(8, 3, a.size)}
    else:
        figures = {"train_b8": train(8, 12, a.size)}
    if a.json:
        print(json.dumps({**figures, "torch_version": torch.__version__}))
    else:
        print(f"{'figure':<24} {'img/s':>12}   ({a.threads} threads, torch {torch.__version__})")
        for k, v in figures.items():
            print(f"{k:<24} {v:>12.1f}")


if __name__ == "__main__":
    main()
