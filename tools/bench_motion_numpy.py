"""NumPy/SciPy reference timings for `reindiffuse bench-motion`.

The same formulas as the Rust code: HumanML3D/MDM `recover_from_ric` (features -> joints) in
NumPy, and the four physical metrics (GMD `calculate_skating_ratio` with
scipy.ndimage.uniform_filter1d, float, penetrate, clip) vectorised over the batch.

Usage: python3 tools/bench_motion_numpy.py FEATURES_BATCH.npy ITERS
Prints one JSON object: median seconds per call and the metrics it computed (for a cross-check).
"""
import json
import sys
import time

import numpy as np
from scipy.ndimage import uniform_filter1d


def qinv(q):
    return q * np.array([1, -1, -1, -1], dtype=q.dtype)


def qrot(q, v):
    u = q[..., 1:]
    uv = np.cross(u, v)
    uuv = np.cross(u, uv)
    return v + 2 * (q[..., :1] * uv + uuv)


def recover_from_ric(data, joints_num=22):
    rot_vel = data[..., 0]
    ang = np.zeros_like(rot_vel)
    ang[..., 1:] = rot_vel[..., :-1]
    ang = np.cumsum(ang, axis=-1)
    quat = np.zeros(data.shape[:-1] + (4,), dtype=data.dtype)
    quat[..., 0] = np.cos(ang)
    quat[..., 2] = np.sin(ang)
    pos = np.zeros(data.shape[:-1] + (3,), dtype=data.dtype)
    pos[..., 1:, [0, 2]] = data[..., :-1, 1:3]
    pos = np.cumsum(qrot(qinv(quat), pos), axis=-2)
    pos[..., 1] = data[..., 3]
    ric = data[..., 4:(joints_num - 1) * 3 + 4].reshape(data.shape[:-1] + (-1, 3))
    ric = qrot(qinv(quat)[..., None, :], ric)
    ric[..., 0] += pos[..., 0:1]
    ric[..., 2] += pos[..., 2:3]
    return np.concatenate([pos[..., None, :], ric], axis=-2)


def metrics(joints, fps=20.0):
    """joints [B, T, J, 3] -> dict of [B] arrays."""
    feet = joints[:, :, [10, 11], :]  # [B, T, 2, 3]
    vel = np.linalg.norm(feet[:, 1:, :, [0, 2]] - feet[:, :-1, :, [0, 2]], axis=-1) * fps
    avg = uniform_filter1d(vel, axis=1, size=5, mode="constant", origin=0)
    h = feet[..., 1]
    contact = (h[:, :-1] < 0.05) & (h[:, 1:] < 0.05)
    skating = (contact & (vel > 0.5) & (avg > 0.5)).any(axis=-1)
    low = joints[..., 1].min(axis=-1)  # [B, T]
    d = np.linalg.norm(joints[:, :, 10] - joints[:, :, 11], axis=-1)
    return {
        "skate_ratio": skating.mean(axis=1),
        "float_m": np.where(low > 0.05, low, 0).sum(axis=1),
        "penetrate_m": np.where(low < 0, -low, 0).sum(axis=1),
        "clip_m": np.where(d < 0.05, d, 0).sum(axis=1),
    }


def median_time(f, iters):
    times = []
    for _ in range(iters):
        t0 = time.perf_counter()
        out = f()
        times.append(time.perf_counter() - t0)
    return float(np.median(times)), out


def main():
    data = np.load(sys.argv[1]).astype(np.float32)
    iters = int(sys.argv[2])
    t_rec, joints = median_time(lambda: recover_from_ric(data), iters)
    t_met, m = median_time(lambda: metrics(joints), iters)
    print(json.dumps({
        "numpy": np.__version__,
        "recover_s": t_rec,
        "metrics_s": t_met,
        "mean": {k: float(v.mean()) for k, v in m.items()},
    }))


if __name__ == "__main__":
    main()
