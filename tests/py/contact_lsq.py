"""Independent reference for the dynamics check's contact problem (tests/robot_dynamics.rs):
the same least-squares problem with the friction cone replaced by linear pyramids, solved with
scipy.optimize.lsq_linear. Each point's force is a non-negative combination of K edge vectors
(mu cos t, mu sin t, 1) scaled by s: s = 1 gives the pyramid inscribed in the cone, s =
1 / cos(pi / K) the circumscribed one, so the cone's optimum lies between the two. Reads JSON on
stdin: {"edges": K, "problems": [{"wrench": [6], "com": [3], "points": [[3]...], "mu": mu,
"force_scale": m g, "length_scale": L}]} and writes, per problem, the dimensionless residual
norm ||D (W - sum G_i f_i)|| for the inscribed and circumscribed pyramids."""
import json
import sys

import numpy as np
from scipy.optimize import lsq_linear


def residual(p, k, widen):
    w = np.asarray(p["wrench"], float)
    com = np.asarray(p["com"], float)
    fs, ls, mu = p["force_scale"], p["length_scale"], p["mu"] * widen
    d = np.array([1 / fs] * 3 + [1 / (fs * ls)] * 3)
    cols = []
    for pt in p["points"]:
        r = np.asarray(pt, float) - com
        for t in np.arange(k) * 2 * np.pi / k:
            e = np.array([mu * np.cos(t), mu * np.sin(t), 1.0])
            cols.append(np.concatenate([e, np.cross(r, e)]) * fs)
    if not cols:
        return float(np.linalg.norm(d * w))
    g = d[:, None] * np.array(cols).T
    sol = lsq_linear(g, d * w, bounds=(0, np.inf), method="bvls", tol=1e-14)
    return float(np.linalg.norm(d * w - g @ sol.x))


def main():
    req = json.load(sys.stdin)
    k = req["edges"]
    out = [
        {"inscribed": residual(p, k, 1.0), "circumscribed": residual(p, k, 1 / np.cos(np.pi / k))}
        for p in req["problems"]
    ]
    json.dump(out, sys.stdout)


if __name__ == "__main__":
    main()
