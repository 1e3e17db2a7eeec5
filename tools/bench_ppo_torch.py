#!/usr/bin/env python3
"""PyTorch-eager anchor for examples/bench_ppo.rs: one ReinDiffuse PPO step
(`rl::trainer::ReinDiffuse::train_step`) on the MDM of tools/bench_mdm_torch.py. Usage:
    python3 tools/bench_ppo_torch.py small|mdm [--threads 1] [--reps 5] [--data DIR] [--profile]
        [--config models/finetune-ppo.yaml | --legacy]
Prints min/median seconds per step, steps/s (from the min) and the peak RSS (ru_maxrss).

Two steps. `--legacy` (and, before --config existed, the only one): the step as train_step ran it
when the first series of docs/benchmarks-ppo.md was timed (described next). Without it: the
current train_step (`step`), at the paper's defaults or at the fields of `--config` (the same
YAML/JSON that `finetune --config` and `bench_ppo ... FINETUNE` read): L_simple on its own RL
forward of the data's q_sample state, the two loss terms backed up one after the other
(`backward_two`: their gradient norms), the RL policy's own reward at epoch 0, the current
`rl::rewards`; and with `states: chain` the behaviour policy's guided chain (cosine schedule
respaced to `sample_steps`, `p_sample`, CFG as one 2B batch like `forward_cfg_btf`) down to a step
uniform among the last `late_steps`, `group_size` actions per state with group-normalised
advantages, the guided policy mean at `policy_guidance`, the log-prob over `logprob_dims` averaged
with `logprob_mean`.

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


def long_flights(lowest, mask, snap_m, max_frames):  # rl::rewards::long_flights (a CPU loop too)
    air = ((lowest > snap_m).float() * mask).tolist()
    out = torch.zeros_like(lowest)
    for b, row in enumerate(air):
        start = 0
        for i in range(len(row) + 1):
            if i == len(row) or row[i] == 0.0:
                if i - start > max_frames:
                    out[b, start:i] = 1.0
                start = i + 1
    return out


def frame_rewards_now(joints, mask, max_flight_s=1.0, fps=20):
    """rl::rewards::frame_rewards as it is now (exp(-cost) of frame_costs; default RewardConfig:
    weights 1, height contacts, ground 0, slide tolerance 5 mm, snap 1 cm)."""
    b, t = joints.shape[:2]
    y = joints[..., 1]
    foot = joints[:, :, FEET]
    contact = (foot[..., 1] < CONTACT_HEIGHT_M).float()
    both = contact[:, 1:] * contact[:, :-1]
    d = foot[:, 1:] - foot[:, :-1]
    dxz = (d[..., 0].square() + d[..., 2].square() + 1e-12).sqrt()
    excess = (dxz - 0.005).clamp_min(0.0) * both
    sliding = torch.cat([torch.zeros(b, 1), excess.sum(-1)], 1)
    lowest = y.amin(-1)
    n = (lowest < 0.05).float()  # FLOAT_HEIGHT_M
    pad = torch.zeros(b, 1)
    near = n * torch.cat([pad, n[:, :-1]], 1) * torch.cat([n[:, 1:], pad], 1)
    hover = near if max_flight_s is None else torch.maximum(
        near, long_flights(lowest, mask, 0.01, int(max_flight_s * fps)))
    floating = (lowest - 0.01).clamp_min(0.0) * hover
    penetration = (-y).clamp_min(0.0).sum(-1)
    dist = ((joints[:, :, LEFT_TOE] - joints[:, :, RIGHT_TOE]).square().sum(-1) + 1e-12).sqrt()
    clipping = (CLIP_DISTANCE_M - dist).clamp_min(0.0)
    parts = [torch.exp(-c) * mask for c in (sliding, floating, penetration, clipping)]
    return parts + [parts[0] + parts[1] + parts[2] + parts[3]]


def group_advantages(reward, mask, k):  # rl::trainer::group_advantages
    n, t = reward.shape
    r, m = reward.view(n // k, k, t), mask.view(n // k, k, t)
    cnt = m.sum(1, keepdim=True).clamp_min(1.0)
    mean = (r * m).sum(1, keepdim=True) / cnt
    var = ((r - mean).square() * m).sum(1, keepdim=True) / cnt
    return ((r - mean) / (var.sqrt() + 1e-4) * m).view(n, t)


def space_timesteps(n, count):  # diffusion::schedule::space_timesteps(n, str(count)), one section
    stride = 1.0 if count <= 1 else (n - 1) / (count - 1)
    cur, out = 0.0, set()
    for _ in range(count):
        out.add(round(cur))
        cur += stride
    return sorted(out)


class Schedule:
    """diffusion::GaussianDiffusion (f64 tables; `extract` gathers in f64 and casts to f32)."""

    def __init__(self, betas, tmap):
        self.betas = betas
        ac = torch.cumprod(1 - betas, 0)
        prev = torch.cat([torch.ones(1, dtype=torch.float64), ac[:-1]])
        pv = betas * (1 - prev) / (1 - ac)
        plv = pv.log()
        plv[0] = pv[1].log() if len(pv) > 1 else pv[0].log()
        self.ac, self.map = ac, tmap
        self.sqrt_ac, self.sqrt_1mac = ac.sqrt(), (1 - ac).sqrt()
        self.coef1 = betas * prev.sqrt() / (1 - ac)
        self.coef2 = (1 - prev) * (1 - betas).sqrt() / (1 - ac)
        self.plv = plv

    @staticmethod
    def cosine_respaced(trained, steps):
        base = cosine(trained)
        if steps >= trained:
            return Schedule(base, torch.arange(trained))
        ac = torch.cumprod(1 - base, 0)
        keep = space_timesteps(trained, steps)
        last, betas = 1.0, []
        for i in keep:
            betas.append(1 - ac[i].item() / last)
            last = ac[i].item()
        return Schedule(torch.tensor(betas, dtype=torch.float64), torch.tensor(keep))

    def q_sample(self, x0, t, noise):
        return self.sqrt_ac[t].float()[:, None, None] * x0 + self.sqrt_1mac[t].float()[:, None, None] * noise

    def p_sample(self, x0, xt, t, noise):  # FIXED_SMALL, no clipping
        mean = self.coef1[t].float()[:, None, None] * x0 + self.coef2[t].float()[:, None, None] * xt
        nonzero = (t != 0).float()[:, None, None]
        return mean + nonzero * (self.plv[t].float()[:, None, None] * 0.5).exp() * noise


def load_config(path):
    """FinetuneConfig: the paper's defaults, overridden by the fields of a YAML/JSON file."""
    c = dict(sigma=0.15, gamma=0.2, **{"lambda": 0.4}, lr=1e-7, betas=(0.9, 0.999), eps=1e-8,
             weight_decay=0.01, inner_epochs=4, batch_size=32, t_min=0, t_max=999,
             behaviour="frozen", normalise_rewards=False, grad_clip=1.0, policy_guidance=1.0,
             guidance_param=None, rewards={}, seed=0, method="ppo", states="data", group_size=1,
             logprob_dims="all", logprob_mean=False, sample_steps=50, late_steps=10)
    if path:
        import yaml
        with open(path) as f:
            c.update({k: v for k, v in (yaml.safe_load(f) or {}).items() if k in c or k == "steps"})
    assert c["method"] == "ppo" and c["behaviour"] == "frozen", "only the frozen-behaviour PPO step"
    return c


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
    p.add_argument("--config", dest="finetune", help="fine-tuning config (YAML/JSON) as finetune --config reads it")
    p.add_argument("--legacy", action="store_true",
                   help="the step of the first series (paper defaults only; see the module doc)")
    p.add_argument("--no-fastpath", action="store_true",
                   help="torch.backends.mha.set_fastpath_enabled(False): no-grad forwards take the "
                        "ordinary encoder path instead of _transformer_encoder_layer_fwd")
    a = p.parse_args()
    if a.no_fastpath:
        torch.backends.mha.set_fastpath_enabled(False)
    assert not (a.legacy and a.finetune), "--legacy times the paper's defaults only"
    cf = load_config(a.finetune)
    torch.set_num_threads(a.threads)
    c = dict(CONFIGS[a.config], text_dim=384)  # MiniLM, as in examples/bench_ppo.rs
    mask_frames = a.config == "small"  # Config::small().mask_frames; mdm attends to padding
    T, F = 196, 263
    B, K = cf["batch_size"], max(cf["group_size"], 1)
    sigma, gamma, lam, inner, clip = cf["sigma"], cf["gamma"], cf["lambda"], cf["inner_epochs"], cf["grad_clip"]
    d0, d1 = (0, 67) if cf["logprob_dims"] == "seen" else (0, F)  # root (4) + ric (63): 0..67
    max_flight = (cf["rewards"] or {}).get("max_flight_s", 1.0)
    base = Schedule.cosine_respaced(c["steps"], c["steps"])
    chain = Schedule.cosine_respaced(c["steps"], min(cf["sample_steps"], c["steps"]))
    late = max(1, min(cf["late_steps"], chain.map.numel()))
    # trainer::sampling_guidance (the model config's guidance_param is 2.5 for both presets)
    chain_guidance = cf["guidance_param"] if cf["guidance_param"] is not None else max(cf["policy_guidance"], 2.5)
    torch.manual_seed(0)
    rl = Mdm(c["latent_dim"], c["ff_size"], c["num_layers"], c["text_dim"])
    behaviour = copy.deepcopy(rl).requires_grad_(False)  # ReinDiffuse::new: same weights, frozen
    rl.eval(), behaviour.eval()  # train_step runs both policies with train=false (no dropout)
    opt = torch.optim.AdamW(rl.parameters(), lr=1e-7 if a.legacy else cf["lr"], betas=tuple(cf["betas"]),
                            eps=cf["eps"], weight_decay=cf["weight_decay"])
    ac = torch.cumprod(1 - cosine(c["steps"]), 0)
    if a.data:
        lens, mean, std = corpus(a.data)
        mean_ = mean
    else:
        lens, mean, std = [T], torch.zeros(F), torch.ones(F)
        mean_ = mean
    n_par = sum(q.numel() for q in rl.parameters())
    print(f"config {a.config}: {n_par} parameters, torch {torch.__version__}, threads {torch.get_num_threads()}"
          f"{', MHA fast path off' if a.no_fastpath else ''}")
    print(f"PPO step ({'legacy, ' if a.legacy else ''}{a.finetune or 'paper defaults'}): batch {B}, T={T}, "
          f"{inner} inner epochs, sigma {sigma}, gamma {gamma}, lambda {lam}, lr {opt.defaults['lr']:g}, lengths from "
          f"{a.data or 'none (all 196 valid)'} ({len(lens)} motions, mean {sum(lens) / len(lens):.0f})")
    if not a.legacy:
        print(f"  states {cf['states']} (late_steps {cf['late_steps']} of sample_steps {cf['sample_steps']}), "
              f"group_size {K}, logprob_dims {cf['logprob_dims']}, logprob_mean {cf['logprob_mean']}, "
              f"policy_guidance {cf['policy_guidance']}, guidance_param {cf['guidance_param']}, "
              f"rewards.max_flight_s {max_flight}")
    if not a.legacy and cf["states"] == "chain":
        n, ac = chain.map.numel(), chain.ac
        print(f"  chain schedule: {n} of {c['steps']} steps, timestep_map[..3] {chain.map[:3].tolist()} "
              f"[-3..] {chain.map[-3:].tolist()}, alphas_cumprod[0, 1, {n // 2}, -2, -1] {ac[0]:.9f} "
              f"{ac[1]:.9f} {ac[n // 2]:.9f} {ac[-2]:.9f} {ac[-1]:.9e}, sum {ac.sum():.9f}")

    def cfg_mean(model, x, t, text, pad, s):  # MdmNet::forward_cfg_btf: cond + uncond as one 2B batch
        n = x.shape[0]
        out = model(torch.cat([x, x]), torch.cat([t, t]), torch.cat([text, torch.zeros_like(text)]),
                    None if pad is None else torch.cat([pad, pad]))
        cnd, unc = out[:n], out[n:]
        return unc + (cnd - unc) * s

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

    def step_now(prof=None, states=None):
        """The current train_step at `cf` (module doc). `prof`: [chain seconds]; `states`
        overrides cf["states"] (the profile's step without the chain)."""
        states = states or cf["states"]
        ln = torch.tensor(lens)[torch.randint(0, len(lens), (B,))]
        valid = torch.arange(T)[None] < ln[:, None]
        maskf = valid.float()
        x0 = torch.randn(B, T, F) * maskf[..., None]
        text = torch.randn(B, c["text_dim"])
        pad = (~valid) if mask_frames and not bool(valid.all()) else None
        # draw_noised: L_simple's state (and the paper's RL state).
        t_hi = min(cf["t_max"], c["steps"] - 1)
        t_lo = min(cf["t_min"], t_hi)
        td = torch.randint(t_lo, t_hi + 1, (B,))
        xd = base.q_sample(x0, td, torch.randn(B, T, F))
        if states == "chain":  # draw_late_state + reward_grad::chain_state, no gradient
            t0 = time.perf_counter()
            k = min(int(torch.rand(()).item() * late), late - 1)
            with torch.no_grad():
                x = torch.randn(B, T, F)
                for i in range(chain.map.numel() - 1, k, -1):
                    ti = torch.full((B,), i)
                    x0g = cfg_mean(behaviour, x, chain.map[ti], text, pad, chain_guidance)
                    x = chain.p_sample(x0g, x, ti, torch.randn(B, T, F))
                xt = x * maskf[..., None]
            tm = chain.map[torch.full((B,), k)]
            if prof is not None:
                prof[0] = time.perf_counter() - t0
        else:
            xt, tm = xd, td
        keep = (torch.rand(B) >= 0.1).float()[:, None]  # draw_keep (cond_mask_prob 0.1)
        rep = lambda x: x.repeat_interleave(K, 0)  # noqa: E731
        xg, tg, eg, kg, mg = rep(xt), rep(tm), rep(text), rep(keep), rep(maskf)
        padg = None if pad is None else rep(pad)

        def mean(model, x, t):  # trainer::policy_mean
            if cf["policy_guidance"] == 1.0:
                return model(x, t, eg * kg, padg)
            return cfg_mean(model, x, t, eg, padg, cf["policy_guidance"])

        def score(x):
            feats = x * std + mean_  # Normalizer::denormalize
            return frame_rewards_now(recover_from_ric(feats), mg, max_flight)

        def lp(a, mu):
            out = frame_log_prob(a[..., d0:d1], mu[..., d0:d1], mg, sigma)
            return out / (d1 - d0) if cf["logprob_mean"] else out

        with torch.no_grad():
            mu = mean(behaviour, xg, tg)
            act = mu + sigma * torch.randn_like(mu)
            logp_b = lp(act, mu)
            total = score(act)[-1]
            if K > 1:
                reward = group_advantages(total, mg, K)
            elif cf["normalise_rewards"]:
                n = mg.sum().clamp_min(1.0)
                m_ = (total * mg).sum() / n
                reward = (total - m_) / (((total - m_).square() * mg).sum() / n).sqrt().add(1e-6) * mg
            else:
                reward = total
        params = [q for q in rl.parameters()]
        for epoch in range(cf["inner_epochs"]):
            mu = mean(rl, xg, tg)
            if epoch == 0:
                with torch.no_grad():
                    parts = score(mu.detach())
                    n = mg.sum().item()
                    own = [(r * mg).sum().item() / max(n, 1.0) for r in parts]
            logp = lp(act, mu)
            l_rl, stats = ppo_clip_loss(logp, logp_b, reward, mg, gamma)
            x0c = rl(xd, td, text * keep, pad)  # L_simple's conditioned x0 (with the dropout draw)
            l_simple = masked_l2(x0c, x0, maskf).mean()
            v_rl, v_simple = l_rl.item(), l_simple.item()
            value = v_rl + lam * v_simple
            assert math.isfinite(value), value
            # trainer::backward_two: both terms' gradient norms, then clip and AdamW.
            opt.zero_grad()
            l_rl.backward()
            with torch.no_grad():
                ga = [q.grad.clone() if q.grad is not None else torch.zeros_like(q) for q in params]
            (l_simple * lam).backward()
            with torch.no_grad():
                gb = [q.grad.clone() if q.grad is not None else torch.zeros_like(q) for q in params]
                na = sum(g.square().sum().item() for g in ga)
                nb = sum((g - g0).square().sum().item() for g, g0 in zip(gb, ga))
                _ = (math.sqrt(na), math.sqrt(nb))
            if clip > 0:
                torch.nn.utils.clip_grad_norm_(params, clip)
            opt.step()
        return own[-1], value

    if not a.legacy:
        step = step_now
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
    if a.profile and not a.legacy and cf["states"] == "chain":
        # As bench_ppo's profile_chain: the chain to the last step alone, then the step with
        # states: data (the same step without the chain).
        n_chain = chain.map.numel() - 1
        mean_steps = n_chain - (late - 1) / 2
        ct = []
        for _ in range(a.reps):
            ln = torch.tensor(lens)[torch.randint(0, len(lens), (B,))]
            valid = torch.arange(T)[None] < ln[:, None]
            pad = (~valid) if mask_frames and not bool(valid.all()) else None
            text = torch.randn(B, c["text_dim"])
            t0 = time.perf_counter()
            with torch.no_grad():
                x = torch.randn(B, T, F)
                for i in range(n_chain, 0, -1):
                    ti = torch.full((B,), i)
                    x0g = cfg_mean(behaviour, x, chain.map[ti], text, pad, chain_guidance)
                    x = chain.p_sample(x0g, x, ti, torch.randn(B, T, F))
                _ = (x * valid.float()[..., None])[0, 0, 0].item()
            ct.append(time.perf_counter() - t0)
        rt = []
        for _ in range(a.reps):
            t0 = time.perf_counter()
            step_now(states="data")
            rt.append(time.perf_counter() - t0)
        cmin = min(ct)
        print(f"profile (min / median of {a.reps}):")
        print(f"  chain to the last step ({n_chain} CFG steps, guidance {chain_guidance}, batch {B}): "
              f"{cmin:.3f} / {statistics.median(ct):.3f} s, {cmin / n_chain * 1e3:.1f} ms per chain step; "
              f"a step's mean chain ({mean_steps:.1f} steps): {cmin / n_chain * mean_steps:.3f} s")
        print(f"  train_step with states: data (the step without the chain): {min(rt):.3f} / "
              f"{statistics.median(rt):.3f} s")
    elif a.profile and not a.legacy:
        print("profile: only with --legacy (the earlier series' parts) or states: chain")
    elif a.profile:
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
