#!/usr/bin/env bash
# Regenerates the ReinDiffuse-that-works tables of docs/results.md on the shipped base (the
# `small-tokens` MDM pre-trained on the mirrored corpus by scripts/train-default-model.sh, whose
# corpora and checkpoint are in $WORK): every model fine-tuned from $WORK/pretrained on the mirrored
# corpus and evaluated on the unmirrored corpus's test split (450 motions, the shipped evaluator,
# --allow-stats-mismatch as train-default-model.sh does), REPS sampling repetitions at guidance G:
#   docs/results/rl2_table1.{md,json}, rl2_table1_pooled.md
#       pretrained; the rewards' gradient (models/finetune-default.yaml, 3 fine-tuning seeds); the
#       effective PPO (models/finetune-ppo.yaml, 2 seeds); the importance-sampling ablation
#       (the same PPO with `--behaviour single`: the RL policy samples its own actions, plain
#       policy gradient, 2 seeds)
#   docs/results/rl2_sigma.{md,json}, rl2_sigma_pooled.md
#       the paper's Table 3 on the effective PPO: sigma 0.1, 0.15, 0.2, 0.25, 0.3 (seed 0; sigma
#       0.15 is the PPO row above)
# Runs resume and are skipped when complete. Each fine-tuning takes 4-10 min on one core, each
# evaluation ~2.5 min per repetition; JOBS=2 runs two at a time (~1 h in all with REPS=3).
# Knobs: WORK (~/.cache/reindiffuse/default-model), REPS (3), G (1.5), JOBS (1).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
work=${WORK:-$HOME/.cache/reindiffuse/default-model}
reps=${REPS:-3}
g=${G:-1.5}
jobs=${JOBS:-1}
bin=target/release
cargo build --release --locked --bins
for f in pretrained/model.safetensors corpus/manifest.json corpus-m/manifest.json; do
  [ -e "$work/$f" ] || { echo "missing $work/$f: run scripts/train-default-model.sh first" >&2; exit 1; }
done
runs="$work/runs-rl2"
mkdir -p docs/results "$runs"
ln -sfn "$work/pretrained" "$runs/pretrained"

# name FLAGS...: one fine-tuning run from the shipped base (resumed if present), then its
# evaluation (skipped when its JSON exists).
one() {
  local name=$1; shift
  local out="$runs/$name" resume=()
  if [ "$name" != pretrained ] && [ ! -f "$out/done" ]; then
    [ -f "$out/model.safetensors" ] && resume=(--resume)
    $bin/finetune --pretrained "$work/pretrained" --data "$work/corpus-m" --out "$out" \
      --save-every 10 "${resume[@]}" "$@" > "$runs/$name.log" 2>&1
    touch "$out/done"
  fi
  [ -f "$runs/ev_$name.json" ] || $bin/reindiffuse evaluate --data "$work/corpus" \
    --evaluator models/evaluator --model "$out" --reps "$reps" --mm-generations 0 \
    --allow-stats-mismatch --device cpu --guidance "$g" --out "$runs/ev_$name" \
    > "$runs/ev_$name.log" 2>&1
  echo "$name: $(grep -c . "$runs/ev_$name.md") table lines"
}
ppo=(--config models/finetune-ppo.yaml)
tasks=(
  "pretrained"
  "reward_grad_s0 --config models/finetune-default.yaml --seed 0"
  "reward_grad_s1 --config models/finetune-default.yaml --seed 1"
  "reward_grad_s2 --config models/finetune-default.yaml --seed 2"
  "ppo_s0 ${ppo[*]} --seed 0"
  "ppo_s1 ${ppo[*]} --seed 1"
  "ppo_single_s0 ${ppo[*]} --behaviour single --seed 0"
  "ppo_single_s1 ${ppo[*]} --behaviour single --seed 1"
  "sigma_0.1 ${ppo[*]} --sigma 0.1 --seed 0"
  "sigma_0.2 ${ppo[*]} --sigma 0.2 --seed 0"
  "sigma_0.25 ${ppo[*]} --sigma 0.25 --seed 0"
  "sigma_0.3 ${ppo[*]} --sigma 0.3 --seed 0"
)
for t in "${tasks[@]}"; do
  # shellcheck disable=SC2086 # each task is a name and its flags, split on purpose
  one $t &
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n; done
done
wait

evals() { local IFS=,; echo "${*/#/$runs/ev_}" | sed 's/\([^,]*\)/\1.json/g'; }
python3 tools/pool_seeds.py "$(evals pretrained reward_grad_s0 reward_grad_s1 reward_grad_s2 ppo_s0 ppo_s1 ppo_single_s0 ppo_single_s1)" \
  docs/results/rl2_table1_pooled.md "pretrained=Pretrained MDM (small-tokens, 39 k steps)" \
  "reward_grad=Reward gradient (models/finetune-default.yaml)" \
  "ppo=ReinDiffuse, effective PPO (models/finetune-ppo.yaml)" \
  "ppo_single=PPO without importance sampling (--behaviour single)"
python3 tools/pool_seeds.py "$(evals pretrained sigma_0.1 ppo_s0 ppo_s1 sigma_0.2 sigma_0.25 sigma_0.3)" \
  docs/results/rl2_sigma_pooled.md "pretrained=Pretrained MDM" "sigma_0.1=sigma 0.1" \
  "ppo=sigma 0.15 (2 fine-tuning seeds)" "sigma_0.2=sigma 0.2" "sigma_0.25=sigma 0.25" "sigma_0.3=sigma 0.3"
echo "wrote docs/results/rl2_table1_pooled.md and docs/results/rl2_sigma_pooled.md"
