#!/usr/bin/env python3
"""PyTorch-eager anchor for examples/bench_mdm.rs: the same MDM trans_enc (nn.TransformerEncoder,
post-norm, GELU), the same training step (batch 64, 196 frames, masked x0 MSE, AdamW) and the same
50-step CFG sampling (cond + uncond as one batch). Usage:
    python3 tools/bench_mdm_torch.py small|mdm [--threads 2] [--reps 3] [--skip-b32]
Needs torch (not a test dependency; see docs/benchmarks-mdm.md)."""
import argparse
import math
import resource
import time

import torch
from torch import nn

CONFIGS = {
    "small": dict(latent_dim=64, ff_size=128, num_layers=3, text_dim=384, steps=100, attention_dropout=0.0),
    "mdm": dict(latent_dim=512, ff_size=1024, num_layers=8, text_dim=512, steps=1000, attention_dropout=0.1),
}


class Mdm(nn.Module):
    def __init__(self, d, ff, layers, text_dim, feats=263, heads=4, dropout=0.1, max_len=5000, attention_dropout=0.1):
        super().__init__()
        pos = torch.arange(max_len).float()[:, None]
        div = torch.exp(torch.arange(0, d, 2).float() * (-math.log(10000.0) / d))
        pe = torch.zeros(max_len, d)
        pe[:, 0::2], pe[:, 1::2] = torch.sin(pos * div), torch.cos(pos * div)
        self.register_buffer("pe", pe)
        self.inp = nn.Linear(feats, d)
        self.time = nn.Sequential(nn.Linear(d, d), nn.SiLU(), nn.Linear(d, d))
        self.text = nn.Linear(text_dim, d)
        layer = nn.TransformerEncoderLayer(d, heads, ff, dropout, activation="gelu", batch_first=True)
        self.enc = nn.TransformerEncoder(layer, layers, enable_nested_tensor=False)
        for l in self.enc.layers:  # the Rust Config's attention_dropout (0 in small: fused attention)
            l.self_attn.dropout = attention_dropout
        self.out = nn.Linear(d, feats)
        self.drop = nn.Dropout(dropout)

    def forward(self, x, t, text, pad=None):  # x [B, T, F], pad [B, T] True = padding
        emb = self.time(self.pe[t]) + self.text(text)
        seq = torch.cat([emb[:, None], self.inp(x)], 1)
        seq = self.drop(seq + self.pe[: seq.shape[1]][None])
        kpm = None if pad is None else torch.cat([torch.zeros_like(pad[:, :1]), pad], 1)
        return self.out(self.enc(seq, src_key_padding_mask=kpm)[:, 1:])


def cosine(n):
    f = lambda t: math.cos((t + 0.008) / 1.008 * math.pi / 2) ** 2
    return torch.tensor([min(1 - f((i + 1) / n) / f(i / n), 0.999) for i in range(n)], dtype=torch.float64)


def respaced(n, k):
    ac = torch.cumprod(1 - cosine(n), 0)
    idx = sorted({round(i * (n - 1) / (k - 1)) for i in range(k)}) if k < n else list(range(n))
    last, betas = 1.0, []
    for i in idx:
        betas.append(1 - ac[i].item() / last)
        last = ac[i].item()
    return torch.tensor(betas, dtype=torch.float64), torch.tensor(idx)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("config", choices=CONFIGS)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--reps", type=int, default=3)
    p.add_argument("--skip-b32", action="store_true")
    p.add_argument("--train-batch", type=int, default=64)
    p.add_argument("--skip-sample", action="store_true")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    c = CONFIGS[a.config]
    torch.manual_seed(0)
    m = Mdm(c["latent_dim"], c["ff_size"], c["num_layers"], c["text_dim"], attention_dropout=c["attention_dropout"])
    n_par = sum(p.numel() for p in m.parameters())
    print(f"config {a.config}: {n_par} parameters, torch {torch.__version__}, threads {torch.get_num_threads()}")
    B, T, F = a.train_batch, 196, 263
    ac = torch.cumprod(1 - cosine(c["steps"]), 0)
    x0 = torch.randn(B, T, F)
    text = torch.randn(B, c["text_dim"])
    pad = torch.zeros(B, T, dtype=torch.bool)
    opt = torch.optim.AdamW(m.parameters(), lr=1e-4, weight_decay=0.0)
    m.train()

    def step():
        t = torch.randint(0, c["steps"], (B,))
        noise = torch.randn_like(x0)
        s = ac[t].float()[:, None, None]
        xt = s.sqrt() * x0 + (1 - s).sqrt() * noise
        keep = torch.bernoulli(torch.full((B, 1), 0.9))
        pred = m(xt, t, text * keep, pad)
        mask = (~pad).float()[..., None]
        loss = (((pred - x0) ** 2) * mask).sum((1, 2)) / (mask.sum((1, 2)) * F)
        opt.zero_grad()
        loss.mean().backward()
        opt.step()

    step()
    t0 = time.perf_counter()
    for _ in range(a.reps):
        step()
    print(f"train step (B={B}, T=196, fwd+bwd+AdamW): {(time.perf_counter() - t0) * 1e3 / a.reps:.1f} ms")

    m.eval()
    betas, tmap = respaced(c["steps"], min(50, c["steps"]))
    acs = torch.cumprod(1 - betas, 0)
    prev = torch.cat([torch.ones(1, dtype=torch.float64), acs[:-1]])
    pv = betas * (1 - prev) / (1 - acs)
    plv = torch.log(torch.cat([pv[1:2], pv[1:]]))
    c1, c2 = betas * prev.sqrt() / (1 - acs), (1 - prev) * (1 - betas).sqrt() / (1 - acs)
    for bs in ([] if a.skip_sample else [1] if a.skip_b32 else [1, 32]):
        txt = torch.randn(bs, c["text_dim"])
        txt2 = torch.cat([txt, torch.zeros_like(txt)])
        pad2 = torch.zeros(2 * bs, T, dtype=torch.bool)

        @torch.no_grad()
        def run():
            g = torch.Generator().manual_seed(1)
            x = torch.randn(bs, T, F, generator=g)
            for i in reversed(range(len(betas))):
                tm = torch.full((2 * bs,), int(tmap[i]))
                out = m(torch.cat([x, x]), tm, txt2, pad2)
                cond, unc = out[:bs], out[bs:]
                x0p = unc + 2.5 * (cond - unc)
                mean = c1[i].float() * x0p + c2[i].float() * x
                x = mean + (math.exp(0.5 * plv[i].item()) * torch.randn(x.shape, generator=g) if i > 0 else 0)
            return x

        run()
        n = max(1, a.reps)
        t0 = time.perf_counter()
        for _ in range(n):
            run()
        print(f"sample 50 steps (B={bs}, T=196, CFG 2.5): {(time.perf_counter() - t0) / n:.3f} s")
    print(f"peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
