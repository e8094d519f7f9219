#!/usr/bin/env bash
# The pictures of docs/surfaces.md and the README into docs/images/surfaces/:
# a cut-away section through the CT head merged with the skin isosurface,
# the same section in the composite rendering, and a mesh (an ellipsoid,
# written here as OBJ) inside the head, half in front of the cut.
# Usage: scripts/surface_pictures.sh [METHOD] [SIZE]   (default cpu 384x384)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
method="${1:-cpu}"
size="${2:-384x384}"
sv="$root/build/bin/slitview"
img="$root/docs/images/surfaces"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$img"

# An ellipsoid (semi-axes 26, 20, 16 mm) inside the head, on the section
# plane below, in the volume's mm frame (the CT head is 245 x 245 x 162 mm),
# as a UV sphere: like a dose surface given as a mesh.
python3 - "$tmp/ellipsoid.obj" <<'PY'
import math, sys
cx, cy, cz, a, b, c = 115.0, 135.0, 95.0, 26.0, 20.0, 16.0
nu, nv = 48, 24
with open(sys.argv[1], "w") as f:
    f.write("# ellipsoid for docs/surfaces.md\n")
    for j in range(nv + 1):
        th = math.pi * j / nv
        for i in range(nu):
            ph = 2 * math.pi * i / nu
            f.write("v %.4f %.4f %.4f\n" % (cx + a * math.sin(th) * math.cos(ph), cy + b * math.sin(th) * math.sin(ph),
                                           cz + c * math.cos(th)))
    for j in range(nv):
        for i in range(nu):
            p = j * nu + i + 1
            q = j * nu + (i + 1) % nu + 1
            f.write("f %d %d %d\nf %d %d %d\n" % (p, p + nu, q, q, p + nu, q + nu))
PY

render() {  # name, args...
  local name="$1"; shift
  "$sv" render default --method "$method" --size "$size" --azimuth 35 --elevation 15 "$@" --out "$tmp/$name" >/dev/null
  cp "$tmp/$name/render.png" "$img/$name.png"
  echo "$name: slitview render default --method $method --size $size --azimuth 35 --elevation 15 $*"
}

section="--section 122,140,81,0.5,1,0.3 --section-window ct-soft --section-cutaway"
render section-iso-cutaway --mode iso --iso -400 --tf ct-skin-bone $section
render section-composite-cutaway --tf ct-skin-bone --section 122,140,81,0.5,1,0.3 --section-window ct-bone --section-cutaway
render mesh-section-iso --mode iso --iso -400 --tf ct-skin-bone $section --mesh "$tmp/ellipsoid.obj" --mesh-colour 1,0.35,0.2
