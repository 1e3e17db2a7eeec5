#!/usr/bin/env bash
# Regenerates the ReinDiffuse-that-works tables of docs/results.md (top section) from the corpus
# and pretrained MDM of scripts/train-default-model.sh (both in $WORK):
#   docs/results/rl_table1.{md,json}   pretrained, effective PPO (2 fine-tuning seeds), reward-grad
#                                      (anchor 30 and 1; session 6's swing-ramp recipe, 2 seeds),
#                                      3 sampling repetitions each, guidance 1.5
#   docs/results/rl_table1_pooled.md   the same pooled over fine-tuning seeds (tools/pool_seeds.py)
# Runs resume and are skipped when complete (~15 min of fine-tuning, ~45 min of evaluation on one
# core). Knobs: WORK, REPS (3), G (1.5).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
work=${WORK:-$HOME/.cache/reindiffuse/default-model}
reps=${REPS:-3}
g=${G:-1.5}
bin=target/release
cargo build --release --locked --bins
[ -f "$work/pretrained/model.safetensors" ] || { echo "run scripts/train-default-model.sh first" >&2; exit 1; }
runs="$work/runs-rl"
mkdir -p docs/results "$runs"
finetune() {
  local out=$1; shift
  local resume=(); [ -f "$out/model.safetensors" ] && resume=(--resume)
  $bin/finetune --pretrained "$work/pretrained" --data "$work/corpus" --out "$out" \
    --eval-every 20 --eval-num 32 --guidance "$g" --save-every 10 "${resume[@]}" "$@"
}
finetune "$runs/ppo_s0" --config models/finetune-ppo.yaml --seed 0
finetune "$runs/ppo_s1" --config models/finetune-ppo.yaml --seed 1
finetune "$runs/reward_grad_anchor_30" --config models/finetune-reward-grad.yaml --anchor 30
finetune "$runs/reward_grad_anchor_1" --config models/finetune-reward-grad.yaml --anchor 1
# Session 6: the swing-ramp gate, long flights as floating, anchor 200, lambda 30.
finetune "$runs/reward_grad_swing_s0" --config models/finetune-default.yaml --seed 0
finetune "$runs/reward_grad_swing_s1" --config models/finetune-default.yaml --seed 1
ln -sfn "$work/pretrained" "$runs/pretrained"
models=(); for m in pretrained ppo_s0 ppo_s1 reward_grad_anchor_30 reward_grad_anchor_1 reward_grad_swing_s0 reward_grad_swing_s1; do models+=(--model "$runs/$m"); done
$bin/reindiffuse evaluate --data "$work/corpus" --evaluator models/evaluator "${models[@]}" \
  --reps "$reps" --mm-generations 0 --device cpu --guidance "$g" --out docs/results/rl_table1
python3 tools/pool_seeds.py docs/results/rl_table1.json docs/results/rl_table1_pooled.md \
  "pretrained=Pretrained MDM" "ppo=ReinDiffuse, effective PPO (models/finetune-ppo.yaml)" \
  "reward_grad_anchor_30=Reward gradient, anchor 30" "reward_grad_anchor_1=Reward gradient, anchor 1" \
  "reward_grad_swing=Reward gradient, swing-ramp (models/finetune-default.yaml)"
