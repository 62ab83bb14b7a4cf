#!/usr/bin/env bash
# A real corridor-annotator window under Xvfb (eframe glow on llvmpipe), driven with xdotool:
# opens a drawn corridor image, clicks a VP and a median-line point, hovers near the VP (live
# line, loupe, side panel with x_v, θ_v, ω), then saves a screenshot.
#
#   annotator/scripts/screenshot.sh [OUT.png]      (default docs/annotator.png)
#
# Needs: Xvfb, xdotool, ImageMagick (`apt-get install -y xvfb xdotool imagemagick`).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-docs/annotator.png}
for tool in Xvfb xdotool convert import; do
  command -v "$tool" >/dev/null || { echo "screenshot.sh: $tool not installed" >&2; exit 1; }
done
# ANNOTATOR_BIN: a built binary to use (the integration test passes its own); else build one.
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
  rm -rf "$work"
}
trap cleanup EXIT

# A corridor drawn in exact perspective: every floor, wall and ceiling edge, the doors and the
# median stripe converge on the VP (760, 330) of a 1280x960 frame.
mkdir -p "$work/images"
convert -size 1280x960 xc:'#8a8f96' \
  -fill '#5b4a3a' -draw "polygon 0,960 1280,960 864,456 608,456" \
  -fill '#c9c3b5' -draw "polygon 0,0 608,264 608,456 0,960" \
  -fill '#b9b3a5' -draw "polygon 1280,0 864,264 864,456 1280,960" \
  -fill '#e8e6e0' -draw "polygon 0,0 1280,0 864,264 608,264" \
  -fill '#3d4a5c' -draw "polygon 608,264 864,264 864,456 608,456" \
  -fill '#6b4f35' -draw "polygon 120,136 260,179 260,679 120,776" \
  -fill '#6b4f35' -draw "polygon 1160,153 1020,215 1020,595 1160,738" \
  -fill '#d8c9a0' -draw "polygon 700,960 820,960 772,456 748,456" \
  -quality 92 "$work/images/corridor_001.jpg"
cp "$work/images/corridor_001.jpg" "$work/images/corridor_002.jpg"

# Xvfb picks a free display number itself and writes it to fd 3 once it accepts clients.
Xvfb -displayfd 3 -screen 0 1280x820x24 -nolisten tcp 3>"$work/display" >/dev/null 2>&1 &
xvfb_pid=$!
for _ in $(seq 100); do [ -s "$work/display" ] && break; sleep 0.1; done
export DISPLAY=:$(head -1 "$work/display")

CORRIDOR_ANNOTATOR_PRINT_CANVAS=1 "$bin" "$work" --annotator demo >"$work/app.log" 2>&1 &
app_pid=$!
wid=$(xdotool search --sync --onlyvisible --name corridor-annotator | head -1)
xdotool windowmove --sync "$wid" 0 0 windowsize --sync "$wid" 1280 820 windowfocus --sync "$wid"
sleep 0.5
# The app prints its canvas rect and image size once the image is on screen:
# "canvas x0 y0 x1 y1 image W H".
for _ in $(seq 100); do grep -q '^canvas ' "$work/app.log" && break; sleep 0.1; done
read -r _ x0 y0 x1 y1 _ iw ih < <(grep '^canvas ' "$work/app.log" | tail -1)
# Image pixel → window position at zoom 1 (the fitted view).
at() {
  awk -v x0="$x0" -v y0="$y0" -v x1="$x1" -v y1="$y1" -v w="$iw" -v h="$ih" -v u="$1" -v v="$2" 'BEGIN {
    sx = (x1 - x0) / w; sy = (y1 - y0) / h; s = 0.9 * (sx < sy ? sx : sy);
    printf "%d %d", (x0 + x1) / 2 + (u - w / 2) * s, (y0 + y1) / 2 + (v - h / 2) * s }'
}
click() { xdotool mousemove --window "$wid" $(at "$1" "$2"); sleep 0.3; xdotool click 1; sleep 0.4; }
click 760 330
click 760 900
xdotool mousemove --window "$wid" $(at 612 452)
sleep 1.5
mkdir -p "$(dirname "$out")"
import -window root "$out"
echo "screenshot.sh: wrote $out; journal:"
cat "$work/annotations.jsonl"
