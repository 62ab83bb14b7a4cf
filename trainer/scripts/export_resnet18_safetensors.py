#!/usr/bin/env python3
"""Write torchvision's ImageNet ResNet-18 weights as a safetensors file for `corridor train --weights`.

Usage:  pip install torch torchvision safetensors
        python3 export_resnet18_safetensors.py resnet18_imagenet.safetensors

The file keeps torchvision's parameter names (conv1.weight, bn1.running_mean, layer1.0.conv1.weight,
..., fc.weight); corridor reads every tensor but fc (it replaces the last layer with 512 -> 1) and
the num_batches_tracked counters.
"""
import sys

import torch
import torchvision
from safetensors.torch import save_file


def main() -> None:
    out = sys.argv[1] if len(sys.argv) > 1 else "resnet18_imagenet.safetensors"
    model = torchvision.models.resnet18(weights=torchvision.models.ResNet18_Weights.IMAGENET1K_V1)
    state = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    save_file(state, out, metadata={"source": "torchvision resnet18 IMAGENET1K_V1"})
    print(f"wrote {len(state)} tensors to {out}")


if __name__ == "__main__":
    main()
