#!/bin/sh
# Regenerates the TriMule part meshes meshes/<part>.msh from geo/<part>.geo (Gmsh >= 4.8 on
# the PATH, or GMSH=/path/to/gmsh). Each part's characteristic length h (mm) is set here; the
# curvature refinement is nc = 6 elements per circle. Deterministic: one thread, fixed seed and
# algorithms (geo/common.geo). Output: 10-node tetrahedra, MSH 4.1 binary, only physical
# entities (the volume and the junction surfaces). Fails if gmsh reports an error.
set -eu
cd "$(dirname "$0")"
GMSH=${GMSH:-gmsh}
SF=${SF:-1}   # size factor (1 = the committed meshes)
OUT=${OUT:-meshes}
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
LOG=$(mktemp)
trap 'rm -f "$LOG"' EXIT
# part:h (mm)
PARTS="base_link:70 inner_ring:55 platform:80 wrist:30 spindle:55 outer_ring_1:35 wiggle:70 telescopic:60"
for ph in $PARTS; do
  p=${ph%%:*}; h=${ph#*:}
  (cd geo && "$GMSH" "$p.geo" -3 -nt 1 -setnumber h "$h" -setnumber sf "$SF" -setnumber nc 6 \
     -o "$OUT/$p.msh") > "$LOG" 2>&1 || { cat "$LOG"; exit 1; }
  if grep -q '^Error' "$LOG"; then grep '^Error' "$LOG"; exit 1; fi
  echo "$p: $(grep -o '[0-9]* nodes [0-9]* elements' "$LOG" | tail -1)"
done
