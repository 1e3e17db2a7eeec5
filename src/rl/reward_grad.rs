//! `finetune --method reward-grad`: the physical costs of [`super::rewards::frame_costs`]
//! back-propagated through `recover_from_ric` into the model's x0 prediction at late states of
//! its own guided sampling chain (ReFL, Xu et al. 2023; DRaFT-1, Clark et al. 2024), beside the
//! paper's PPO.
//!
//! One step: a data batch gives captions, lengths and the x0 of `L_simple`; the RL policy samples
//! the guided 50-step chain (no gradient) from noise down to a state `x_k` drawn among the last
//! `late_steps` steps; its guided x0 at `x_k` (what the sampler would output from there) is
//! scored with gradient. With `grad_steps` K > 1 the chain goes on from `x_k` for K steps with
//! gradient (the same sampler, fresh noise) and the x0 predicted at the last of them is scored
//! (DRaFT-K, Clark et al. 2024; AlignProp, Prabhudesai et al. 2023, back-propagates the whole
//! chain): the cost then reaches the steps that decide a motion's structure. Loss
//! `reward_scale * cost(x0_RL) + lambda * L_simple + anchor * ||x0_RL - x0_PT||^2`, the last term
//! a KL of the two Gaussian policies of Eq. 3 at the same state (`||mu_RL - mu_PT||^2 / 2 sigma^2`
//! up to the constant), which keeps what the rewards do not see (text match, style) where the
//! pretrained model had it; `root_anchor` adds the same L2 on the root's velocities of the
//! scored x0 (the path and pace, which sliding less must not cost).
use super::config::FinetuneConfig;
use super::rewards::frame_costs;
use super::trainer::{backward_two, ReinDiffuse, StepStats};
use crate::diffusion::{masked_l2, GaussianDiffusion, NoiseRng};
use crate::model::Mdm;
use crate::motion::{dataset::Dataset, recover::recover_from_ric};
use crate::optim::clip_grad_norm;
use anyhow::ensure;
use tch::{Kind, Tensor};

/// The leading features of the HumanML3D vector that hold the root's angular velocity and its
/// horizontal linear velocity (`recover_root_rot_pos`); feature 3 is the root height.
const ROOT_VELOCITY_FEATURES: i64 = 3;

/// Runs the guided chain of `model` from noise down to respaced step `stop` (inclusive: the
/// returned state is `x_stop`, not yet denoised by step `stop`), without gradient.
#[allow(clippy::too_many_arguments)] // the sampler's inputs, as p_sample_loop takes them
pub fn chain_state(
    model: &Mdm,
    diffusion: &GaussianDiffusion,
    emb: &Tensor,
    mask: &Tensor,
    shape: &[i64],
    guidance: f64,
    stop: usize,
    rng: &mut NoiseRng,
) -> Tensor {
    tch::no_grad(|| {
        let device = model.device();
        let b = shape[0];
        let mut x = rng.randn(shape, device);
        for i in ((stop + 1)..diffusion.num_steps()).rev() {
            let t = Tensor::full([b], i as i64, (Kind::Int64, device));
            let x0 = model.forward_cfg_btf(
                &x,
                &diffusion.model_timesteps(&t),
                emb,
                guidance,
                Some(mask),
            );
            let noise = rng.randn(shape, device);
            x = diffusion.p_sample(&x0, &x, &t, &noise);
        }
        x * mask.unsqueeze(-1).to_kind(Kind::Float)
    })
}

impl ReinDiffuse {
    /// DRaFT-K: from the state `x_k` (chain step `k`) and the RL policy's guided x0 there
    /// (`x0_k`, with gradient), `p_sample` on for `grad_steps - 1` more steps (down to step 0 at
    /// most) keeping the graph; returns the x0 predicted at the last of them.
    fn continue_chain(
        &self,
        x0_k: &Tensor,
        x_k: &Tensor,
        k: usize,
        emb: &Tensor,
        mask: &Tensor,
        rng: &mut NoiseRng,
    ) -> anyhow::Result<Tensor> {
        let chain = self.chain_schedule(&self.rl.model)?;
        let device = x_k.device();
        let (b, maskf) = (x_k.size()[0], mask.unsqueeze(-1).to_kind(Kind::Float));
        let guidance = self.sampling_guidance();
        let last = k.saturating_sub(self.cfg.grad_steps - 1);
        let (mut x, mut x0) = (x_k.shallow_clone(), x0_k.shallow_clone());
        for j in (last..k).rev() {
            let t_prev = Tensor::full([b], j as i64 + 1, (Kind::Int64, device));
            let noise = rng.randn(&x.size(), device);
            x = chain.p_sample(&x0, &x, &t_prev, &noise) * &maskf;
            let t = Tensor::full([b], j as i64, (Kind::Int64, device));
            x0 = self.rl.model.forward_cfg_btf(
                &x,
                &chain.model_timesteps(&t),
                emb,
                guidance,
                Some(mask),
            );
        }
        Ok(x0)
    }

    /// One `reward-grad` step (module doc). Fails, changing nothing, if a loss is not finite.
    pub(super) fn reward_grad_step(&mut self, data: &Dataset) -> anyhow::Result<StepStats> {
        let mut rng = self.rng_for_step(self.step);
        let cfg: FinetuneConfig = self.cfg.clone();
        let (batch, emb) = self.draw_batch(data, &mut rng)?;
        let (x0, mask) = (&batch.x0, &batch.mask);
        let maskf = mask.to_kind(Kind::Float);
        let guidance = self.sampling_guidance();
        // The state: the RL policy's own guided chain, stopped at a late step; then L_simple's
        // draws (data x0 at a uniform timestep, MDM's condition dropping).
        let (x_k, t_k, k) = self.draw_late_state(&self.rl.model, &emb, mask, &mut rng)?;
        let (x_t, tm) = self.draw_noised(x0, &mut rng);
        let keep = self.draw_keep(x0.size()[0], &mut rng);

        let skel = self.rl.skeleton;
        let fc = skel.feature_dim() as i64;
        let mu = self
            .rl
            .model
            .forward_cfg_btf(&x_k, &t_k, &emb, guidance, Some(mask));
        let scored = if cfg.grad_steps > 1 && k > 0 {
            self.continue_chain(&mu, &x_k, k, &emb, mask, &mut rng)?
        } else {
            mu.shallow_clone()
        };
        let feats = self.rl.normalizer.denormalize(&scored);
        let joints = recover_from_ric(&feats, skel);
        let contacts = feats.narrow(-1, fc - 4, 4).detach();
        let costs = frame_costs(&joints, Some(&contacts), &maskf, skel, &cfg.rewards);
        let n = maskf.sum(Kind::Float).clamp_min(1.0);
        let cost = costs.total.sum(Kind::Float) / &n;
        let mu_pt = tch::no_grad(|| {
            self.behaviour
                .forward_cfg_btf(&x_k, &t_k, &emb, guidance, Some(mask))
        });
        let anchor = masked_l2(&mu, &mu_pt, mask).mean(Kind::Float);
        let l_rl = &cost * cfg.reward_scale + &anchor * cfg.anchor;
        let l_rl = if cfg.root_anchor > 0.0 {
            // The root's velocities of the motion scored (after the K steps) against the frozen
            // policy's x0 at the state: its path and pace.
            let root = |x: &Tensor| x.narrow(-1, 0, ROOT_VELOCITY_FEATURES);
            let l_root = masked_l2(&root(&scored), &root(&mu_pt), mask).mean(Kind::Float);
            l_rl + l_root * cfg.root_anchor
        } else {
            l_rl
        };

        let x0_cond = self
            .rl
            .model
            .forward_btf(&x_t, &tm, &emb, Some(&keep), Some(mask), false);
        let l_simple = masked_l2(&x0_cond, x0, mask).mean(Kind::Float);

        let (v_rl, v_simple) = (l_rl.double_value(&[]), l_simple.double_value(&[]));
        ensure!(
            v_rl.is_finite() && v_simple.is_finite(),
            "loss became non-finite at step {} (reward-grad term {v_rl}, L_simple {v_simple})",
            self.step + 1
        );
        // Two backward passes into the same gradients, so that each term's norm can be logged
        // (the measured ratio that sets lambda).
        let (g_rl, g_simple) = backward_two(
            &mut self.opt,
            &self.rl.model.vs,
            &l_rl,
            &(&l_simple * cfg.lambda),
        );
        if cfg.grad_clip > 0.0 {
            clip_grad_norm(&self.rl.model.vs, cfg.grad_clip);
        }
        self.opt.step();
        self.step += 1;

        let means = tch::no_grad(|| {
            let r = super::rewards::frame_rewards(
                &joints.detach(),
                Some(&contacts),
                &maskf,
                skel,
                &cfg.rewards,
            );
            r.means(&maskf)
        });
        let mut stats = StepStats {
            step: self.step,
            ..Default::default()
        };
        [
            stats.reward_sliding,
            stats.reward_floating,
            stats.reward_penetration,
            stats.reward_clipping,
            stats.reward_total,
        ] = means;
        stats.l_ppo = v_rl;
        stats.l_simple = v_simple;
        stats.loss = v_rl + cfg.lambda * v_simple;
        stats.l_anchor = anchor.double_value(&[]);
        stats.cost_m = cost.double_value(&[]);
        stats.grad_norm_rl = g_rl;
        stats.grad_norm_simple = g_simple;
        Ok(stats)
    }
}
