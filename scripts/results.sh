#!/usr/bin/env bash
# Regenerates the measured tables of docs/results.md (issue 5) from the corpus and the pretrained
# MDM of scripts/train-default-model.sh (both in $WORK):
#   docs/results/table1.{md,json}  real corpus, pretrained, the PPO variants, the ablation
#   docs/results/sigma.{md,json}   sigma sweep (the paper's Table 3)
#   docs/results/lr.md             learning-rate range: physical metrics of short runs
#   docs/results/guidance_S.{md,json}, speed.md   sampling-guidance sweep, walking speed per scale
#   docs/results/variants_S.{md,json}             seed repetition and variants at guidance S
# Runs resume and are skipped when complete. ~2.5 h of CPU on 2 cores (two runs at a time would
# halve it; kept sequential for clarity). Knobs: WORK, STEPS (300), LR_STEPS (120), REPS (1).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
work=${WORK:-$HOME/.cache/reindiffuse/default-model}
steps=${STEPS:-300}
lr_steps=${LR_STEPS:-120}
reps=${REPS:-1}
bin=target/release
cargo build --release --locked --bins
[ -f "$work/pretrained/model.safetensors" ] && [ -f "$work/finetuned/model.safetensors" ] || {
  echo "run scripts/train-default-model.sh first (needs $work/pretrained and $work/finetuned)" >&2; exit 1; }
runs="$work/runs"
mkdir -p docs/results "$runs"

# finetune OUT STEPS FLAGS...: from the pretrained model, resumed if present. The variants all use
# lr 3e-5 and normalised rewards (the working range found below); --contact-source height is the
# paper's contact labelling (the default model uses the predicted channels).
finetune() {
  local out=$1 n=$2; shift 2
  local resume=(); [ -f "$out/model.safetensors" ] && resume=(--resume)
  $bin/finetune --pretrained "$work/pretrained" --data "$work/corpus" --out "$out" \
    --steps "$n" --save-every 100 --eval-every "$n" --eval-num 32 "${resume[@]}" "$@"
}
variant=(--lr 3e-5 --normalise-rewards --contact-source height)

for s in 0.1 0.15 0.2 0.3; do finetune "$runs/sigma_$s" "$steps" "${variant[@]}" --sigma "$s"; done
# The paper's scheme (frozen behaviour policy) run twice as long: sigma 0.15 continued.
[ -d "$runs/frozen_600" ] || cp -r "$runs/sigma_0.15" "$runs/frozen_600"
finetune "$runs/frozen_600" $((2 * steps)) "${variant[@]}"
finetune "$runs/refresh_10" "$steps" "${variant[@]}" --behaviour "refresh-every 10"
finetune "$runs/single_policy" "$steps" "${variant[@]}" --behaviour single
finetune "$runs/default_sigma_0.3" "$steps" --config models/finetune-paper-ppo.yaml --sigma 0.3
ln -sfn "$work/pretrained" "$runs/pretrained"
ln -sfn "$work/finetuned" "$runs/default"

evaluate() {
  local out=$1; shift
  local models=(); for m in "$@"; do models+=(--model "$runs/$m"); done
  $bin/reindiffuse evaluate --data "$work/corpus" --evaluator models/evaluator "${models[@]}" \
    --reps "$reps" --mm-generations 0 --device cpu --out "$out"
}
evaluate docs/results/table1 pretrained frozen_600 refresh_10 default single_policy default_sigma_0.3
evaluate docs/results/sigma sigma_0.1 sigma_0.15 sigma_0.2 sigma_0.3

# Sampling guidance: both models per scale, and locomotion speed against the data per scale.
for g in 1.0 1.5 2.0 2.5 3.0; do
  $bin/reindiffuse evaluate --data "$work/corpus" --evaluator models/evaluator \
    --model "$runs/pretrained" --model "$runs/default" --reps "$reps" --mm-generations 0 \
    --device cpu --guidance "$g" --out "docs/results/guidance_$g"
done
cargo build --release --locked --example guidance_speed
target/release/examples/guidance_speed "$runs/default" "$work/corpus" 1.0,1.5,2.0,2.5,3.0 > docs/results/speed.md

# Repetitions and more variants of the default config, evaluated at 2.5 and at 1.5.
finetune "$runs/default_seed_1" "$steps" --config models/finetune-paper-ppo.yaml --seed 1
finetune "$runs/default_w_floating_4" "$steps" --config models/finetune-paper-ppo.yaml --w-floating 4
finetune "$runs/default_sigma_0.05" "$steps" --config models/finetune-paper-ppo.yaml --sigma 0.05
finetune "$runs/default_sigma_0.1" "$steps" --config models/finetune-paper-ppo.yaml --sigma 0.1
finetune "$runs/sigma_0.1_lambda_1" "$steps" --config models/finetune-paper-ppo.yaml --sigma 0.1 --lambda 1
finetune "$runs/physics" "$steps" --config models/finetune-physics.yaml
finetune "$runs/physics_seed_1" "$steps" --config models/finetune-physics.yaml --seed 1
finetune "$runs/sigma_0.1_lambda_4" "$steps" --config models/finetune-physics.yaml --lambda 4
finetune "$runs/policy_guidance_2.5" "$steps" --config models/finetune-paper-ppo.yaml --policy-guidance 2.5 --guidance 2.5
finetune "$runs/policy_guidance_1.5" "$steps" --config models/finetune-paper-ppo.yaml --policy-guidance 1.5 --guidance 1.5
for g in 2.5 1.5; do
  models=(); for m in default_seed_1 default_w_floating_4 default_sigma_0.05 default_sigma_0.1 \
      sigma_0.1_lambda_1 physics physics_seed_1 sigma_0.1_lambda_4 "policy_guidance_$g"; do models+=(--model "$runs/$m"); done
  $bin/reindiffuse evaluate --data "$work/corpus" --evaluator models/evaluator "${models[@]}" \
    --reps "$reps" --mm-generations 0 --device cpu --guidance "$g" --out "docs/results/variants_$g"
done

# Learning-rate range from the paper's defaults: raw rewards (the paper) and normalised.
{
  echo "| rewards | lr | steps | skate ratio | float (m) | penetrate (m) | clip (m) | approx KL | clip fraction |"
  echo "|---|---|---|---|---|---|---|---|---|"
  first=1
  for mode in raw normalised; do
    for lr in 1e-7 1e-6 1e-5 3e-5 1e-4; do
      d="$runs/lr_${mode}_$lr"
      flags=(--lr "$lr"); [ "$mode" = normalised ] && flags+=(--normalise-rewards)
      finetune "$d" "$lr_steps" "${flags[@]}" >&2
      if [ $first = 1 ]; then
        awk -F, 'NR==2 {printf "| (pretrained) | - | 0 | %.4f | %.4f | %.4f | %.4f | - | - |\n", $2, $3, $4, $5}' "$d/eval.csv"
        first=0
      fi
      kl=$(tail -1 "$d/log.csv" | cut -d, -f10,11)
      awk -F, -v m="$mode" -v lr="$lr" -v kl="$kl" 'END {split(kl, k, ","); printf "| %s | %s | %d | %.4f | %.4f | %.4f | %.4f | %.3f | %.3f |\n", m, lr, $1, $2, $3, $4, $5, k[2], k[1]}' "$d/eval.csv"
    done
  done
} > docs/results/lr.md
echo "wrote docs/results/{table1,sigma}.{md,json} and docs/results/lr.md"
