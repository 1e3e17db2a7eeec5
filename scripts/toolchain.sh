#!/usr/bin/env bash
# Makes the toolchain rust-toolchain.toml pins available to rustup: already installed, nothing
# to do; else an installed toolchain of the same release (rustup's default, e.g. `stable` at
# 1.95.0) is entered under the pinned name, so an offline machine needs no download; else rustup
# installs it. `rustup toolchain link` refuses names of official releases, so the entry is a
# link in rustup's toolchains folder, which is where rustup looks a name up. Runs from / so that
# the pin itself does not apply while it looks. Called first by scripts/setup.sh.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
pin=$(sed -n 's/^channel *= *"\(.*\)"/\1/p' "$root/rust-toolchain.toml")
command -v rustup >/dev/null || exit 0 # no rustup: the toolchain on PATH is used as it is
cd /
if rustup run "$pin" rustc --version >/dev/null 2>&1; then
  exit 0
fi
have=$(rustc --version | awk '{print $2}')
if [ "$have" = "$pin" ]; then
  host=$(rustc -vV | sed -n 's/^host: //p')
  echo "setup: entering the installed rustc $have as toolchain $pin-$host (rust-toolchain.toml)"
  ln -sfn "$(rustc --print sysroot)" "$(rustup show home)/toolchains/$pin-$host"
else
  echo "setup: installing toolchain $pin (rust-toolchain.toml; the default rustc is $have)"
  rustup toolchain install "$pin" --profile minimal -c rustfmt -c clippy
fi
