#!/usr/bin/env bash
# The test suite: installs what it needs, builds with network, then runs every test inside a
# private network namespace with only loopback, so DDS discovery traffic never leaves the machine.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/setup.sh
bash scripts/setup-test.sh
export REINDIFFUSE_PYTHON="$root/.deps/pyenv/bin/python"
# One build from scratch on a clean clone: incremental caches would only double its disk use.
export CARGO_INCREMENTAL=${CARGO_INCREMENTAL:-0}
# reindiffuse_msgs for rclpy (the rclpy ActionClient test), from the PyPI wheels while there is
# network: built once per user (~2 min on 2 cores), then only when msg/ or its inputs change.
msgs_venv="${REINDIFFUSE_CACHE:-$HOME/.cache/reindiffuse}/msgs-venv"
bash scripts/build-msgs.sh "$msgs_venv"
ln -sfn "$msgs_venv" "$root/.deps/msgs-venv.tmp" && mv -Tf "$root/.deps/msgs-venv.tmp" "$root/.deps/msgs-venv"
export REINDIFFUSE_MSGS_PYTHON="$root/.deps/msgs-venv/bin/python"
# Style first (cheap, and a failure says where): rustfmt.toml's format, clippy's lints as errors.
cargo fmt --all --check
cargo clippy --workspace --all-targets --locked -- -D warnings
cargo build --workspace --tests --bins --locked
# The API docs build without a warning (broken or private intra-doc links, stray HTML).
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --workspace --locked --quiet
# The layers: every module's `crate::` edges as docs/architecture.md draws them, and the core
# crate free of libtorch and ROS.
python3 tools/check_layers.py
# The robots of the example-robot-data wheel (pip, into the per-user cache) while there is network.
cargo run --quiet --locked --bin reindiffuse -- robot-data >/dev/null
ns='ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; exec "$@"'
if [ "$(id -u)" = 0 ]; then un=(unshare -n); else un=(unshare -rn); fi
"${un[@]}" bash -c "$ns" netns cargo test --workspace --locked --offline "$@"
# A fresh clone has no ../shared beside it: the tests that read it must skip, not fail. The same
# test crates again with the reference folder pointed at an empty one (skipped when a filter or
# test selection was passed).
if [ $# -eq 0 ]; then
  empty=$(mktemp -d)
  echo "test.sh: the tests that read ../shared, again without it (REINDIFFUSE_SHARED=$empty)"
  REINDIFFUSE_SHARED=$empty "${un[@]}" bash -c "$ns" netns cargo test --workspace --locked --offline \
    --test eval_kinematic --test cli_motion --test physics_check --test robot_retarget \
    --test mdm_parity --test mdm_diffusion --test text_minilm --test eval_stats --test fuzz_loaders
  rmdir "$empty"
fi
