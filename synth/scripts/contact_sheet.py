#!/usr/bin/env python3
"""Contact sheet of a `corridor synth` run: the first N images in a grid, each with its exact
VP (red circle), median line (red) and ω (yellow), as docs/synth-contact-sheet.png shows.

    corridor synth --out /tmp/sheet --count 16 --seed 3 --size 320x240 --look realistic
    python3 synth/scripts/contact_sheet.py /tmp/sheet docs/synth-contact-sheet.png

Needs Pillow (pip install pillow).
"""
import csv
import sys

from PIL import Image, ImageDraw


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    run, out = sys.argv[1], sys.argv[2]
    n = int(sys.argv[3]) if len(sys.argv) > 3 else 16
    cols = int(sys.argv[4]) if len(sys.argv) > 4 else 4
    with open(f"{run}/truth.csv", newline="") as f:
        rows = list(csv.DictReader(f))[:n]
    tiles = []
    for r in rows:
        im = Image.open(f"{run}/{r['image']}").convert("RGB")
        d = ImageDraw.Draw(im)
        if r["reliable"] == "true":
            u, v = float(r["vp_u"]), float(r["vp_v"])
            d.ellipse([u - 3, v - 3, u + 3, v + 3], outline=(255, 0, 0))
            d.line([u, v, float(r["median_u"]), float(r["median_v"])], fill=(255, 0, 0))
        d.text((3, 3), f"w={float(r['omega']):+.2f}", fill=(255, 255, 0))
        tiles.append(im)
    w, h = tiles[0].size
    sheet = Image.new("RGB", (cols * w, (len(tiles) + cols - 1) // cols * h))
    for i, im in enumerate(tiles):
        sheet.paste(im, (i % cols * w, i // cols * h))
    sheet.save(out)


if __name__ == "__main__":
    main()
