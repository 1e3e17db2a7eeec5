#!/usr/bin/env bash
# Regenerate docs/renders: one motion of every synth family as a GIF and a PNG strip.
# Usage: scripts/make_renders.sh [path/to/reindiffuse]
set -euo pipefail
BIN=${1:-target/release/reindiffuse}
OUT=docs/renders
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$OUT"
FAMILIES="walk walk_backward walk_sideways walk_turn walk_circle jog run jump_in_place jump_forward squat sit_stand pick_up wave kick punch turn_in_place idle step_over sequence"
for f in $FAMILIES; do
  "$BIN" synth --out "$TMP/$f" --count 1 --seed 11 --families "$f" 2>/dev/null
  "$BIN" render "$TMP/$f/new_joints/000000.npy" -o "$OUT/$f.gif" --size 160 --step 4
  "$BIN" render "$TMP/$f/new_joints/000000.npy" -o "$OUT/$f.png" --size 120
  head -1 "$TMP/$f/texts/000000.txt" | cut -d'#' -f1 > "$TMP/$f.caption"
  printf '| %s | %s | ![](renders/%s.gif) | ![](renders/%s.png) |\n' "$f" "$(cat "$TMP/$f.caption")" "$f" "$f"
done
du -sh "$OUT"
