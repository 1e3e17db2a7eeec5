#!/usr/bin/env python3
"""Pools the rows of a `reindiffuse evaluate` JSON over fine-tuning seeds.

Rows whose model names differ only in a `_s<N>` suffix (`rg_s0`, `rg_s1`) are one method run with
several fine-tuning seeds; each row holds the mean and 95 % half-width over its sampling
repetitions (MDM's convention: population std, 1.96 std / sqrt(reps)). From those the per-rep sums
are exact, so the pooled row is the mean over all (fine-tuning seed, sampling seed) values with a
Student-t 95 % interval (sample std, t quantile for N-1 degrees of freedom: conservative for small
N). Rows without a suffix are pooled over their repetitions the same way.

usage: pool_seeds.py EVAL.json[,EVAL2.json...] OUT.md [NAME=TEXT ...]
Several comma-separated JSON files (evaluations of one protocol run in parallel) are read as one:
their rows in order, the `Real` row once. Writes OUT.md and OUT.json, the pooled rows in
`evaluate`'s JSON layout (`reps` = N; a metric of N = 1 has no interval: ci95 0), which
`reindiffuse chart OUT.json -o OUT.png` draws.
"""
import json
import math
import re
import sys

# t_{0.975, df} for df = 1..30 (beyond: 1.96).
T975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179,
        2.160, 2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064,
        2.060, 2.056, 2.052, 2.048, 2.045, 2.042]
METRICS = [("fid", "FID ↓", 3), ("r3", "R-Precision (top-3) ↑", 3), ("skate_ratio", "Skate ratio ↓", 3),
           ("float_m", "Float ↓", 3), ("penetrate_m", "Penetrate ↓", 3), ("clip_m", "Clip ↓", 3)]


def metric(row, key):
    return row["r_precision"][int(key[1]) - 1] if key in ("r1", "r2", "r3") else row[key]


def pool(rows, key):
    n_tot, s1, s2 = 0, 0.0, 0.0
    for r in rows:
        m = metric(r, key)
        n = r["reps"]
        var = (m["ci95"] * math.sqrt(n) / 1.96) ** 2 if n > 0 else 0.0
        n_tot += n
        s1 += n * m["mean"]
        s2 += n * (var + m["mean"] ** 2)
    mean = s1 / n_tot
    if n_tot < 2:
        return mean, float("nan"), n_tot
    svar = max(s2 - n_tot * mean * mean, 0.0) / (n_tot - 1)
    t = T975[n_tot - 2] if n_tot - 1 <= len(T975) else 1.96
    return mean, t * math.sqrt(svar / n_tot), n_tot


def main():
    if len(sys.argv) < 3:
        sys.exit(__doc__)
    files = [json.load(open(f)) for f in sys.argv[1].split(",")]
    data = files[0]
    if len({f.get("guidance") for f in files}) != 1:
        sys.exit("pool_seeds.py: the files were evaluated at different guidance scales")
    seen = set()
    data["rows"] = [r for f in files for r in f["rows"]
                    if not (r["name"] in seen or seen.add(r["name"]))]
    labels = dict(a.split("=", 1) for a in sys.argv[3:] if "=" in a)
    groups = {}
    for r in data["rows"]:
        base = re.sub(r"_s\d+$", "", r["name"])
        groups.setdefault(base, []).append(r)
    out = [f"Guidance {data.get('guidance')}; mean ± 95 % interval over N = fine-tuning seeds x "
           f"sampling repetitions (Student t); `reindiffuse evaluate` rows pooled by tools/pool_seeds.py.",
           "", "| Method | N | " + " | ".join(h for _, h, _ in METRICS) + " |",
           "|---|---|" + "---|" * len(METRICS)]
    pooled = []
    for base, rows in groups.items():
        cells = []
        n = 0
        row = {"name": labels.get(base, base)}
        for key in ("fid", "r1", "r2", "r3", "skate_ratio", "float_m", "penetrate_m", "clip_m"):
            m, ci, n = pool(rows, key)
            row[key] = {"mean": m, "ci95": 0.0 if math.isnan(ci) else ci}
        for key, _, d in METRICS:
            m, ci = row[key]["mean"], row[key]["ci95"]
            cells.append(f"{m:.{d}f}" if n < 2 else f"{m:.{d}f} ± {ci:.{d}f}")
        row["r_precision"] = [row.pop(k) for k in ("r1", "r2", "r3")]
        row["reps"] = n
        pooled.append(row)
        out.append(f"| {row['name']} | {n} | " + " | ".join(cells) + " |")
    open(sys.argv[2], "w").write("\n".join(out) + "\n")
    stem = sys.argv[2][:-3] if sys.argv[2].endswith(".md") else sys.argv[2]
    json.dump({"guidance": data.get("guidance"), "test_motions": data.get("test_motions"),
               "pooled_from": sys.argv[1].split(","), "rows": pooled},
              open(stem + ".json", "w"), indent=2)
    print("\n".join(out))


if __name__ == "__main__":
    main()
