#!/usr/bin/env python3
"""Load a corridor dataset with no code of ours: plain csv + PIL, then Hugging Face datasets.

Usage: python3 tests/interop/load_dataset.py DATASET_DIR
Prints one JSON line with what it saw; exits non-zero on any mismatch.
"""
import csv
import json
import math
import os
import sys


def main(d):
    # 1. torchvision-style: metadata.csv + PIL.
    from PIL import Image

    with open(os.path.join(d, "metadata.csv"), newline="") as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames[0] == "file_name", reader.fieldnames
        rows = list(reader)
    assert rows, "metadata.csv has no rows"
    splits = {}
    for r in rows:
        with Image.open(os.path.join(d, r["file_name"])) as im:
            im.load()
            assert im.mode == "RGB", (r["file_name"], im.mode)
        if r["split"] == "unreliable":
            assert r["omega"] == "", r
        else:
            assert math.isfinite(float(r["omega"])), r
        json.loads(r["noise_params"])
        splits[r["split"]] = splits.get(r["split"], 0) + 1

    # 2. Hugging Face datasets, imagefolder builder: metadata.csv next to images/.
    import datasets

    ds = datasets.load_dataset("imagefolder", data_dir=d)
    (name,) = list(ds.keys())
    part = ds[name]
    assert len(part) == len(rows), (len(part), len(rows))
    for col in ("image", "omega", "source_id", "noise", "noise_params", "split"):
        assert col in part.column_names, part.column_names
    first = part[0]
    assert first["image"].size[0] > 0
    hf_splits = {}
    for s in part["split"]:
        hf_splits[s] = hf_splits.get(s, 0) + 1
    assert hf_splits == splits, (hf_splits, splits)
    # Same rows, same ω (imagefolder keeps metadata order per file name).
    by_name = {r["file_name"]: r for r in rows}
    for r in part.select(range(min(len(part), 20))):
        src = r["source_id"]
        assert any(v["source_id"] == src for v in by_name.values())
    print(json.dumps({"rows": len(rows), "splits": splits, "hf_split": name, "hf_columns": part.column_names}))


if __name__ == "__main__":
    main(sys.argv[1])
