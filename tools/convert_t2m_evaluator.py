#!/usr/bin/env python3
"""Convert the official T2M text-motion matching evaluator into a ReinDiffuse evaluator folder.

Inputs (from the T2M / MDM downloads, not available in this repository):
  --checkpoint  t2m/text_mot_match/model/finest.tar   (torch.save dict with 'movement_encoder',
                'text_encoder', 'motion_encoder' state dicts, plus optimiser state and 'epoch')
  --mean/--std  the evaluator's normalisation statistics (MDM: dataset/t2m_mean.npy, t2m_std.npy;
                T2M: checkpoints/t2m/Comp_v6_KLD01/meta/mean.npy, std.npy)
  --glove       the GloVe folder holding our_vab_data.npy, our_vab_words.pkl, our_vab_idx.pkl
  --dataset     t2m (263-d, default) or kit (251-d)

Output folder (what `reindiffuse evaluate --evaluator DIR` reads):
  model.safetensors   movement_encoder.* / text_encoder.* / motion_encoder.* (reference names)
  config.json         sizes (dim_word 300, GloVe word vectors)
  mean.npy, std.npy   float32 [dim_pose]
  glove/our_vab_data.npy, glove/our_vab_idx.json   (word -> row; the pickle is not read in Rust)

Needs: torch, numpy, safetensors (pip install torch safetensors numpy).
"""
import argparse
import json
import os
import pickle
import shutil

import numpy as np


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", required=True)
    ap.add_argument("--mean", required=True)
    ap.add_argument("--std", required=True)
    ap.add_argument("--glove", required=True)
    ap.add_argument("--dataset", default="t2m", choices=["t2m", "kit"])
    ap.add_argument("--out", required=True)
    args = ap.parse_args()

    import torch
    from safetensors.torch import save_file

    ckpt = torch.load(args.checkpoint, map_location="cpu", weights_only=False)
    tensors = {}
    for part in ("movement_encoder", "text_encoder", "motion_encoder"):
        if part not in ckpt:
            raise SystemExit(f"{args.checkpoint}: no '{part}' state dict (keys: {list(ckpt)})")
        for name, t in ckpt[part].items():
            tensors[f"{part}.{name}"] = t.detach().float().contiguous()
    os.makedirs(os.path.join(args.out, "glove"), exist_ok=True)
    save_file(tensors, os.path.join(args.out, "model.safetensors"))

    dim_pose = 263 if args.dataset == "t2m" else 251
    for name, src in (("mean.npy", args.mean), ("std.npy", args.std)):
        a = np.load(src).astype(np.float32)
        if a.shape != (dim_pose,):
            raise SystemExit(f"{src}: shape {a.shape}, expected ({dim_pose},)")
        np.save(os.path.join(args.out, name), a)

    shutil.copyfile(os.path.join(args.glove, "our_vab_data.npy"), os.path.join(args.out, "glove", "our_vab_data.npy"))
    with open(os.path.join(args.glove, "our_vab_idx.pkl"), "rb") as f:
        word2idx = pickle.load(f)
    with open(os.path.join(args.out, "glove", "our_vab_idx.json"), "w") as f:
        json.dump({str(w): int(i) for w, i in word2idx.items()}, f)

    word_dim = int(np.load(os.path.join(args.glove, "our_vab_data.npy"), mmap_mode="r").shape[1])
    config = {
        "dim_pose": dim_pose,
        "dim_movement_enc_hidden": 512,
        "dim_movement_latent": 512,
        "dim_word": word_dim,
        "dim_pos_ohot": 15,
        "dim_text_hidden": 512,
        "dim_motion_hidden": 1024,
        "dim_coemb_hidden": 512,
        "unit_length": 4,
        "max_text_len": 20,
        "max_motion_length": 196,
        "word_vectors": {"kind": "glove", "dir": "glove", "prefix": "our_vab"},
    }
    with open(os.path.join(args.out, "config.json"), "w") as f:
        json.dump(config, f, indent=2)
    print(f"wrote {len(tensors)} tensors (epoch {ckpt.get('epoch')}) to {args.out}")


if __name__ == "__main__":
    main()
