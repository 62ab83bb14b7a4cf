#!/bin/sh
# The held-out-looks proxy (issue 14.5) and what the unreliable frames' exact ω buy (issue 14.4):
#   - train the bundled model's recipe (smaller: 2,000 renders, 8 epochs) on family a only;
#   - score it on fresh 640×480 renders of family a (seen looks) and family b (looks it never saw:
#     other floors, walls, ceilings, lights, clutter and palettes) — the gap is the proxy;
#   - the same training without --synthetic-unreliable-labels (unreliable frames left out, as for
#     human-annotated folders), scored the same way and driven, to see what those labels do.
#
#   sh synth/scripts/proxy.sh [WORK_DIR]      (default runs/proxy; ~30 min on 2 cores)
set -eu
cd "$(dirname "$0")/../.."
WORK=${1:-runs/proxy}
B=${CORRIDOR:-target/release/corridor}
[ -x "$B" ] || cargo build --release
mkdir -p "$WORK"
"$B" synth --out "$WORK/a" --count 2000 --seed 21 --size 160x120 --look realistic --family a \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --overwrite
for f in a b; do
  "$B" synth --out "$WORK/test_$f" --count 300 --seed 22 --size 640x480 --look realistic --family $f \
    --format jpg --jpeg-quality 90 --unreliable-share 0.2 --overwrite
done
AUG="--hflip --jitter 0.3 --saturation 0.2 --hue 0.03 --gamma 0.2 --grayscale 0.05 --noise 0.01"
for arm in with without; do
  if [ $arm = with ]; then FLAG=--synthetic-unreliable-labels; else FLAG=; fi
  "$B" build "$WORK/a" --out "$WORK/ds_$arm" --seed 21 $FLAG --force
  rm -rf "$WORK/run_$arm"
  # shellcheck disable=SC2086
  "$B" train "$WORK/ds_$arm" --out "$WORK/run_$arm" --model medium --input-size 128 --epochs 8 --batch 16 \
    $AUG --seed 21 --quiet
  for f in a b; do
    python3 synth/scripts/score.py "$WORK/run_$arm" "$WORK/test_$f" --corridor "$B" --json > "$WORK/score_${arm}_$f.json"
  done
  "$B" drive --controller "model:$WORK/run_$arm" --runs 20 --seed 31 --out "$WORK/drive_$arm"
done
for j in "$WORK"/score_*.json; do echo "$j"; cat "$j"; echo; done
