#!/usr/bin/env python3
"""The quality-vs-steps curve from `reindiffuse evaluate` JSONs, one per (sampler, steps).

Each EVAL.json is one `evaluate` run of one model (`--sampler S --steps N`; its `sampling` entry
names them). Its model row is one curve point, with the interval of that row (over its sampling
repetitions). REF.json (models/default/metrics.json) gives the ancestral 50-step point (its row REF_ROW_s0, the
shipped seed, when no EVAL.json is that point) and the band a point must stay in: the
50-step model's seed-level 95 % interval (tools/seed_intervals.py, rows `NAME_s<k>`), one per
model-card metric. A point is "in band" when every metric's mean is inside it (FID, skate, float,
penetrate and clip may also be below it, R-precision above: better is never out of band).

usage: steps_curve.py REF.json REF_ROW OUT.md EVAL.json [EVAL.json ...]
Writes OUT.md (the table) and OUT.json (the points as `evaluate` rows named "SAMPLER N", which
`reindiffuse chart OUT.json -o OUT.png` draws).
"""
import json
import os
import re
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pool_seeds import METRICS, metric  # noqa: E402
from seed_intervals import seed_level  # noqa: E402

# Which way is better, per metric key of pool_seeds.METRICS.
HIGHER_IS_BETTER = {"r3"}


def band(ref, row_base):
    """Seed-level (low, high) per metric of the rows `row_base_s<k>` of an evaluate JSON."""
    rows = [r for r in ref["rows"] if re.sub(r"_s\d+$", "", r["name"]) == row_base]
    if len(rows) < 2:
        sys.exit(f"{row_base}: need 2 or more seed rows (`{row_base}_s<k>`) for a seed-level band")
    out = {}
    for key, _, _ in METRICS:
        m, ci, _ = seed_level(rows, key)
        out[key] = (m - ci, m + ci)
    return out, len(rows)


def in_band(key, value, lo_hi, digits):
    """Inside or better than the band, to the table's precision (clip is 0.000 - 0.000)."""
    lo, hi = lo_hi
    tol = 0.5 * 10 ** -digits
    return value >= lo - tol if key in HIGHER_IS_BETTER else value <= hi + tol


def main():
    if len(sys.argv) < 5:
        sys.exit(__doc__)
    ref = json.load(open(sys.argv[1]))
    limits, n_seeds = band(ref, sys.argv[2])
    out_md = sys.argv[3]
    points = []
    for path in sys.argv[4:]:
        data = json.load(open(path))
        rows = [r for r in data["rows"] if r["name"] != "Real"]
        if len(rows) != 1 or len(data.get("sampling", [])) != 1:
            sys.exit(f"{path}: expected one model row with its `sampling` entry")
        s = data["sampling"][0]
        row = dict(rows[0], name=f"{s['sampler']} {s['steps']}")
        points.append((s["sampler"], s["steps"], row, data.get("guidance")))
    # MDM's 50-step chain: the shipped seed's row of REF.json unless it was rerun here.
    if not any(p[0] == "ancestral" and p[1] == 50 for p in points):
        ref_row = next(r for r in ref["rows"] if r["name"] == f"{sys.argv[2]}_s0")
        points.append(("ancestral", 50, dict(ref_row, name="ancestral 50"), ref.get("guidance")))
    order = {"ancestral": 0, "ddim": 1, "dpmpp2m": 2}
    points.sort(key=lambda p: (order.get(p[0], 9), -p[1]))
    head = "| Sampler | Steps | " + " | ".join(h for _, h, _ in METRICS)
    lines = [
        f"Guidance {points[0][3]}; mean ± 95 % interval over each point's sampling repetitions "
        f"(N); band: the 50-step model's seed-level 95 % interval ({n_seeds} fine-tuning seeds, "
        f"{os.path.basename(sys.argv[1])}); * a metric outside it on the worse side.",
        "",
        head + " | sampling s / rep | in band |",
        "|---|---|" + "---|" * len(METRICS) + "---|---|",
    ]
    band_cells = " | ".join(
        f"{limits[k][0]:.{d}f} - {limits[k][1]:.{d}f}" for k, _, d in METRICS)
    lines.insert(4, f"| band (50 steps, ancestral) | | {band_cells} | | |")
    for sampler, steps, row, _ in points:
        cells, ok = [], True
        for key, _, d in METRICS:
            m = metric(row, key)
            good = in_band(key, m["mean"], limits[key], d)
            ok &= good
            cells.append(f"{m['mean']:.{d}f} ± {m['ci95']:.{d}f}" + ("" if good else " *"))
        per_rep = row["timing"]["sampling_s"] / max(row["reps"], 1)
        lines.append(f"| {sampler} | {steps} | " + " | ".join(cells)
                     + f" | {per_rep:.1f} | {'yes' if ok else 'no'} |")
    text = "\n".join(lines) + "\n"
    open(out_md, "w").write(text)
    print(text, end="")
    stem = os.path.splitext(out_md)[0]
    table = {"guidance": points[0][3], "rows": [p[2] for p in points]}
    open(stem + ".json", "w").write(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
