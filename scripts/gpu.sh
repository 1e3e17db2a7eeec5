#!/usr/bin/env bash
# The GPU checks of the MDM in one call, for a machine with an NVIDIA GPU (CI never runs it):
#   1. the MDM parity tests against the PyTorch fixtures on CUDA (REINDIFFUSE_TEST_DEVICE=cuda),
#   2. the sampling / training benchmark of docs/benchmarks-mdm.md (`bench_mdm small|mdm cuda`),
#   3. a timed pre-training of the `mdm` preset (MDM's architecture, 17.9 M parameters) on a small
#      synthetic corpus, `GPU_PRETRAIN_STEPS` steps (default 2000).
# Writes the numbers with the card's name to docs/benchmarks-gpu.md (appended: one section a run)
# and prints them. Sized for ~10 minutes on an H100 after the build.
#   LIBTORCH=dir  a CUDA libtorch 2.15.0 (else the full torch==2.15.0 wheel set with its CUDA
#                 dependencies is installed into ~/.cache/reindiffuse/libtorch-cuda-2.15.0, ~3 GB)
#   SKIP_BUILD=1  use the binaries already in target/release (built with that libtorch)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
cache=${REINDIFFUSE_CACHE:-$HOME/.cache/reindiffuse}
steps=${GPU_PRETRAIN_STEPS:-2000}
card=$(nvidia-smi --query-gpu=name --format=csv,noheader | head -1)
[ -n "$card" ] || { echo "gpu.sh: nvidia-smi sees no GPU" >&2; exit 1; }

if [ -z "${LIBTORCH:-}" ]; then
  lt="$cache/libtorch-cuda-2.15.0"
  if [ ! -f "$lt/torch/lib/libtorch_cuda.so" ]; then
    echo "gpu.sh: installing torch==2.15.0 with its CUDA libraries into $lt"
    rm -rf "$lt.tmp"
    python3 -m pip install -q --disable-pip-version-check --target "$lt.tmp" torch==2.15.0
    rm -rf "$lt" && mv "$lt.tmp" "$lt"
  fi
  export LIBTORCH="$lt/torch"
fi
# libtorch_cuda.so finds the nvidia-* wheels' libraries beside it in site-packages.
export LD_LIBRARY_PATH="$LIBTORCH/lib:$(find "$(dirname "$LIBTORCH")/nvidia" -maxdepth 2 -name lib -type d 2>/dev/null | tr '\n' ':')${LD_LIBRARY_PATH:-}"
bash scripts/setup.sh
if [ "${SKIP_BUILD:-0}" != 1 ]; then
  cargo build --release --locked --bins --examples
fi
bin=target/release
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
log="$work/gpu.log"

echo "== 1. MDM parity on CUDA" | tee -a "$log"
REINDIFFUSE_TEST_DEVICE=cuda cargo test --release --locked --test mdm_parity -- --nocapture 2>&1 |
  grep -E "max \|diff\||test result|panicked" | tee -a "$log"

echo "== 2. bench_mdm (B=64 training step, 50-step CFG sampling of 196 frames)" | tee -a "$log"
for preset in small mdm; do
  BENCH_REPS=${BENCH_REPS:-5} "$bin/examples/bench_mdm" "$preset" cuda 2>&1 | tee -a "$log"
done

echo "== 3. pre-training the mdm preset, $steps steps" | tee -a "$log"
"$bin/reindiffuse" synth --out "$work/corpus" --count 600 --seed 1 --mirror >/dev/null
start=$(date +%s)
"$bin/reindiffuse" pretrain --data "$work/corpus" --out "$work/mdm" --config mdm --device cuda \
  --steps "$steps" --seed 0 --save-every "$steps" 2>&1 | tail -3 | tee -a "$log"
secs=$(($(date +%s) - start))
awk -v n="$steps" -v s="$secs" 'BEGIN { printf "pretrain mdm: %d steps in %d s (%.2f steps/s, start-up included)\n", n, s, n / (s > 0 ? s : 1) }' |
  tee -a "$log"

{
  echo
  echo "## $card, $(date -u +%Y-%m-%d), commit $(git rev-parse --short HEAD)"
  echo
  echo '```'
  cat "$log"
  echo '```'
} >>docs/benchmarks-gpu.md
echo "gpu.sh: appended to docs/benchmarks-gpu.md"
