# ReinDiffuse fine-tuning of the first default model (CHANGELOG.md, 2026-12-16): the paper's PPO.
# The paper's settings (rl::config::FinetuneConfig defaults: frozen behaviour policy, sigma 0.15,
# gamma 0.2, lambda 0.4, 4 inner epochs, batch 32) except three, chosen by the runs in
# docs/results.md on this 167 k-parameter model:
# - lr 3e-5 with per-batch normalised rewards: the paper's raw rewards at lr 1e-7..1e-5 changed
#   nothing measurable, 1e-4 made penetration worse;
# - contact labels from the action's predicted contact channels: with height-based labels, lifting
#   the feet above the 5 cm contact height removes the sliding penalty, and fine-tuning learned to
#   float (float rose in 5 of the 6 height-labelled PPO runs, by 7-73 %);
# - 300 steps (the runs compared in docs/results.md are 300-600 steps, not the paper's 50k).
sigma: 0.15
gamma: 0.2
lambda: 0.4
lr: 3.0e-5
inner_epochs: 4
batch_size: 32
steps: 300
normalise_rewards: true
behaviour: frozen
rewards:
  contact_source: predicted
  # Flight of any length free, as when this recipe was measured (the rewards' default since
  # counts airborne stretches over 1 s as floating).
  max_flight_s: null
seed: 0
# The fine-tuned model samples at guidance 1.5 by default (config.json `guidance_param`), not
# MDM's 2.5: at 2.5 CFG's extrapolation overshoots its captions' walking speed by 65 % (1.70 vs
# 1.03 m/s; walks read as runs), at 1.5 it matches (1.10 m/s) at equal FID (10.95 vs 10.88) and
# 15-28 % lower skate / float / penetrate (docs/results.md, guidance sweep).
guidance_param: 1.5
