"""Poses the humanoid URDF in pybullet from a reindiffuse TRAJ.json and compares the link
positions with the trajectory's own FK ("links"). Prints a line `RESULT {max_err_m, mean_err_m, frames}` (JSON; pybullet writes banners to stdout).

Usage: python pybullet_pose.py URDF TRAJ.json
"""
import json
import sys

import numpy as np
import pybullet as p

urdf, traj_path = sys.argv[1], sys.argv[2]
traj = json.load(open(traj_path))
p.connect(p.DIRECT)
body = p.loadURDF(urdf, useFixedBase=False, flags=p.URDF_USE_INERTIA_FROM_FILE)
joint_index, link_index = {}, {}
for i in range(p.getNumJoints(body)):
    info = p.getJointInfo(body, i)
    joint_index[info[1].decode()] = i
    link_index[info[12].decode()] = i
root_name = p.getBodyInfo(body)[0].decode()
assert root_name == "pelvis", root_name
missing = [n for n in traj["joint_names"] if n not in joint_index]
assert not missing, missing
errs = []
for f in traj["frames"]:
    p.resetBasePositionAndOrientation(body, f["root"]["position"], f["root"]["orientation"])
    for name, v in f["positions"].items():
        p.resetJointState(body, joint_index[name], v)
    for name, want in f["links"].items():
        if name == root_name:
            got = p.getBasePositionAndOrientation(body)[0]
        else:
            got = p.getLinkState(body, link_index[name], computeForwardKinematics=True)[4]
        errs.append(np.linalg.norm(np.array(got) - np.array(want)))
print("\nRESULT " + json.dumps({"max_err_m": float(np.max(errs)), "mean_err_m": float(np.mean(errs)), "frames": len(traj["frames"])}))
