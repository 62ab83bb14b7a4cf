#!/usr/bin/env bash
# Switch time with 12 MP JPEGs in a real window (Xvfb, eframe glow on llvmpipe, CPU rendering):
# six 4000x3000 JPEGs, → pressed every 1.5 s (a quick annotator), then five times in a row as
# fast as xdotool types. The app (CORRIDOR_ANNOTATOR_TRACE=1) reports each switch (key press
# to the frame that draws the new image), each background decode, and every frame slower than
# 20 ms of CPU time (texture upload included).
#
#   annotator/scripts/switch_time.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
for tool in Xvfb xdotool convert; do
  command -v "$tool" >/dev/null || { echo "switch_time.sh: $tool not installed" >&2; exit 1; }
done
bin=${ANNOTATOR_BIN:-}
if [ -z "$bin" ]; then
  export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/corridor-target}
  cargo build --release -q -p corridor-annotator
  bin=$CARGO_TARGET_DIR/release/corridor-annotator
fi
work=$(mktemp -d)
cleanup() {
  [ -n "${app_pid:-}" ] && kill "$app_pid" 2>/dev/null || true
  [ -n "${xvfb_pid:-}" ] && kill "$xvfb_pid" 2>/dev/null || true
  [ -n "${KEEP_LOG:-}" ] && cp "$work/app.log" "$KEEP_LOG"; rm -rf "$work"
}
trap cleanup EXIT
convert -size 4000x3000 gradient:'#405060'-'#d0c0a0' -attenuate 0.6 +noise Gaussian -quality 90 "$work/img_0.jpg"
for k in 1 2 3 4 5 6 7; do cp "$work/img_0.jpg" "$work/img_$k.jpg"; done
echo "images: 8 x 4000x3000 JPEG, $(du -h "$work/img_0.jpg" | cut -f1) each"

Xvfb -displayfd 3 -screen 0 1280x820x24 -nolisten tcp 3>"$work/display" >/dev/null 2>&1 &
xvfb_pid=$!
for _ in $(seq 100); do [ -s "$work/display" ] && break; sleep 0.1; done
export DISPLAY=:$(head -1 "$work/display")
CORRIDOR_ANNOTATOR_TRACE=1 CORRIDOR_ANNOTATOR_PRINT_CANVAS=1 "$bin" "$work" --annotator bench >"$work/app.log" 2>&1 &
app_pid=$!
wid=$(xdotool search --sync --onlyvisible --name corridor-annotator | head -1)
xdotool windowfocus --sync "$wid"
for _ in $(seq 300); do grep -q '^canvas ' "$work/app.log" && break; sleep 0.1; done
sleep 3   # let the prefetch of the next images finish
for _ in 1 2 3; do xdotool key Right; sleep 1.5; done
echo "--- paced (1.5 s):"; grep '^switch_ms' "$work/app.log" | tail -3
n_before=$(grep -c '^switch_ms' "$work/app.log")
for _ in 1 2 3 4; do xdotool key Right; done
sleep 5
echo "--- rapid (4 presses at once; only the frames that showed an image count):"
grep '^switch_ms' "$work/app.log" | tail -n +"$((n_before + 1))"
echo "--- decodes (worker threads):"; grep '^decode_ms' "$work/app.log" | awk '{s+=$2; n++} END {printf "mean %.0f ms over %d\n", s/n, n}'
echo "--- frames over 20 ms of CPU time:"; grep '^slow_frame_ms' "$work/app.log" | awk '{print $2}' | sort -n | tail -5 | tr '\n' ' '; echo
