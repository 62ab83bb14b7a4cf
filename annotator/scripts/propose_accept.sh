#!/usr/bin/env bash
# The assisted-annotation acceptance run in a real window: `corridor propose DIR`, then
# corridor-annotator on DIR under Xvfb (eframe glow on llvmpipe), then Enter N times through
# xdotool, each once the next image is on screen. Prints DIR/proposals.jsonl and the journal.
#
#   annotator/scripts/propose_accept.sh DIR [N] [SHOT.png]
#
# SHOT: a screenshot of the first image with its proposal, taken before the first Enter.
# CORRIDOR_BIN / ANNOTATOR_BIN: built binaries to use (the test passes its own); else built here.
# Needs: Xvfb, xdotool, ImageMagick (`apt-get install -y xvfb xdotool imagemagick`).
set -euo pipefail
dir=$(cd "$1" && pwd)
n=${2:-5}
shot=${3:-}
cd "$(dirname "$0")/../.."
for tool in Xvfb xdotool import; do
  command -v "$tool" >/dev/null || { echo "propose_accept.sh: $tool not installed" >&2; exit 1; }
done
if [ -z "${CORRIDOR_BIN:-}" ] || [ -z "${ANNOTATOR_BIN:-}" ]; then
  export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$HOME/.cache/corridor-target}
  cargo build --release -q -p corridor -p corridor-annotator
  CORRIDOR_BIN=${CORRIDOR_BIN:-$CARGO_TARGET_DIR/release/corridor}
  ANNOTATOR_BIN=${ANNOTATOR_BIN:-$CARGO_TARGET_DIR/release/corridor-annotator}
fi

work=$(mktemp -d)
cleanup() {
  [ -n "${app_pid:-}" ] && kill "$app_pid" 2>/dev/null || true
  [ -n "${xvfb_pid:-}" ] && kill "$xvfb_pid" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

"$CORRIDOR_BIN" propose "$dir"

Xvfb -displayfd 3 -screen 0 1280x820x24 -nolisten tcp 3>"$work/display" >/dev/null 2>&1 &
xvfb_pid=$!
for _ in $(seq 100); do [ -s "$work/display" ] && break; sleep 0.1; done
export DISPLAY=:$(head -1 "$work/display")

CORRIDOR_ANNOTATOR_PRINT_CANVAS=1 "$ANNOTATOR_BIN" "$dir" --annotator demo >"$work/app.log" 2>&1 &
app_pid=$!
wid=$(xdotool search --sync --onlyvisible --name corridor-annotator | head -1)
xdotool windowmove --sync "$wid" 0 0 windowsize --sync "$wid" 1280 820 windowfocus --sync "$wid"
journal="$dir/annotations.jsonl"
records() { if [ -f "$journal" ]; then grep -c '"annotator":"demo"' "$journal" || true; else echo 0; fi; }
shown() { grep -c '^canvas ' "$work/app.log" || true; }
# The app prints "canvas …" each time a new image is on screen: Enter k waits for image k.
for k in $(seq "$n"); do
  for _ in $(seq 300); do [ "$(shown)" -ge "$k" ] && break; sleep 0.1; done
  [ "$(shown)" -ge "$k" ] || { echo "image $k never appeared" >&2; cat "$work/app.log" >&2; exit 1; }
  sleep 0.4 # a glance at the proposal: the active time the record carries
  if [ "$k" = 1 ] && [ -n "$shot" ]; then
    xdotool mousemove --window "$wid" 300 500
    sleep 0.5
    import -window root "$shot"
  fi
  xdotool key Return
  for _ in $(seq 100); do [ "$(records)" -ge "$k" ] && break; sleep 0.1; done
  [ "$(records)" -ge "$k" ] || { echo "Enter $k saved nothing" >&2; cat "$work/app.log" >&2; exit 1; }
done
echo "== proposals"
cat "$dir/proposals.jsonl"
echo "== journal"
grep '"annotator":"demo"' "$journal"
