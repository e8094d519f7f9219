#!/usr/bin/env bash
# The main job on the default data: every step is a plain slitview command,
# so this file doubles as a worked example. Writes under OUT (default out/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/out}"
sv="$root/build/bin/slitview"
mkdir -p "$out"
display=desktop-48   # the default display: docs/display.md
eye=0,0,600          # an eye at the design viewing distance, straight in front

echo "== the default volume (CT head)"
"$sv" info default | tee "$out/info.txt"
"$sv" info default --json > "$out/info.json"

echo "== GL contexts"
"$sv" info --gl | tee "$out/gl.txt"

echo "== one view through an orbit camera (--method auto: raycast on a hardware GL, cpu on a software one)"
"$sv" render default --size 512x512 --out "$out/orbit"

echo "== the default display: its 4 shutter frames (each frame pixel rendered once), the 48 views and the quilt"
"$sv" render default --display "$display" --model hybrid --output frames,views,quilt --out "$out/display"

echo "== the ideal view from the eye at $eye mm"
"$sv" render default --display "$display" --eye "$eye" --out "$out/ideal"

echo "== what the eye sees: ortho, perspective and top views, a stereo pair, a sweep across one zone"
"$sv" simulate "$out/display/frames" --display "$display" --eye "$eye" --view all --ipd 63 \
  --ideal "$out/ideal/ideal.png" --sweep 24 --out "$out/simulate"

echo "== the tearing check a pipeline would gate on (exit 1 = a bound exceeded)"
status=0
"$sv" check-tearing "$out/display/frames" --display "$display" --eye "$eye" --ideal "$out/ideal/ideal.png" \
  --max-jump-px 8 --max-rmse 0.05 --report "$out/tearing.json" || status=$?
echo "check-tearing exit status: $status"
if [ "$status" -gt 1 ]; then exit "$status"; fi

echo "main job done: results under $out"
