#!/usr/bin/env bash
# Benchmark motion_node through rclpy inside a loopback-only network namespace (docs/ros.md).
#   bash scripts/bench-ros.sh [extra -p key:=value ...]     (uses target/debug unless BIN is set)
# Needs a URDF: URDF=path (default urdf/humanoid.urdf; a small test URDF is written when absent).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bash scripts/setup-test.sh
py="$root/.deps/pyenv/bin/python"
bin=${BIN:-target/debug/motion_node}
urdf=${URDF:-urdf/humanoid.urdf}
tmp=$(mktemp -d)
if [ ! -f "$urdf" ]; then
  urdf="$tmp/bench.urdf"
  "$py" - "$urdf" <<'PY'
import sys
j = ["left_hip_pitch", "left_hip_roll", "left_knee", "left_ankle_pitch", "right_hip_pitch", "right_hip_roll",
     "right_knee", "right_ankle_pitch", "torso_pitch", "left_shoulder_pitch", "left_shoulder_roll",
     "left_elbow", "right_shoulder_pitch", "right_shoulder_roll", "right_elbow"]
links = "".join(f'<link name="l{i}"/>' for i in range(len(j)))
joints = "".join(f'<joint name="{n}" type="revolute"><parent link="base"/><child link="l{i}"/>'
                 f'<axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="1" velocity="1"/></joint>' for i, n in enumerate(j))
open(sys.argv[1], "w").write(f'<robot name="bench"><link name="base"/>{links}{joints}</robot>')
PY
fi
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
rm -rf "$tmp"
