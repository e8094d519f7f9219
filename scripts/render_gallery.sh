#!/usr/bin/env bash
# Renders the CT head with every method and mode into docs/images/methods/
# and writes docs/rendering-gallery.md with the command beside each image.
# Usage: scripts/render_gallery.sh [SIZE]   (default 256x256)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
size="${1:-256x256}"
sv="$root/build/bin/slitview"
img="$root/docs/images/methods"
doc="$root/docs/rendering-gallery.md"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$img"

declare -A extra=(
  [composite]="--tf ct-skin-bone"
  [shaded]="--mode composite --shading --tf ct-bone"
  [mip]="--mode mip"
  [minip]="--mode minip --crop 40,40,20,205,205,140"
  [average]="--mode average"
  [iso]="--mode iso --iso 400 --tf ct-bone"
)
modes=(composite shaded mip minip average iso)
methods=(reference raycast slices2d slices3d splat)

{
  echo "# Rendering gallery"
  echo
  echo "The CT head (\`default\`, 256x256x108) rendered by every method in every mode, $size,"
  echo "made by \`scripts/render_gallery.sh\`. Each image's command is under it; the time is the"
  echo "render call on this machine (llvmpipe: GL runs on the CPU here), taken while other jobs ran:"
  echo "docs/benchmarks.md has the timings that compare methods."
  echo
} > "$doc"

for mode in "${modes[@]}"; do
  echo "## $mode" >> "$doc"
  echo >> "$doc"
  echo "| method | image | command |" >> "$doc"
  echo "|---|---|---|" >> "$doc"
  for method in "${methods[@]}"; do
    args="--method $method ${extra[$mode]}"
    [[ "$mode" == composite ]] && args="--method $method --mode composite ${extra[$mode]}"
    cmd="slitview render default $args --size $size --out OUT"
    echo "rendering $method $mode" >&2
    # shellcheck disable=SC2086
    "$sv" render default $args --size "$size" --out "$tmp/$method-$mode" > "$tmp/log" 2>&1 || {
      cat "$tmp/log" >&2; exit 1; }
    cp "$tmp/$method-$mode/render.png" "$img/$method-$mode.png"
    secs=$(python3 -c "import json,sys; print('%.2f' % json.load(open(sys.argv[1]))['seconds'])" "$tmp/$method-$mode/render.json")
    echo "| $method | ![$method $mode](images/methods/$method-$mode.png) | \`$cmd\` ($secs s) |" >> "$doc"
  done
  echo >> "$doc"
done
echo "wrote $doc" >&2
