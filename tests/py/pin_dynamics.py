"""Reference rigid-body dynamics for tests/robot_dynamics.rs: Pinocchio (pin==4.1.0) on the same
URDF with a free-flyer root. Reads JSON on stdin:
  {"urdf": PATH, "states": [{"root_pos": [3], "root_quat_xyzw": [4], "q": {joint: value},
   "v": [6], "qd": {joint: value}, "a": [6], "qdd": {joint: value}}]}
(v / a: the base twist in the base frame, linear then angular, and its derivative: Pinocchio's
own free-flyer convention) and writes one JSON list, per state: "com" [3], "hg" [6] (linear then
angular, world axes at the CoM), "tau_base" [6] and "tau" {joint: value} from pin.rnea.
Joints are matched by name: Pinocchio orders them depth-first, the URDF order differs."""
import json
import sys

import numpy as np
import pinocchio as pin


def main():
    req = json.load(sys.stdin)
    model = pin.buildModelFromUrdf(req["urdf"], pin.JointModelFreeFlyer())
    data = model.createData()
    joints = [(model.names[j], model.joints[j]) for j in range(2, model.njoints)]
    out = []
    for s in req["states"]:
        q = np.zeros(model.nq)
        v = np.zeros(model.nv)
        a = np.zeros(model.nv)
        q[0:3] = s["root_pos"]
        q[3:7] = s["root_quat_xyzw"]
        v[0:6] = s["v"]
        a[0:6] = s["a"]
        for name, j in joints:
            if j.nq != 1 or j.nv != 1:
                raise SystemExit(f"joint {name}: nq {j.nq} nv {j.nv} not handled")
            q[j.idx_q] = s["q"][name]
            v[j.idx_v] = s["qd"][name]
            a[j.idx_v] = s["qdd"][name]
        com = pin.centerOfMass(model, data, q, v)
        hg = pin.computeCentroidalMomentum(model, data, q, v)
        tau = pin.rnea(model, data, q, v, a)
        out.append(
            {
                "com": com.tolist(),
                "hg": np.concatenate([hg.linear, hg.angular]).tolist(),
                "tau_base": tau[0:6].tolist(),
                "tau": {name: float(tau[j.idx_v]) for name, j in joints},
                "mass": float(sum(i.mass for i in model.inertias)),
            }
        )
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
