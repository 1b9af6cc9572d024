#!/usr/bin/env bash
# Records the demo with the `rerun` feature, checks the recording with rerun's own tool, and
# takes docs/dialogue.md's screenshot of it in rerun's web viewer (docs/demo/rerun.png).
# Needs: rerun-cli 0.36.3 (pip install rerun-sdk==0.36.3, in a venv given as RERUN_VENV),
# and for the screenshot Xvfb, ImageMagick and Chromium (apt: xvfb imagemagick chromium).
# Usage: RERUN_VENV=/tmp/rrvenv tools/make_rerun_demo.sh [OUT_DIR]
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-/tmp/igrasp_rerun_demo}
venv=${RERUN_VENV:?set RERUN_VENV to a venv with rerun-sdk==0.36.3}
rerun="$venv/bin/rerun"
version=$("$rerun" --version)
[[ $version == "rerun-cli 0.36.3 "* ]] || { echo "need rerun-cli 0.36.3 in $venv, found: $version" >&2; exit 2; }
cargo build --quiet --release --workspace
cargo build --quiet --release -p igrasp --features rerun
rm -rf "$out"
# Let the build's writes reach the disk first: writeback stalls on a small VM can starve the fake
# arm past the demo's 10 ms arm-lost limit.
sync
target/release/igrasp run --profile demo --duration 90 --pictures "$out"
cat "$out/verdict.txt"
"$rerun" rrd verify "$out/recording.rrd"

# The screenshot: rerun's web viewer in Chromium (SwiftShader for WebGL) on a virtual display.
# A viewer left on its ports would show an older recording.
if ss -ltn | grep -qE ':(9090|9876) '; then
  echo "ports 9090 or 9876 are taken (a rerun viewer still running?)" >&2
  exit 2
fi
display=:97
Xvfb "$display" -screen 0 1600x1000x24 &
xvfb=$!
"$rerun" --web-viewer --serve-web "$out/recording.rrd" &
viewer=$!
profile=$(mktemp -d)
browser=""
# The pip wrapper starts the viewer as its child: stop both.
trap 'pkill -P "$viewer" || true; kill $xvfb $viewer $browser 2>/dev/null || true; rm -rf "$profile"' EXIT
sleep 5
DISPLAY=$display chromium --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader \
  --ignore-gpu-blocklist --disable-background-networking --disable-component-update \
  --disable-sync --no-first-run --user-data-dir="$profile" --window-size=1600,1000 \
  --window-position=0,0 --kiosk \
  "http://127.0.0.1:9090/?url=rerun%2Bhttp%3A%2F%2Flocalhost%3A9876%2Fproxy" >/dev/null 2>&1 &
browser=$!
# The viewer's WebAssembly compiles and draws on the CPU: give it time.
sleep 75
DISPLAY=$display import -window root docs/demo/rerun.png
echo "wrote docs/demo/rerun.png from $out/recording.rrd"
