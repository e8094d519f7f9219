#!/usr/bin/env bash
# The main job on the default data: every step is a plain slitview command,
# so this file doubles as a worked example. Writes under OUT (default out/).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$root/out}"
sv="$root/build/bin/slitview"
mkdir -p "$out"

echo "== the default volume (CT head)"
"$sv" info default | tee "$out/info.txt"
"$sv" info default --json > "$out/info.json"

echo "== GL contexts"
"$sv" info --gl | tee "$out/gl.txt"

echo "main job done: results under $out"
