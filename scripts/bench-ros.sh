#!/usr/bin/env bash
# Benchmark motion_node through rclpy inside a loopback-only network namespace (docs/ros.md).
#   BENCH_N=1000 [BENCH_PACE_MS=ms] [BENCH_IDLE_S=s] bash scripts/bench-ros.sh [extra -p key:=value ...]
#   (uses target/debug unless BIN is set). With the default gate, add -p gate.publish_failed:=true
#   (goals that fail the gate publish no trajectory); the last lines are the gate's pass rate and
#   each stage's median time (text, sampling, recover, retarget, check, message).
# URDF=path overrides the humanoid URDF (default urdf/humanoid.urdf).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/setup-test.sh
py="$root/.deps/pyenv/bin/python"
bin=${BIN:-target/debug/motion_node}
urdf=${URDF:-urdf/humanoid.urdf}
tmp=$(mktemp -d)
[ -f "$urdf" ] || { echo "no URDF at $urdf (set URDF=path to the t2m humanoid URDF)" >&2; exit 1; }
cat > "$tmp/run.sh" <<EOS
export ROS_DOMAIN_ID=77 ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
"$bin" --ros-args --params-file params/motion_node.yaml -p urdf_path:=$urdf $* 2>"$tmp/node.err" &
np=\$!
"$py" tests/py/ros_bench.py --pid \$np --timeout 120
kill -TERM \$np; wait \$np
EOS
ns='ip link set lo up; ip link set lo multicast on; ip route add 224.0.0.0/4 dev lo; exec "$@"'
if [ "$(id -u)" = 0 ]; then un=(unshare -n); else un=(unshare -rn); fi
"${un[@]}" bash -c "$ns" netns bash "$tmp/run.sh"
tail -1 "$tmp/node.err"
# The physics gate's pass rate over the goals answered (with -p gate.publish_failed:=true every goal
# gets a trajectory, so the bench runs to the end whether or not they pass).
awk '/: goal .* (OK|GATE_FAILED) in [0-9.]+ s/ { n++; if ($0 ~ / OK in /) ok++ }
  END { if (n) printf "gate: %d of %d goals passed the physics gate (%.1f %%)\n", ok, n, 100 * ok / n }' "$tmp/node.err"
# Where the time went: the median of each stage over the goals answered (the node logs every
# goal's `stages ms: text .., sampling .., recover .., retarget .., check .., message ..`).
"$py" - "$tmp/node.err" <<'EOP'
import re, statistics, sys
rows = [dict((k, float(v)) for k, v in (kv.rsplit(" ", 1) for kv in m.group(1).split(", ")))
        for m in re.finditer(r"stages ms: (.*)", open(sys.argv[1]).read())]
if rows:
    print(f"stages (median ms over {len(rows)} goals):",
          ", ".join(f"{k} {statistics.median(r[k] for r in rows):.1f}" for k in rows[0]))
EOP
rm -rf "$tmp"
