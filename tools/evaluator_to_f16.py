#!/usr/bin/env python3
"""Rewrite an evaluator folder's model.safetensors with float16 weights (half the size).

`Evaluator::load_weights` converts every tensor to float32 on load, so the copy loads unchanged.
Usage: tools/evaluator_to_f16.py SRC_DIR DST_DIR   (copies config.json, mean.npy, std.npy too)
Needs only numpy (the safetensors layout is an 8-byte header length, a JSON header, raw bytes).
"""
import json, shutil, struct, sys
from pathlib import Path
import numpy as np


def main(src: Path, dst: Path) -> None:
    raw = (src / "model.safetensors").read_bytes()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    body = raw[8 + n :]
    out_header, chunks, off = {}, [], 0
    for name, info in sorted(header.items()):
        if name == "__metadata__":
            continue
        assert info["dtype"] == "F32", f"{name}: expected F32, got {info['dtype']}"
        a, b = info["data_offsets"]
        x = np.frombuffer(body[a:b], dtype="<f4").astype("<f2")
        data = x.tobytes()
        out_header[name] = {"dtype": "F16", "shape": info["shape"], "data_offsets": [off, off + len(data)]}
        chunks.append(data)
        off += len(data)
    h = json.dumps(out_header, separators=(",", ":")).encode()
    h += b" " * (-len(h) % 8)
    dst.mkdir(parents=True, exist_ok=True)
    tmp = dst / "model.tmp.safetensors"
    tmp.write_bytes(struct.pack("<Q", len(h)) + h + b"".join(chunks))
    tmp.rename(dst / "model.safetensors")
    for f in ["config.json", "mean.npy", "std.npy", "train_report.json"]:
        if (src / f).exists():
            shutil.copyfile(src / f, dst / f)


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(Path(sys.argv[1]), Path(sys.argv[2]))
