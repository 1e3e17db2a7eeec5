#!/usr/bin/env python3
"""PyTorch-eager anchor for examples/bench_ppo.rs: one ReinDiffuse PPO step
(`rl::trainer::ReinDiffuse::train_step`) on the MDM of tools/bench_mdm_torch.py. Usage:
    python3 tools/bench_ppo_torch.py small|mdm [--threads 1] [--reps 5] [--data DIR] [--profile]
Prints min/median seconds per step, steps/s (from the min) and the peak RSS (ru_maxrss).

The step, as in the Rust trainer (paper defaults: batch 32, 196 frames, 4 inner epochs, sigma 0.15,
gamma 0.2, lambda 0.4, AdamW lr 1e-7 wd 0.01, grad-norm clip 1.0, frozen behaviour policy, no
dropout in either policy): q_sample; behaviour forward under no_grad; actions a = mu + sigma v and
their per-frame Gaussian log-probs; frame rewards on the joints of the de-normalised actions; then
4 x (RL forward, PPO clipped loss + 0.4 L_simple, backward, clip, AdamW). Data are random of the
same shapes: x0 ~ N(0, 1) on valid frames, zero padding, random 384-d text embeddings (the Rust
bench looks MiniLM embeddings up from a warmed cache, so neither side pays for a text encoder).
With --data (a HumanML3D-layout folder) the batch lengths are drawn like `sample_batch` draws them
(uniform over the train split's samples of 40..199 frames, cropped to 196) and Mean/Std come from
it; without, every frame is valid and Mean/Std are 0/1.

`mdm` uses text_dim 384 (MiniLM) like the Rust bench, which has no CLIP weights. Needs torch (not a
test dependency; see docs/benchmarks-ppo.md)."""
import argparse
import copy
import math
import os
import resource
import statistics
import sys
import time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_mdm_torch import CONFIGS, Mdm, cosine  # noqa: E402  same model as the MDM anchor

FEET = [7, 10, 8, 11]  # T2M.feet(): left ankle, left toe, right ankle, right toe
LEFT_TOE, RIGHT_TOE = 10, 11  # skel.left_foot[1], skel.right_foot[1]
CONTACT_HEIGHT_M = CLIP_DISTANCE_M = 0.05  # eval::physical


# --- HumanML3D common/quaternion.py and motion_process.py (mirrored by motion::quaternion and
# --- motion::recover); ported as written there.
def qinv(q):
    mask = torch.ones_like(q)
    mask[..., 1:] = -mask[..., 1:]
    return q * mask


def qrot(q, v):
    shape = list(v.shape)
    q = q.contiguous().view(-1, 4)
    v = v.contiguous().view(-1, 3)
    qvec = q[:, 1:]
    uv = torch.cross(qvec, v, dim=1)
    uuv = torch.cross(qvec, uv, dim=1)
    return (v + 2 * (q[:, :1] * uv + uuv)).view(shape)


def recover_root_rot_pos(data):  # motion::recover::recover_root_rot_pos
    rot_vel = data[..., 0]
    ang = torch.zeros_like(rot_vel)
    ang[..., 1:] = rot_vel[..., :-1]
    ang = torch.cumsum(ang, dim=-1)
    quat = torch.zeros(data.shape[:-1] + (4,), dtype=data.dtype)
    quat[..., 0] = torch.cos(ang)
    quat[..., 2] = torch.sin(ang)
    pos = torch.zeros(data.shape[:-1] + (3,), dtype=data.dtype)
    pos[..., 1:, [0, 2]] = data[..., :-1, 1:3]
    pos = qrot(qinv(quat), pos)
    pos = torch.cumsum(pos, dim=-2)
    pos[..., 1] = data[..., 3]
    return quat, pos


def recover_from_ric(data, joints_num=22):  # motion::recover::recover_from_ric
    quat, root = recover_root_rot_pos(data)
    p = data[..., 4:(joints_num - 1) * 3 + 4]
    p = p.view(p.shape[:-1] + (-1, 3))
    p = qrot(qinv(quat[..., None, :]).expand(p.shape[:-1] + (4,)), p)
    p[..., 0] += root[..., 0:1]
    p[..., 2] += root[..., 2:3]
    return torch.cat([root.unsqueeze(-2), p], dim=-2)


def frame_rewards(joints, mask):  # rl::rewards::frame_rewards (default RewardConfig: weights 1,
    # height contacts, ground 0)
    b, t = joints.shape[:2]
    y = joints[..., 1]
    foot = joints[:, :, FEET]  # [B, T, 4, 3]
    contact = (foot[..., 1] < CONTACT_HEIGHT_M).float()
    both = contact[:, 1:] * contact[:, :-1]
    disp = (foot[:, 1:] - foot[:, :-1]) * both[..., None]
    slide = torch.cat([torch.zeros(b, 1), disp.square().sum((-1, -2)).sqrt()], 1)
    sliding = torch.exp(-slide)
    lowest = y.amin(-1)
    floating = torch.exp(-lowest.clamp_min(0.0))
    penetration = torch.exp(-(-lowest).clamp_min(0.0))
    dist = (joints[:, :, LEFT_TOE] - joints[:, :, RIGHT_TOE]).square().sum(-1).sqrt()
    clipping = torch.exp(-(CLIP_DISTANCE_M - dist).clamp_min(0.0))
    parts = [r * mask for r in (sliding, floating, penetration, clipping)]
    total = parts[0] + parts[1] + parts[2] + parts[3]
    return parts + [total]


def frame_log_prob(a, mu, mask, sigma):  # rl::policy::GaussianPolicy::frame_log_prob
    f = a.shape[-1]
    z = (a - mu) / sigma
    norm = f * (math.log(sigma) + 0.5 * math.log(2 * math.pi))
    return (z.square().sum(-1) * -0.5 - norm) * mask


def ppo_clip_loss(logp, logp_b, reward, mask, gamma):  # rl::ppo::ppo_clip_loss (with its stats)
    n = mask.sum().clamp_min(1.0)
    log_ratio = logp - logp_b
    ratio = log_ratio.exp()
    surrogate = torch.minimum(ratio * reward, ratio.clamp(1 - gamma, 1 + gamma) * reward)
    loss = -(surrogate * mask).sum() / n
    with torch.no_grad():
        r = ratio.detach()
        rv = r[mask > 0.5]
        cnt = n.item()
        stats = dict(
            clip_fraction=(((r - 1).abs() > gamma).float() * mask).sum().item() / cnt,
            approx_kl=(((r - 1) - log_ratio.detach()) * mask).sum().item() / cnt,
            ratio_mean=rv.mean().item(), ratio_min=rv.min().item(), ratio_max=rv.max().item())
    return loss, stats


def masked_l2(a, b, mask):  # diffusion::masked_l2
    se = (a - b).square().sum(2)
    return (se * mask).sum(1) / (mask.sum(1).clamp_min(1.0) * a.shape[2])


def corpus(path):
    """Sample lengths of the train split of `path` as `motion::dataset::Dataset::open` makes them
    (whole motions and captioned sub-clips of 40..199 frames; `sample_batch` crops to 196) and its
    Mean/Std."""
    import numpy as np
    lens = []
    for name in open(os.path.join(path, "train.txt")).read().split():
        t = np.load(os.path.join(path, "new_joint_vecs", name + ".npy"), mmap_mode="r").shape[0]
        if not 40 <= t < 200:
            continue
        whole = False
        for line in open(os.path.join(path, "texts", name + ".txt")):
            f = line.strip().split("#")
            if len(f) < 4:
                continue
            s, e = float(f[2]), float(f[3])
            if s == 0.0 and e == 0.0:
                whole = True
            elif 40 <= min(int(e * 20), t) - min(int(s * 20), t) < 200:  # t2m: 20 fps
                lens.append(min(int(e * 20), t) - min(int(s * 20), t))
        if whole:
            lens.append(t)
    lens = [min(n, 196) for n in lens]
    mean = torch.from_numpy(np.load(os.path.join(path, "Mean.npy")).astype("float32"))
    std = torch.from_numpy(np.load(os.path.join(path, "Std.npy")).astype("float32"))
    return lens, mean, std


def main():
    p = argparse.ArgumentParser()
    p.add_argument("config", choices=CONFIGS)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--reps", type=int, default=5)
    p.add_argument("--data", help="HumanML3D-layout folder for lengths and Mean/Std")
    p.add_argument("--profile", action="store_true", help="then time the parts of the step")
    a = p.parse_args()
    torch.set_num_threads(a.threads)
    c = dict(CONFIGS[a.config], text_dim=384)  # MiniLM, as in examples/bench_ppo.rs
    mask_frames = a.config == "small"  # Config::small().mask_frames; mdm attends to padding
    B, T, F = 32, 196, 263
    sigma, gamma, lam, inner, clip = 0.15, 0.2, 0.4, 4, 1.0  # FinetuneConfig::default()
    torch.manual_seed(0)
    rl = Mdm(c["latent_dim"], c["ff_size"], c["num_layers"], c["text_dim"])
    behaviour = copy.deepcopy(rl).requires_grad_(False)  # ReinDiffuse::new: same weights, frozen
    rl.eval(), behaviour.eval()  # train_step runs both policies with train=false (no dropout)
    opt = torch.optim.AdamW(rl.parameters(), lr=1e-7, betas=(0.9, 0.999), eps=1e-8, weight_decay=0.01)
    ac = torch.cumprod(1 - cosine(c["steps"]), 0)
    if a.data:
        lens, mean, std = corpus(a.data)
    else:
        lens, mean, std = [T], torch.zeros(F), torch.ones(F)
    n_par = sum(q.numel() for q in rl.parameters())
    print(f"config {a.config}: {n_par} parameters, torch {torch.__version__}, threads {torch.get_num_threads()}")
    print(f"PPO step: batch {B}, T={T}, {inner} inner epochs, sigma {sigma}, lengths from "
          f"{a.data or 'none (all 196 valid)'} ({len(lens)} motions, mean {sum(lens) / len(lens):.0f})")

    def step(prof=None):
        # `prof`: a list that gets the seconds of each part, split as examples/bench_ppo.rs's
        # BENCH_PROFILE (the inner-epoch parts of the last epoch).
        laps = [time.perf_counter()]

        def lap(i):
            if prof is not None:
                laps.append(time.perf_counter())
                prof[i] = laps[-1] - laps[-2]

        # motion::batch::sample_batch (lengths, zero padding) with random features.
        ln = torch.tensor(lens)[torch.randint(0, len(lens), (B,))]
        valid = torch.arange(T)[None] < ln[:, None]  # [B, T] true on real frames
        maskf = valid.float()
        x0 = torch.randn(B, T, F) * maskf[..., None]
        text = torch.randn(B, c["text_dim"])
        lap(0)
        t = torch.randint(0, c["steps"], (B,))
        s = ac[t].float()[:, None, None]
        xt = s.sqrt() * x0 + (1 - s).sqrt() * torch.randn(B, T, F)  # q_sample
        keep = (torch.rand(B) >= 0.1).float()[:, None]  # cond_mask_prob 0.1, same for both policies
        txt = text * keep
        # MdmNet::forward_btf: padding masked out of attention only with mask_frames, and only
        # when some frame is padding.
        pad = (~valid) if mask_frames and not bool(valid.all()) else None
        lap(1)
        with torch.no_grad():  # behaviour policy
            mu = behaviour(xt, t, txt, pad)
            act = mu + sigma * torch.randn_like(mu)
            logp_b = frame_log_prob(act, mu, maskf, sigma)
            lap(2)
            feats = act * std + mean  # Normalizer::denormalize
            joints = recover_from_ric(feats)
            parts = frame_rewards(joints, maskf)
            n = maskf.sum().item()
            means = [(r * maskf).sum().item() / max(n, 1.0) for r in parts]  # RewardParts::means
            reward = parts[-1]
            lap(3)
        for _ in range(inner):
            mu = rl(xt, t, txt, pad)
            logp = frame_log_prob(act, mu, maskf, sigma)
            l_rl, stats = ppo_clip_loss(logp, logp_b, reward, maskf, gamma)
            l_simple = masked_l2(mu, x0, maskf).mean()
            loss = l_rl + lam * l_simple
            value = loss.item()
            assert math.isfinite(value), value
            lap(4)
            opt.zero_grad()
            loss.backward()
            lap(5)
            torch.nn.utils.clip_grad_norm_(rl.parameters(), clip)
            lap(6)
            opt.step()
            _ = (l_rl.item(), l_simple.item())
            lap(7)
        return means[-1], value

    r, l = step()  # warm-up
    print(f"warm-up: reward_total {r:.3f}, loss {l:.4f}")
    times = []
    for _ in range(a.reps):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    mn, med = min(times), statistics.median(times)
    print(f"train_step x{a.reps}: [{', '.join(f'{x:.3f}' for x in times)}] s")
    print(f"min {mn:.3f} s/step, median {med:.3f} s/step, {1 / mn:.3f} steps/s (from min)")
    if a.profile:
        names = ["batch (random data)", "q_sample + draws", "behaviour forward + log-prob",
                 "rewards (denormalise, recover_from_ric, frame_rewards)",
                 "one inner epoch: forward + losses", "one inner epoch: zero_grad + backward",
                 "one inner epoch: grad-norm clip (clip_grad_norm_)", "one inner epoch: AdamW step"]
        best = [math.inf] * len(names)
        for _ in range(a.reps):
            prof = [0.0] * len(names)
            step(prof)
            best = [min(x, y) for x, y in zip(best, prof)]
        print(f"profile (min of {a.reps}):")
        for n, x in zip(names, best):
            print(f"  {n}: {x * 1e3:.1f} ms")
    print(f"peak RSS: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB")


if __name__ == "__main__":
    main()
