#!/usr/bin/env bash
# Screenshot of the Rerun viewer on a run's recording, on a machine with no display or GPU:
# a virtual X screen (Xvfb) and Mesa's software Vulkan (lavapipe), with the viewer's own
# --screenshot-to (an X screen grab sees only black: the Vulkan swapchain bypasses X).
#
#   apt-get install -y xvfb xdotool mesa-vulkan-drivers imagemagick
#   bash docs/make_viewer_screenshot.sh            # writes docs/img/viewer.png
set -euo pipefail
cd "$(dirname "$0")/.."
rerun analytics disable >/dev/null 2>&1 || true  # the viewer would otherwise try to send usage data
out=$(mktemp -d)
bt-seek run trees/heat.yaml --seed 2 --out "$out/rec" -q
Xvfb :97 -screen 0 1600x900x24 >/dev/null 2>&1 &
xvfb=$!
sleep 1
# keep the pointer in the top-left corner, on the menu bar, while the viewer starts: where Xvfb puts it
# (the screen's middle, over the map) the viewer would draw its hover tooltip into the picture
(while true; do DISPLAY=:97 xdotool mousemove 1 1 2>/dev/null; sleep 0.05; done) &
mover=$!
trap 'kill $mover $xvfb' EXIT
DISPLAY=:97 WGPU_BACKEND=vulkan XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp} \
    rerun "$out/rec/recording.rrd" --window-size 1600x900 --screenshot-to "$out/viewer.png"
convert "$out/viewer.png" -resize 50% docs/img/viewer.png
echo "wrote docs/img/viewer.png"
