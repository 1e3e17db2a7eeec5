#!/usr/bin/env bash
# Regenerate docs/renders: one motion of every synth family as a GIF and a PNG strip.
# Usage: scripts/make_renders.sh [path/to/reindiffuse]   (PARTS="families model", the default, or one;
#   FAMILIES="a b" some families only)
set -euo pipefail
BIN=${1:-target/release/reindiffuse}
OUT=docs/renders
TMP=$(mktemp -d)
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$OUT"
PARTS=${PARTS:-families model}
FAMILIES=${FAMILIES:-"walk walk_backward walk_sideways walk_turn walk_circle jog run jump_in_place jump_forward squat sit_stand pick_up wave kick punch turn_in_place idle step_over sequence bow clap salute point raise_arms hands_on_hips shake_hands throw march_in_place stand_on_one_leg lunge stretch crouch_walk"}
[[ " $PARTS " == *" families "* ]] && for f in $FAMILIES; do
  "$BIN" synth --out "$TMP/$f" --count 1 --seed 11 --families "$f" 2>/dev/null
  "$BIN" render "$TMP/$f/new_joints/000000.npy" -o "$OUT/$f.gif" --size 160 --step 4
  "$BIN" render "$TMP/$f/new_joints/000000.npy" -o "$OUT/$f.png" --size 120
  head -1 "$TMP/$f/texts/000000.txt" | cut -d'#' -f1 > "$TMP/$f.caption"
  printf '| %s | %s | ![](renders/%s.gif) | ![](renders/%s.png) |\n' "$f" "$(cat "$TMP/$f.caption")" "$f" "$f"
done
du -sh "$OUT"

# The default model's demo next to its pretrained start, both at the default model's guidance
# (docs/renders/model, shown in README.md and docs/results.md).
[[ " $PARTS " == *" model "* ]] || exit 0
MODEL_OUT=$OUT/model
G=$(grep -o '"guidance_param": [0-9.]*' models/default/config.json | awk '{print $2}')
"$BIN" demo --out "$TMP/model" >/dev/null
"$BIN" demo --checkpoint models/default/pretrained --guidance "$G" --out "$TMP/pretrained" >/dev/null
rm -rf "$MODEL_OUT" && mkdir -p "$MODEL_OUT"
cp "$TMP"/model/*.gif "$MODEL_OUT"/
for g in "$TMP"/pretrained/*.gif; do cp "$g" "$MODEL_OUT/$(basename "$g" .gif)_pretrained.gif"; done
sed "s|$PWD/||" "$TMP/model/summary.md" > "$MODEL_OUT/summary.md"
du -sh "$MODEL_OUT"
