#!/usr/bin/env bash
# Is the shipped model reproducible from its script? Three ways to ask:
#   bash scripts/check-reproducible.sh
#       runs scripts/train-default-model.sh twice from nothing (corpora, pre-training with
#       `--workers 2`, fine-tuning) in two fresh work folders with the same seeds and compares
#       every checkpoint and corpus byte for byte;
#   bash scripts/check-reproducible.sh --fingerprint WORK_DIR > FILE
#       writes the fingerprint of one finished run (its work folder): the sha256 of every
#       checkpoint file, of each corpus as a whole, the steps it ran and the CPU it ran on
#       (models/default/reproduce.sha256 is the shipped model's);
#   AGAINST=FILE bash scripts/check-reproducible.sh
#       runs the script once, with FILE's steps, and compares its fingerprint with FILE: one
#       full-length run checks the shipped model, instead of two.
# The training script caps libtorch and oneDNN at AVX2, so AVX2 and AVX-512 AMD EPYCs run the same
# kernels; other kinds of CPU (an Intel one's MKL) may not (models/README.md "Training"): compare
# with a fingerprint made on the kind its `# cpu:` line names. The full run takes ~4 h here; the
# two-run check runs it at reduced length by default (same code path, same configs):
#   PRE_STEPS=n  pre-training steps of each run on the mirrored corpus (default 1000: two
#                checkpoints at --save-every 500)
#   PARA_STEPS=n the step it continues to on the paraphrased corpus (default PRE_STEPS + 500)
#   FT_STEPS=n   fine-tuning steps (default 20)
#   WORK=dir     where the runs go (default: a new temporary folder, removed on success)
# Exit status 0 only when the runs' files are identical.
set -euo pipefail
export LC_ALL=C # one file order for the sums, whatever the locale
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"

# Every file two runs must agree on: the corpora, both checkpoints' weights and optimizer state,
# and their state files with every path's folder written as WORK (a checkpoint copied from another
# work folder, or from models/, keeps the paths it was made with; logs carry wall-clock times).
sums() {
  (cd "$1" && find corpus corpus-m corpus-p pretrained-m pretrained finetuned -type f \
    \( -name '*.safetensors' -o -name '*.npy' -o -name '*.txt' -o -name 'manifest.json' \) \
    -print0 | sort -z | xargs -0 sha256sum
    for f in pretrained-m/train_state.json pretrained/train_state.json finetuned/finetune_state.json; do
      echo "$(sed -E 's#"[^"]*/([^"/]+)"#"WORK/\1"#g' "$f" | sha256sum | cut -d' ' -f1)  $f"
    done)
}
step_of() { grep -o '"step": *[0-9]*' "$1" | head -1 | grep -o '[0-9]*$'; }
cpu() { grep -m1 '^model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'; }
# The same, compact enough to commit: each corpus (~15,000 files) as the sha256 of its files' sums.
fingerprint() {
  local all c
  echo "# steps: PRE_STEPS=$(step_of "$1/pretrained-m/train_state.json")" \
    "PARA_STEPS=$(step_of "$1/pretrained/train_state.json")" \
    "FT_STEPS=$(step_of "$1/finetuned/finetune_state.json")"
  echo "# cpu: $(cpu)"
  all=$(sums "$1")
  for c in corpus corpus-m corpus-p; do
    echo "$(grep " $c/" <<<"$all" | sha256sum | cut -d' ' -f1)  $c/"
  done
  grep -v ' corpus' <<<"$all"
}

if [ "${1:-}" = --fingerprint ]; then
  [ -d "${2:-}" ] ||
    { echo "usage: $0 --fingerprint WORK_DIR (a finished run's work folder)" >&2; exit 2; }
  fingerprint "$2"
  exit 0
fi

base=${WORK:-$(mktemp -d "${TMPDIR:-/tmp}/reindiffuse-repro.XXXXXX")}
train() { # DIR: one run of the script, neither evaluated nor installed
  echo "== run in $1: PRE_STEPS=$PRE_STEPS PARA_STEPS=$PARA_STEPS FT_STEPS=$FT_STEPS"
  WORK="$1" EVAL=0 INSTALL=0 bash scripts/train-default-model.sh
}
verdict() { # WANT GOT WHAT: the two lists must agree; the runs are removed unless WORK was given
  if diff -u "$1" "$2"; then
    echo "reproducible: $3 are bit-identical"
    [ -n "${WORK:-}" ] || rm -rf "$base"
  else
    echo "NOT reproducible: the lines above differ (runs kept in $base)" >&2
    exit 1
  fi
}

if [ -n "${AGAINST:-}" ]; then
  [ -f "$AGAINST" ] || { echo "AGAINST=$AGAINST: no such fingerprint file" >&2; exit 2; }
  # The reference's steps, so the run is the one it fingerprints.
  for kv in $(sed -n 's/^# steps: //p' "$AGAINST"); do
    [[ $kv =~ ^(PRE_STEPS|PARA_STEPS|FT_STEPS)=[0-9]+$ ]] ||
      { echo "$AGAINST: unexpected \"$kv\" on its '# steps:' line" >&2; exit 2; }
    export "${kv?}"
  done
  [ -n "${PRE_STEPS:-}" ] && [ -n "${PARA_STEPS:-}" ] && [ -n "${FT_STEPS:-}" ] ||
    { echo "$AGAINST: no '# steps: PRE_STEPS=.. PARA_STEPS=.. FT_STEPS=..' line" >&2; exit 2; }
  want_cpu=$(sed -n 's/^# cpu: //p' "$AGAINST")
  [ "$want_cpu" = "$(cpu)" ] || echo "warning: $AGAINST was made on \"$want_cpu\", this is" \
    "\"$(cpu)\": bit-identity is checked on AMD EPYCs only" >&2
  train "$base"
  verdict <(grep -v '^# cpu' "$AGAINST") <(fingerprint "$base" | grep -v '^# cpu') \
    "the run's checkpoints and corpora and $AGAINST's"
  exit 0
fi

export PRE_STEPS=${PRE_STEPS:-1000} FT_STEPS=${FT_STEPS:-20}
export PARA_STEPS=${PARA_STEPS:-$((PRE_STEPS + 500))}
train "$base/a"
train "$base/b"
sums "$base/a" > "$base/a.sha256"
sums "$base/b" > "$base/b.sha256"
models=$(grep -E ' (pretrained|finetuned)/model\.safetensors$' "$base/a.sha256")
verdict "$base/a.sha256" "$base/b.sha256" "the two runs' $(wc -l < "$base/a.sha256") files"
echo "$models"
