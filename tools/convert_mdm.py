#!/usr/bin/env python3
"""Convert an official MDM checkpoint (GuyTevet/motion-diffusion-model) into a ReinDiffuse-RS
checkpoint folder that `reindiffuse generate --checkpoint DIR` loads.

    python3 tools/convert_mdm.py save/humanml_trans_enc_512/model000475000.pt OUT_DIR \
        --mean dataset/HumanML3D/Mean.npy --std dataset/HumanML3D/Std.npy

Reads the `.pt` state dict (needs `torch`) and the `args.json` next to it; writes
  OUT_DIR/model.safetensors  the state dict without the frozen CLIP tower (`clip_model.*`), float32,
                             names unchanged (they are the names `src/model` registers);
  OUT_DIR/config.json        sizes from args.json (latent_dim, layers, heads, cond_mask_prob,
                             diffusion_steps, lambdas), text_encoder "clip";
  OUT_DIR/Mean.npy, Std.npy  copies of the dataset statistics MDM was trained with (required by
                             `generate`; HumanML3D's are in the MDM repo's dataset/ folder).
The CLIP text tower is loaded separately from a Hugging Face openai/clip-vit-base-patch32 folder:
set REINDIFFUSE_CLIP=/path/to/clip-vit-base-patch32 (or edit text_encoder to "clip:/path").
Only the `trans_enc` architecture with text conditioning is supported.
"""
import argparse
import json
import os
import shutil
import struct
import sys
import tempfile

import numpy as np


def write_safetensors(tensors, path):
    """Minimal safetensors writer (little-endian, F32/I64), so the `safetensors` package is optional."""
    header, blobs, offset = {}, [], 0
    for name in sorted(tensors):
        a = np.ascontiguousarray(tensors[name])
        dtype = {np.dtype("float32"): "F32", np.dtype("int64"): "I64"}[a.dtype]
        b = a.astype(a.dtype.newbyteorder("<"), copy=False).tobytes()
        header[name] = {"dtype": dtype, "shape": list(a.shape), "data_offsets": [offset, offset + len(b)]}
        blobs.append(b)
        offset += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("checkpoint", help="official MDM model*.pt")
    p.add_argument("out", help="output folder")
    p.add_argument("--args", help="args.json (default: next to the checkpoint)")
    p.add_argument("--mean", help="Mean.npy the model was trained with")
    p.add_argument("--std", help="Std.npy the model was trained with")
    a = p.parse_args()

    import torch  # only needed to unpickle the official checkpoint

    args_path = a.args or os.path.join(os.path.dirname(os.path.abspath(a.checkpoint)), "args.json")
    with open(args_path) as f:
        margs = json.load(f)
    if margs.get("arch", "trans_enc") != "trans_enc":
        sys.exit(f"{args_path}: arch {margs.get('arch')!r} is not supported (only trans_enc)")
    sd = torch.load(a.checkpoint, map_location="cpu")
    if isinstance(sd, dict) and "model" in sd and not any(k.startswith("seqTransEncoder") for k in sd):
        sd = sd["model"]  # newer MDM checkpoints wrap the state dict
    kept = {k: v.detach().float().numpy() if v.is_floating_point() else v.detach().numpy()
            for k, v in sd.items() if not k.startswith("clip_model.")}
    if "embed_text.weight" not in kept:
        sys.exit(f"{a.checkpoint}: no embed_text (not a text-conditioned MDM)")
    latent = kept["input_process.poseEmbedding.weight"].shape[0]
    feats = kept["input_process.poseEmbedding.weight"].shape[1]
    layers = len({k.split(".")[2] for k in kept if k.startswith("seqTransEncoder.layers.")})
    cfg = {
        "latent_dim": int(latent),
        "ff_size": int(kept["seqTransEncoder.layers.0.linear1.weight"].shape[0]),
        "num_layers": int(layers),
        "num_heads": 4,
        "text_dim": int(kept["embed_text.weight"].shape[1]),
        "dropout": float(margs.get("dropout", 0.1)),
        "activation": "gelu",
        "arch": "trans_enc",
        "njoints": int(feats),
        "nfeats": 1,
        "cond_mask_prob": float(margs.get("cond_mask_prob", 0.1)),
        "max_len": int(kept["sequence_pos_encoder.pe"].shape[0]),
        "mask_frames": bool(margs.get("mask_frames", False)),
        "diffusion_steps": int(margs.get("diffusion_steps", 1000)),
        "text_encoder": "clip",
        "lambda_rcxyz": float(margs.get("lambda_rcxyz", 0.0)),
        "lambda_vel": float(margs.get("lambda_vel", 0.0)),
        "lambda_fc": float(margs.get("lambda_fc", 0.0)),
        "guidance_param": float(margs.get("guidance_param", 2.5)),
    }
    if margs.get("noise_schedule", "cosine") != "cosine":
        sys.exit(f"{args_path}: noise_schedule {margs.get('noise_schedule')!r} is not supported (only cosine)")
    parent = os.path.dirname(os.path.abspath(a.out))
    tmp = tempfile.mkdtemp(prefix=".convert_mdm.", dir=parent)
    try:
        write_safetensors(kept, os.path.join(tmp, "model.safetensors"))
        with open(os.path.join(tmp, "config.json"), "w") as f:
            json.dump(cfg, f, indent=1)
        for src, name in ((a.mean, "Mean.npy"), (a.std, "Std.npy")):
            if src:
                shutil.copyfile(src, os.path.join(tmp, name))
            else:
                print(f"warning: no --{name[:-4].lower()} given; copy the training {name} into {a.out}", file=sys.stderr)
        if os.path.exists(a.out):
            shutil.rmtree(a.out)
        os.rename(tmp, a.out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    print(f"wrote {a.out}: {len(kept)} tensors, config {cfg}")


if __name__ == "__main__":
    main()
