#!/bin/sh
# Score models/synth/ the ways its README reports (after make.sh, which leaves WORK/dataset):
#   1. corridor eval on the synthetic test sets of its own build (clean and each noise, TVS beside it);
#   2. held-out renders at the real photos' 640×480 (a seed make.sh never drew), through
#      `corridor predict` as the held-out photos are scored (synth/scripts/score.py: R², turn
#      direction where |yaw| > 5°, mirrored images against −ω);
#   3. corridor drive with the model in the loop, the issue's 20 runs at seed 31.
#
#   sh models/synth/score.sh [WORK_DIR]        (default runs/models-synth; ~15 min on 2 cores)
set -eu
cd "$(dirname "$0")/../.."
WORK=${1:-runs/models-synth}
B=${CORRIDOR:-target/release/corridor}
[ -x "$B" ] || cargo build --release
"$B" eval models/synth "$WORK/dataset" --out "$WORK/eval" --quiet
"$B" synth --out "$WORK/heldout" --count 300 --seed 1014 --size 640x480 --look realistic \
  --format jpg --jpeg-quality 90 --unreliable-share 0.2 --overwrite
python3 synth/scripts/score.py models/synth "$WORK/heldout" --corridor "$B" --json > "$WORK/heldout.json"
"$B" drive --controller model:models/synth --runs 20 --seed 31 --out "$WORK/drive"
echo "scores: $WORK/eval/metrics.json $WORK/heldout.json $WORK/drive/summary.json"
