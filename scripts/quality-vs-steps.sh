#!/usr/bin/env bash
# The quality-vs-steps curve of a model (docs/results.md "Quality against sampling steps"): the
# model card's evaluation (`reindiffuse evaluate --reps 3 --mm-generations 0`, models/evaluator,
# the 450 test motions of the corpus without twins, guidance 2.5) once per (sampler, steps), then
# tools/steps_curve.py's table against the 50-step model's seed-level interval and its chart.
#   MODEL=dir      the checkpoint (default models/default)
#   CORPUS=dir     the evaluation corpus (default: `synth --count 3000 --seed 1` in WORK/corpus,
#                  made when missing; scripts/train-default-model.sh's)
#   WORK=dir       where corpus and results go (default ~/.cache/reindiffuse/default-model)
#   SAMPLERS="ancestral ddim dpmpp2m", STEPS="50 20 10 4 2 1", REPS=3, BIN=target/release
#   OUT=stem       the table (OUT.md, OUT.json, OUT.png; default WORK/steps-curve)
# A point already evaluated (its JSON exists) is not rerun.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
export ATEN_CPU_CAPABILITY=${ATEN_CPU_CAPABILITY:-avx2} ONEDNN_MAX_CPU_ISA=${ONEDNN_MAX_CPU_ISA:-AVX2}
work=${WORK:-$HOME/.cache/reindiffuse/default-model}
model=${MODEL:-models/default}
corpus=${CORPUS:-$work/corpus}
bin=${BIN:-target/release}
out=${OUT:-$work/steps-curve}
mkdir -p "$work/steps-curve.d"
[ -f "$corpus/manifest.json" ] || $bin/reindiffuse synth --out "$corpus" --count 3000 --seed 1
evals=()
for sampler in ${SAMPLERS:-ancestral ddim dpmpp2m}; do
  for steps in ${STEPS:-50 20 10 4 2 1}; do
    stem="$work/steps-curve.d/$(basename "$model")-$sampler-$steps"
    evals+=("$stem.json")
    [ -f "$stem.json" ] && continue
    $bin/reindiffuse evaluate --data "$corpus" --evaluator models/evaluator --model "$model" \
      --reps "${REPS:-3}" --mm-generations 0 --allow-stats-mismatch --device cpu \
      --sampler "$sampler" --steps "$steps" --out "$stem"
  done
done
python3 tools/steps_curve.py models/default/metrics.json rg "$out.md" "${evals[@]}"
$bin/reindiffuse chart "$out.json" -o "$out.png" \
  --title "$(basename "$model"): quality against sampling steps, guidance 2.5, mean and 95 % interval"
