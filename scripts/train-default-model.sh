#!/usr/bin/env bash
# Regenerates the shipped default model (models/default, models/default/pretrained) end to end:
#   synthetic corpus with mirrored twins -> `small-tokens` MDM pre-training on both cores, then
#   on the same corpus with paraphrased captions (synth --paraphrases 1) ->
#   ReinDiffuse fine-tuning (the rewards' gradient, models/finetune-default.yaml) -> evaluation ->
#   copy. Same seed, same checkpoints: every random draw is seeded, `--workers 2` included
#   (tests/mdm_pretrain.rs and tests/rl_finetune.rs check it across processes and resumes).
# On the 2-core CPU box pre-training takes about 3.4 h (58 k + 16 k steps at 0.155-0.165 s a step
# alone; rerunning the script resumes it exactly), fine-tuning ~17 min, each evaluation ~10 min
# (models/README.md).
#   WORK=dir     where the corpora and the runs go (default ~/.cache/reindiffuse/default-model)
#   PRE_STEPS=n  pre-training steps on the mirrored corpus (default 58000), PARA_STEPS=n the step
#                the pre-training continues to on the paraphrased one (default 74000: the
#                shipped models/default/pretrained; PARA_STEPS=PRE_STEPS: none), FT_STEPS=n
#                fine-tuning steps (default: the config's), SEEDS=n fine-tuning seeds 0 .. n-1
#                (default 3, 1 with EVAL=0; seed 0 is the one installed), REPS=n sampling
#                repetitions of the evaluation (3), FT_CONFIG=file, INSTALL=0 keeps models/
#                untouched (train and evaluate only), EVAL=0 skips the evaluations (and implies
#                INSTALL=0; scripts/check-reproducible.sh)
#   COUNT=n      motions of each corpus before their twins (default 3000, the shipped default's)
#   MDM_CONFIG=c the MDM's `pretrain --config` (default small-tokens, the shipped default's; a
#                preset name or a JSON file such as models/pretraining/medium-tokens.json)
#   FAMILIES=set the corpus's families (`synth --families`): unset (or `default`) the 19 of the
#                shipped default, byte for byte; `extended`: those and the 13 families robot
#                users asked for (docs/corpus.md), with tests/data/heldout_added.tsv held out
#                too. Set it with HOLD_OUT_MATCH=normalised and a new WORK (the corpora are not
#                regenerated where they exist). Its evaluation uses an evaluator trained on the
#                extended corpus (step 5), which the install puts in models/evaluator.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
# One kernel path with or without AVX-512 (checked on AMD EPYCs): where the CPU has AVX-512,
# libtorch's kernels and oneDNN's pick it, and their sums round differently from the AVX2 ones, so
# a run drifts from the shipped (AVX2) one in the 7th digit from its first steps. Capped at AVX2
# (no-ops on an AVX2 CPU), an AVX-512 AMD EPYC gives the shipped run's losses at all 17 digits
# (models/README.md "Training"). MKL needs no cap on AMD: MKL_CBWR=AVX2 there changes its path,
# not fixes it. pretrain and finetune apply the caps themselves
# (device::cap_cpu_kernels_for_training); the export puts the evaluations on the same path.
export ATEN_CPU_CAPABILITY=${ATEN_CPU_CAPABILITY:-avx2} ONEDNN_MAX_CPU_ISA=${ONEDNN_MAX_CPU_ISA:-AVX2}
work=${WORK:-$HOME/.cache/reindiffuse/default-model}
count=${COUNT:-3000}
mdm_config=${MDM_CONFIG:-small-tokens}
pre_steps=${PRE_STEPS:-58000}
para_steps=${PARA_STEPS:-74000}
bash scripts/setup.sh
cargo build --release --locked --bins
bin=target/release
mkdir -p "$work"
families=()
case "${FAMILIES:-default}" in
  default) ;;
  extended) families=(--families extended) ;;
  *) echo "FAMILIES=$FAMILIES: expected default or extended" >&2; exit 2 ;;
esac

# 1. The corpus the shipped evaluator was trained on and the model is evaluated on, and the same
#    corpus with every motion's mirrored twin (captions' sides swapped), which the model learns.
[ -f "$work/corpus/manifest.json" ] ||
  $bin/reindiffuse synth --out "$work/corpus" --count "$count" --seed 1 "${families[@]}"
[ -f "$work/corpus-m/manifest.json" ] ||
  $bin/reindiffuse synth --out "$work/corpus-m" --count "$count" --seed 1 --mirror "${families[@]}"
#    The same motions with a paraphrase of every train caption (synth::paraphrase), none of them
#    a held-out prompt.
held_out=(tests/data/heldout_sides.tsv tests/data/heldout_sides_blind.tsv tests/data/paraphrases.tsv)
[ ${#families[@]} -gt 0 ] && held_out+=(tests/data/heldout_added.tsv tests/data/heldout_people.tsv)
#    HOLD_OUT_MATCH=exact (the default here): the shipped default's corpus, whose digest
#    models/default/reproduce.sha256 names; `normalised` (synth's default) also drops the
#    paraphrases that repeat a held-out prompt in other words (docs/text.md): set it for the
#    next retrain, together with a new fingerprint.
hold_out_match=${HOLD_OUT_MATCH:-exact}
[ -f "$work/corpus-p/manifest.json" ] ||
  $bin/reindiffuse synth --out "$work/corpus-p" --count "$count" --seed 1 --mirror --paraphrases 1 \
    --hold-out-match "$hold_out_match" "${held_out[@]/#/--hold-out=}" "${families[@]}"

# 2. The held-out prompts of tests/default_model.rs must not be training captions.
cut -d'#' -f1 "$work"/corpus-m/texts/*.txt "$work"/corpus-p/texts/*.txt | sed 's/\.$//' > "$work/captions.txt"
grep -hv '^#' "${held_out[@]}" | cut -f1 | while read -r p; do
  [ -z "$p" ] && continue
  if grep -qixF -- "$p" "$work/captions.txt"; then
    echo "held-out prompt \"$p\" is a training caption" >&2; exit 1
  fi
done

# 3. Pre-training (resumable: rerunning continues the checkpoint in $work/pretrained-m), then
#    on from its last step on the paraphrased corpus ($work/pretrained, the same seed and flags).
pretrain() { # CORPUS OUT STEPS [--resume]: one stage, the flags both stages share
  $bin/reindiffuse pretrain --data "$work/$1" --out "$work/$2" --config "$mdm_config" \
    --workers 2 --micro-batch 8 --steps "$3" --save-every 500 --seed 0 "${@:4}"
}
resume=(); [ -f "$work/pretrained-m/model.safetensors" ] && resume=(--resume)
pretrain corpus-m pretrained-m "$pre_steps" "${resume[@]}"
if [ ! -f "$work/pretrained/model.safetensors" ]; then
  rm -rf "$work/pretrained.tmp" && cp -r "$work/pretrained-m" "$work/pretrained.tmp"
  mv "$work/pretrained.tmp" "$work/pretrained"
fi
pretrain corpus-p pretrained "$para_steps" --resume

# 4. ReinDiffuse fine-tuning with the shipped config (models/finetune-default.yaml, the rewards'
#    gradient; FT_CONFIG=models/finetune-ppo.yaml: the effective PPO of docs/results.md,
#    FT_CONFIG=models/finetune-paper-ppo.yaml: the paper's PPO as the first default used it).
steps=(); [ -n "${FT_STEPS:-}" ] && steps=(--steps "$FT_STEPS")
finetune() { # OUT SEED: one fine-tuning run of the shipped recipe (resumed where it stopped)
  local resume=(); [ -f "$work/$1/model.safetensors" ] && resume=(--resume)
  $bin/finetune --pretrained "$work/pretrained" --data "$work/corpus-p" --out "$work/$1" \
    --config "${FT_CONFIG:-models/finetune-default.yaml}" --eval-every 250 --eval-num 32 --save-every 250 \
    --seed "$2" "${steps[@]}" "${resume[@]}"
}
finetune finetuned 0
#    SEEDS=n (default 3): the same recipe with --seed 1 .. n-1, for the seed-level intervals of
#    the model card (the fine-tuning seed is the unit; tools/seed_intervals.py). Their rows are
#    named finetuned_s1 ..., one recipe with seed 0's `finetuned`.
seeds=${SEEDS:-3}; [ "${EVAL:-1}" = 0 ] && seeds=${SEEDS:-1} # the check fingerprints seed 0
seed_models=()
for ((s = 1; s < seeds; s++)); do
  finetune "finetuned_s$s" "$s"
  seed_models+=(--model "$work/finetuned_s$s")
done

if [ "${EVAL:-1}" = 0 ]; then
  echo "trained $work/pretrained and $work/finetuned (EVAL=0: not evaluated, not installed)"
  exit 0
fi

# 5. The evaluator: the shipped one (models/evaluator) learnt the default corpus. For another
#    corpus, the same recipe (models/evaluator/README.md) on it, in float16 like the shipped one.
evaluator=models/evaluator
if [ ${#families[@]} -gt 0 ]; then
  evaluator=$work/evaluator
  if [ ! -f "$evaluator/model.safetensors" ]; then
    $bin/reindiffuse train-evaluator --data "$work/corpus" --out "$work/evaluator-f32" --size small \
      --steps 1000 --ae-steps 200 --lr 1e-3 --ae-lr 1e-3 --device cpu
    py=.deps/pyenv/bin/python; [ -x "$py" ] || py=python3
    # (the converter copies config.json, mean.npy, std.npy and train_report.json too)
    rm -rf "$evaluator.tmp" && "$py" tools/evaluator_to_f16.py "$work/evaluator-f32" "$evaluator.tmp"
    mv "$evaluator.tmp" "$evaluator"
  fi
fi

#    Table 1 (real corpus, pretrained, fine-tuned) on the test split of the corpus without twins
#    (450 motions at the default COUNT) with that evaluator, at MDM's guidance 2.5
#    (the protocol of docs/results.md). The model's Mean/Std are the mirrored corpus's, hence
#    --allow-stats-mismatch: samples are de-normalised with the model's statistics and
#    normalised with the corpus's for the evaluator. A rerun keeps a table that exists (delete
#    $work/metrics.json to evaluate again), so INSTALL=1 after INSTALL=0 only installs.
[ -f "$work/metrics.json" ] ||
  $bin/reindiffuse evaluate --data "$work/corpus" --evaluator "$evaluator" \
    --model "$work/pretrained" --model "$work/finetuned" "${seed_models[@]}" --reps "${REPS:-3}" \
    --mm-generations 0 --allow-stats-mismatch --device cpu --out "$work/metrics"

# 5b. The same at the scale the fine-tuned model samples with by default (its guidance_param,
#     set by the finetune config; models/README.md says why it is not MDM's 2.5).
#     At 2.5 itself it is the same evaluation (seeded, deterministic): copied, not rerun.
g=$(grep -o '"guidance_param": [0-9.]*' "$work/finetuned/config.json" | awk '{print $2}')
if awk -v g="${g:-2.5}" 'BEGIN { exit !(g == 2.5) }'; then
  for ext in md json png; do cp "$work/metrics.$ext" "$work/metrics_guidance_param.$ext"; done
elif [ ! -f "$work/metrics_guidance_param.json" ]; then
  $bin/reindiffuse evaluate --data "$work/corpus" --evaluator "$evaluator" \
    --model "$work/pretrained" --model "$work/finetuned" "${seed_models[@]}" --reps "${REPS:-3}" \
    --mm-generations 0 --allow-stats-mismatch --device cpu --guidance "$g" --out "$work/metrics_guidance_param"
fi

# 6. Install: weights, config, statistics and logs (no optimizer state) into models/default.
if [ "${INSTALL:-1}" = 1 ]; then
  install_ck() {
    local src=$1 dst=$2; shift 2
    rm -rf "$dst.tmp" && mkdir -p "$dst.tmp"
    cp "$src"/{model.safetensors,config.json,Mean.npy,Std.npy,log.csv} "$@" "$dst.tmp"/
    rm -rf "$dst" && mv "$dst.tmp" "$dst"
  }
  install_ck "$work/finetuned" models/default "$work/finetuned"/{eval.csv,reward.png,l_simple.png,finetune_state.json}
  install_ck "$work/pretrained" models/default/pretrained "$work/pretrained"/{loss.png,train_state.json}
  for ext in md json png; do # the table, its rows, its chart
    cp "$work/metrics.$ext" "$work/metrics_guidance_param.$ext" models/default/
  done
  # What a rerun must give bit for bit (`AGAINST=models/default/reproduce.sha256
  # scripts/check-reproducible.sh` checks it with one run).
  bash scripts/check-reproducible.sh --fingerprint "$work" > models/default/reproduce.sha256
  # The extended corpus's families in the coverage index (models/README.md): what
  # tests/default_model.rs reads to know the default was trained on them.
  if [ ${#families[@]} -gt 0 ]; then
    rm -rf models/evaluator.tmp && cp -r "$evaluator" models/evaluator.tmp
    cp models/evaluator/README.md models/evaluator.tmp/
    rm -rf models/evaluator && mv models/evaluator.tmp models/evaluator
    $bin/reindiffuse caption-index --corpus "$work/corpus-p" --checkpoint models/default
  fi
  echo "installed models/default (see models/README.md); metrics:"
  cat models/default/metrics.md
fi
