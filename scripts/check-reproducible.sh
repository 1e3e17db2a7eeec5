#!/usr/bin/env bash
# Runs scripts/train-default-model.sh twice from nothing (corpora, pre-training with `--workers 2`,
# fine-tuning) in two fresh work folders with the same seeds and compares every checkpoint and
# corpus byte for byte: the shipped model is reproducible from its script (#15). The full run
# takes ~5 h; by default this runs it at reduced length (same code path, same configs):
#   PRE_STEPS=n  pre-training steps of each run on the mirrored corpus (default 1000: two
#                checkpoints at --save-every 500)
#   PARA_STEPS=n the step it continues to on the paraphrased corpus (default PRE_STEPS + 500)
#   FT_STEPS=n   fine-tuning steps (default 20)
#   WORK=dir     where the two runs go (default: a new temporary folder, removed on success)
# Exit status 0 only when both runs' files are identical.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
export PRE_STEPS=${PRE_STEPS:-1000} FT_STEPS=${FT_STEPS:-20}
export PARA_STEPS=${PARA_STEPS:-$((PRE_STEPS + 500))}
base=${WORK:-$(mktemp -d "${TMPDIR:-/tmp}/reindiffuse-repro.XXXXXX")}
for run in a b; do
  echo "== run $run: PRE_STEPS=$PRE_STEPS PARA_STEPS=$PARA_STEPS FT_STEPS=$FT_STEPS in $base/$run"
  WORK="$base/$run" EVAL=0 INSTALL=0 bash scripts/train-default-model.sh
done
# What the runs must agree on: the corpora, both checkpoints' weights and optimizer state, and
# their state files with the work folder's path written as WORK (the logs carry wall-clock times).
sums() {
  (cd "$1" && find corpus corpus-m corpus-p pretrained-m pretrained finetuned -type f \
    \( -name '*.safetensors' -o -name '*.npy' -o -name '*.txt' -o -name 'manifest.json' \) \
    -print0 | sort -z | xargs -0 sha256sum
    for f in pretrained-m/train_state.json pretrained/train_state.json finetuned/finetune_state.json; do
      echo "$(sed "s#$1#WORK#g" "$f" | sha256sum | cut -d' ' -f1)  $f"
    done)
}
sums "$base/a" > "$base/a.sha256"
sums "$base/b" > "$base/b.sha256"
n=$(wc -l < "$base/a.sha256")
if diff -u "$base/a.sha256" "$base/b.sha256"; then
  echo "reproducible: the two runs' $n files are bit-identical"
  grep -E ' (pretrained|finetuned)/model\.safetensors$' "$base/a.sha256"
  [ -n "${WORK:-}" ] || rm -rf "$base"
else
  echo "NOT reproducible: the files above differ (runs kept in $base)" >&2
  exit 1
fi
