#!/usr/bin/env python3
"""Seed-level intervals of a `reindiffuse evaluate` JSON: the unit is the fine-tuning seed.

`tools/pool_seeds.py` pools every (fine-tuning seed, sampling repetition) value as one of N
independent runs. The repetitions of one seed share its weights, so they are not independent
draws of what the recipe gives; here each seed's repetitions are averaged first (the row's mean)
and the interval is a Student-t 95 % interval over the n seed means (sample std, t quantile for
n - 1 degrees of freedom). Rows whose names differ only in a `_s<N>` suffix are one recipe.
A recipe with one seed (the pretrained model: one pre-training run) has no seed-level interval;
its row keeps the interval over its sampling repetitions, marked "reps".

usage: seed_intervals.py EVAL.json [NAME=TEXT ...]
Prints a Markdown table (the columns of pool_seeds.py) to stdout.
"""
import json
import math
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pool_seeds import METRICS, T975, metric, pool  # noqa: E402


def seed_level(rows, key):
    """Mean over the seeds' means and the t-interval's half-width over them (n seeds)."""
    means = [metric(r, key)["mean"] for r in rows]
    n = len(means)
    mean = sum(means) / n
    if n < 2:
        return mean, float("nan"), n
    var = sum((m - mean) ** 2 for m in means) / (n - 1)
    return mean, T975[n - 2] * math.sqrt(var / n), n


def main():
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    data = json.load(open(sys.argv[1]))
    labels = dict(a.split("=", 1) for a in sys.argv[2:] if "=" in a)
    groups = {}
    for r in data["rows"]:
        groups.setdefault(re.sub(r"_s\d+$", "", r["name"]), []).append(r)
    print(f"Guidance {data.get('guidance')}; mean ± 95 % interval over n fine-tuning seeds "
          "(each seed's sampling repetitions averaged; Student t, n - 1 degrees of freedom); "
          "a row of one seed: over its sampling repetitions (reps).")
    print()
    print("| Method | n | " + " | ".join(h for _, h, _ in METRICS) + " |")
    print("|---|---|" + "---|" * len(METRICS))
    for base, rows in groups.items():
        cells = []
        if len(rows) > 1:
            unit = f"{len(rows)} seeds"
            for key, _, d in METRICS:
                m, ci, _ = seed_level(rows, key)
                cells.append(f"{m:.{d}f} ± {ci:.{d}f}")
        else:
            unit = f"{rows[0]['reps']} reps"
            for key, _, d in METRICS:
                m, ci, _ = pool(rows, key)
                cells.append(f"{m:.{d}f} ± {ci:.{d}f}")
        print(f"| {labels.get(base, base)} | {unit} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
