#!/bin/sh
# Rebuild models/synth/ from nothing but this repository: synth → build → train, fixed seeds.
#
#   sh models/synth/make.sh [WORK_DIR]        (default runs/models-synth; ~115 min on 2 cores)
#
# Set CORRIDOR to use another binary (default: target/release/corridor, built if missing).
set -eu
cd "$(dirname "$0")/../.."
WORK=${1:-runs/models-synth}
B=${CORRIDOR:-target/release/corridor}
[ -x "$B" ] || cargo build --release
mkdir -p "$WORK"
# 12000 realistic corridors at 160×120 (JPEG q90), a fifth of them with the VP out of view.
"$B" synth --out "$WORK/src" --count 12000 --seed 14 --size 160x120 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --overwrite
# Every training step: the heatmap CNN (steps 10–11: $MODEL), batch 16, mirrored copies (ω → −ω) and colour
# augmentation; each step adds its dataset, run folder, size, epochs, rate and seed.
train() {
  data=$1; out=$2; shift 2
  rm -rf "$WORK/$out"
  "$B" train "$WORK/$data" --out "$WORK/$out" --model "${MODEL:-heatmap}" --batch 16 --hflip --jitter 0.3 \
    --saturation 0.2 --hue 0.03 --gamma 0.2 --grayscale 0.05 --noise 0.01 --quiet "$@"
}
# Label + split + one noise per image; the unreliable frames get their exact ω, saturated at
# the reliable range (issue 14.4, synth/src/labels.rs).
"$B" build "$WORK/src" --out "$WORK/dataset" --seed 14 --synthetic-unreliable-labels --force
# The heatmap CNN at 128 px (the medium CNN's stages with a soft-argmax head that places the
# vanishing point; v5); mirrored copies (ω → −ω) and colour augmentation (no blur: the previous
# recipe, the small CNN with --blur 0.8 --noise 0.02, scored lower on held-out renders;
# models/synth/README.md).
train dataset run --input-size 128 --epochs 10 --seed 14
# Then a tenth of the learning rate for 4 epochs from those weights (a step schedule, as `train
# --init` allows): +0.035 val R² where 8 more epochs at the first rate gave less.
train dataset ft --init "$WORK/run" --input-size 128 --epochs 4 --lr 0.0005 --seed 15
# v7: the same weights fine-tuned at 160 px, the renders' own width (the heatmap CNN is fully
# convolutional, so `--init` takes another input size): a finer grid to place the VP on and
# 8×8 JPEG blocks a fifth smaller in the network's eye. Best epoch (lowest val loss) is kept.
train dataset ft160 --init "$WORK/ft" --input-size 160 --epochs 4 --lr 0.0005 --seed 16
# And a fifth of that rate for 2 epochs (val loss still falling at epoch 2).
train dataset ft160b --init "$WORK/ft160" --input-size 160 --epochs 2 --lr 0.0001 --seed 17
# v8: 12,000 fresh renders, a quarter of them wide halls (7–14 m wide, 3.5–8 m high: concourses
# and atriums, which v7 had never seen), the rest as step 1; then v7's weights 4 epochs at the
# rate of step 5 and 2 at that of step 6.
"$B" synth --out "$WORK/src8" --count 12000 --seed 34 --size 160x120 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --set wide_hall=0.25 --overwrite
"$B" build "$WORK/src8" --out "$WORK/dataset8" --seed 34 --synthetic-unreliable-labels --force
train dataset8 ft8a --init "$WORK/ft160b" --input-size 160 --epochs 4 --lr 0.0005 --seed 46
train dataset8 ft8b --init "$WORK/ft8a" --input-size 160 --epochs 2 --lr 0.0001 --seed 47
# v9: v8's weights plus a whole-image context score (`--model heatmap-context`: a 5×5 and a 3×3
# convolution on stage 5, the last one zero at the start, so step 10 starts from v8's answers),
# on 12,000 fresh renders of step 7's mix; 4 epochs at step 8's rate, then 2 at step 9's.
"$B" synth --out "$WORK/src10" --count 12000 --seed 84 --size 160x120 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --set wide_hall=0.25 --overwrite
"$B" build "$WORK/src10" --out "$WORK/dataset10" --seed 84 --synthetic-unreliable-labels --force
MODEL=heatmap-context train dataset10 v9a --init "$WORK/ft8b" --input-size 160 --epochs 4 --lr 0.0005 --seed 106
MODEL=heatmap-context train dataset10 v9b --init "$WORK/v9a" --input-size 160 --epochs 2 --lr 0.0001 --seed 107
# v10: 12,000 fresh renders of step 7's mix, and 3,000 from the wheelchair's own camera (the mount
# of `corridor drive`: 0.5 m up, level, 60° FOV, in corridors 1.8–3 m wide that end 2–23 m ahead;
# no render had shown it), merged into one source folder (the chair's files renamed d_*); then
# v9's weights through steps 10–11's schedule again (stop 37, models/synth/README.md).
"$B" synth --out "$WORK/src12" --count 12000 --seed 125 --size 160x120 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --set wide_hall=0.25 --overwrite
"$B" synth --out "$WORK/src12chair" --count 3000 --seed 127 --size 160x120 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --camera-height 0.5,0.5 --pitch 0,0 --roll 0,0 \
  --hfov 60,60 --corridor-width 1.8,3.0 --corridor-height 2.4,3.0 --set end_near=1 --set end_ahead_m=2,23 \
  --overwrite
WORK="$WORK" python3 - <<'PY'
import os, shutil
w = os.environ["WORK"]
a, b, out = f"{w}/src12", f"{w}/src12chair", f"{w}/src12m"
shutil.rmtree(out, ignore_errors=True)
os.makedirs(f"{out}/images")
for src, prefix in [(a, ""), (b, "d_")]:
    for f in sorted(os.listdir(f"{src}/images")):
        shutil.copyfile(f"{src}/images/{f}", f"{out}/images/{prefix}{f}")
shutil.copyfile(f"{a}/synth.json", f"{out}/synth.json")
for name, header in [("truth.csv", True), ("judgments.csv", True), ("annotations.jsonl", False)]:
    first = open(f"{a}/{name}").read().splitlines()
    second = open(f"{b}/{name}").read().splitlines()
    if header:
        assert first[0] == second[0], name
        second = second[1:]
    second = [line.replace("images/synth_", "images/d_synth_") for line in second]
    open(f"{out}/{name}", "w").write("\n".join(first + second) + "\n")
PY
"$B" build "$WORK/src12m" --out "$WORK/dataset12" --seed 125 --synthetic-unreliable-labels --force
MODEL=heatmap-context train dataset12 v10a --init "$WORK/v9b" --input-size 160 --epochs 4 --lr 0.0005 --seed 132
MODEL=heatmap-context train dataset12 v10b --init "$WORK/v10a" --input-size 160 --epochs 2 --lr 0.0001 --seed 133
# What `corridor predict` and `corridor train --init` read, plus the training record.
for f in config.json best.bpk best.json log.csv loss.png; do cp "$WORK/v10b/$f" models/synth/; done
# It answers the mean of its answers at 160, 192, 224 and 256 px (config.json's predict_input_size;
# the heatmap CNNs are size-free, multiples of 32): v8 on 1,840 held-out 640×480 renders R² 0.856
# at 192 alone → 0.866 at 160–224; v10 at 160–224 drove 240 of 280 runs, at 160–256 247 (README).
# And it equalizes each image's lightness first (predict_clahe: CLAHE, clip 2, 8 × 8 tiles; the
# network never saw it in training): v10 on 1,200 held-out 640×480 renders R² 0.827 → 0.847,
# at 0.4× exposure 0.789 → 0.822 (README).
python3 - <<'PY'
import json
p = "models/synth/config.json"
c = json.load(open(p))
# Where `corridor train` would write it (RunConfig's field order): just before "train".
c = {**{k: v for k, v in c.items() if k != "train"}, "predict_input_size": [160, 192, 224, 256],
     "predict_clahe": {"clip_limit": 2.0, "tiles": 8}, "train": c["train"]}
json.dump(c, open(p, "w"), indent=2)
open(p, "a").write("\n")
PY
