"""Poses a robot URDF in pybullet from a reindiffuse TRAJ.json and compares the link positions
with the trajectory's own FK ("links"); with --feet, also the lowest point of the feet's
collision geometry (signed distance to a ground plane, pybullet's closest points) over all frames. Prints a line `RESULT {max_err_m,
mean_err_m, frames[, foot_min_z_m]}` (JSON; pybullet writes banners to stdout).

Usage: python pybullet_pose.py URDF TRAJ.json [--package NAME=DIR ...] [--feet LEFT,RIGHT]
`package://NAME/` mesh names are rewritten to DIR (a temporary copy of the URDF).
"""
import argparse
import json
import os
import tempfile

import numpy as np
import pybullet as p

ap = argparse.ArgumentParser()
ap.add_argument("urdf")
ap.add_argument("traj")
ap.add_argument("--package", action="append", default=[])
ap.add_argument("--feet")
a = ap.parse_args()
traj = json.load(open(a.traj))
urdf = a.urdf
if a.package:
    text = open(urdf).read()
    for spec in a.package:
        name, d = spec.split("=", 1)
        text = text.replace("package://%s/" % name, os.path.abspath(d) + "/")
    fd, urdf = tempfile.mkstemp(suffix=".urdf")
    os.write(fd, text.encode())
    os.close(fd)
p.connect(p.DIRECT)
body = p.loadURDF(urdf, useFixedBase=False, flags=p.URDF_USE_INERTIA_FROM_FILE)
joint_index, link_index = {}, {}
for i in range(p.getNumJoints(body)):
    info = p.getJointInfo(body, i)
    joint_index[info[1].decode()] = i
    link_index[info[12].decode()] = i
root_name = p.getBodyInfo(body)[0].decode()
missing = [n for n in traj["joint_names"] if n not in joint_index]
assert not missing, missing
feet = [link_index[n] for n in a.feet.split(",")] if a.feet else []
# pybullet places a base by its inertial frame, the URDF (and TRAJ.json) by the link frame.
inertial = p.getDynamicsInfo(body, -1)[3:5]
inertial_inv = p.invertTransform(*inertial)
# The ground: a static plane at z = 0; closest points give exact signed distances.
plane = p.createMultiBody(0, p.createCollisionShape(p.GEOM_PLANE))
errs, foot_min = [], float("inf")
for f in traj["frames"]:
    com = p.multiplyTransforms(f["root"]["position"], f["root"]["orientation"], *inertial)
    p.resetBasePositionAndOrientation(body, *com)
    for name, v in f["positions"].items():
        p.resetJointState(body, joint_index[name], v)
    for name, want in f["links"].items():
        if name == root_name:
            got = p.multiplyTransforms(*p.getBasePositionAndOrientation(body), *inertial_inv)[0]
        else:
            got = p.getLinkState(body, link_index[name], computeForwardKinematics=True)[4]
        errs.append(np.linalg.norm(np.array(got) - np.array(want)))
    p.performCollisionDetection()
    for li in feet:
        for c in p.getClosestPoints(body, plane, 1.0, linkIndexA=li):
            foot_min = min(foot_min, c[8])
res = {"max_err_m": float(np.max(errs)), "mean_err_m": float(np.mean(errs)), "frames": len(traj["frames"])}
if feet:
    res["foot_min_z_m"] = foot_min
print("\nRESULT " + json.dumps(res))
