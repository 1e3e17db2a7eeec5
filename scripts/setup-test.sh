#!/usr/bin/env bash
# Python peers the tests compare against, in a venv in the per-user cache:
# numpy/scipy (reference formulas), the real ROS 2 Kilted rclpy + Fast DDS from PyPI and its
# message packages (the node's real peer), cyclonedds (an independent DDS decoder), pybullet (a
# second engine for the URDF). Prints nothing when already installed.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cache=${REINDIFFUSE_CACHE:-$HOME/.cache/reindiffuse}
req="$root/scripts/test-requirements.txt"
stamp=$(sha256sum "$req" | cut -c1-12)
venv="$cache/pyenv-$stamp"
if [ ! -x "$venv/bin/python" ] || [ ! -f "$venv/.complete" ]; then
  echo "setup-test: creating $venv"
  rm -rf "$venv.tmp" "$venv"
  python3 -m venv "$venv"
  "$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$req"
  touch "$venv/.complete"
fi
mkdir -p "$root/.deps"
ln -sfn "$venv" "$root/.deps/pyenv.tmp" && mv -Tf "$root/.deps/pyenv.tmp" "$root/.deps/pyenv"
