#!/usr/bin/env bash
# Takes a screenshot of lcm-spy decoding the deformservo channels, headless: Xvfb, lcm-spy
# (tools/lcm-spy.sh), tools/publish-samples.py publishing on every channel, a double click on
# the ROBOT_STATE row to open its decoded view, then `import` of the screen.
#   tools/lcm-spy-screenshot.sh [out.png]        (default: build/lcm-spy.png)
# Runs on its own udpm port (7697) so that a running system is not disturbed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${DEFORMSERVO_BUILD:-$root/build}
out=${1:-$build/lcm-spy.png}
url="udpm://239.255.76.67:7697?ttl=0"
python=${DEFORMSERVO_PYTHON:-/opt/deformservo/venv/bin/python3}
for tool in Xvfb import xdotool java; do
  command -v $tool >/dev/null || { echo "lcm-spy-screenshot: $tool missing (run tools/install-deps.sh)" >&2; exit 1; }
done
[[ -d $build/lcmtypes/python/deformservo ]] || cmake --build "$build" --target deformservo_lcmtypes_py >/dev/null

display=:$((90 + RANDOM % 100))
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT

Xvfb "$display" -screen 0 1600x900x24 -nolisten tcp >/dev/null 2>&1 &
pids+=($!)
export DISPLAY=$display
for _ in $(seq 50); do xdotool getmouselocation >/dev/null 2>&1 && break; sleep 0.1; done

PYTHONPATH=$build/lcmtypes/python "$python" "$root/tools/publish-samples.py" --lcm-url "$url" \
  --seconds 60 --hz 20 &
pids+=($!)
DEFORMSERVO_BUILD=$build "$root/tools/lcm-spy.sh" --lcm-url="$url" >/dev/null 2>&1 &
pids+=($!)

# Wait for the main window, let the channels fill in, then open ROBOT_STATE's decoded view.
win=""
for _ in $(seq 100); do
  win=$(xdotool search --name "LCM Spy" 2>/dev/null | head -1 || true)
  [[ -n $win ]] && break
  sleep 0.2
done
[[ -n $win ]] || { echo "lcm-spy-screenshot: lcm-spy did not open a window" >&2; exit 1; }
xdotool windowmove "$win" 0 0
sleep 4
# Rows are sorted by channel name: CAMERA_IMAGE, COMMAND, DEFORMATION, FEATURE_POINTS,
# JACOBIAN, MARKERS_TRUTH, ROBOT_STATE (row 7: the first row is at y = 27, 16 px apart).
xdotool mousemove --window "$win" 120 $((27 + 6 * 16)) click --repeat 2 --delay 80 1
# The decoded view opens on top of the list: put it beside it.
for _ in $(seq 30); do
  view=$(xdotool search --name "ROBOT_STATE" 2>/dev/null | head -1 || true)
  [[ -n $view ]] && break
  sleep 0.2
done
[[ -n ${view:-} ]] && xdotool windowmove "$view" 805 0
sleep 3
import -window root -crop 1330x600+0+0 +repage "$out"
echo "lcm-spy-screenshot: wrote $out"
