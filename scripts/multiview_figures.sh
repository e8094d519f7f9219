#!/usr/bin/env bash
# Figures for docs/multiview.md: the same view index of the CT head in the
# three projection models side by side, and the four shutter frames of the
# default display. Needs python3-matplotlib (installed by setup.sh).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
sv="$root/build/bin/slitview"
img="$root/docs/images/multiview"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$img"
for model in slit hybrid eye; do
  "$sv" render default --display desktop-48 --model "$model" --views 8 --rotate-y 35 --output views --out "$tmp/$model"
done
"$sv" render default --display desktop-48 --model hybrid --rotate-y 35 --out "$tmp/frames"
/usr/bin/python3 - "$tmp" "$img" <<'PY'
import sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import matplotlib.image as mpimg
tmp, img = sys.argv[1], sys.argv[2]
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4))
for ax, model in zip(axes, ["slit", "hybrid", "eye"]):
    ax.imshow(mpimg.imread(f"{tmp}/{model}/views/view_00.png"))
    ax.set_title(f"{model}: view 0 of 8")
    ax.axis("off")
fig.tight_layout()
fig.savefig(f"{img}/models.png", dpi=80)
fig, axes = plt.subplots(1, 4, figsize=(16, 3.4))
for k, ax in enumerate(axes):
    ax.imshow(mpimg.imread(f"{tmp}/frames/frames/frame_{k:02d}.png"))
    ax.set_title(f"shutter frame {k}")
    ax.axis("off")
fig.tight_layout()
fig.savefig(f"{img}/frames.png", dpi=70)
PY
echo "wrote $img/models.png and $img/frames.png"
