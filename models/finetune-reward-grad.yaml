# ReinDiffuse with the rewards' gradient (finetune --method reward-grad; docs/rl.md): the
# physical costs of rl::rewards (zero on the corpus) back-propagated through recover_from_ric into
# the guided x0 at late states (last 10 of 50 steps) of the model's own sampling chain, anchored
# by L_simple on data and an L2 to the frozen model's x0 at the same state. At inference nothing
# changes: plain x0, the same sampler. Under the hard contact gate: measured on the first base in
# docs/results.md "What was tried" (models/finetune-default.yaml is the shipped recipe).
method: reward-grad
lr: 1.0e-4
batch_size: 16
# 60 steps (7 min alone on one core): the float metric of 32 validation captions falls steadily
# after ~40 steps (1.15 -> 1.07 / 0.73 / 0.50 at steps 20 / 40 / 60; 0.00 at 120 in a run with
# single-frame floating), i.e. longer runs start flattening jumps; docs/results.md.
steps: 60
# The chain and the scored x0 at the guidance the model ships with (config.json guidance_param).
policy_guidance: 1.5
guidance_param: 1.5
# Cost in metres per frame (~0.1 m at the start): reward_scale 100 makes it ~10 against
# L_simple ~0.08 x lambda 10; the logged gradient norms (grad_norm_rl ~10-30 at the start,
# grad_norm_simple ~1-3) fall together as the cost goes.
reward_scale: 100.0
lambda: 10.0
anchor: 1.0
late_steps: 10
sample_steps: 50
grad_clip: 1.0
# It runs with the rewards' defaults (airborne stretches over 1 s floating); its first
# measurements predate that limit (add `rewards: {max_flight_s: null}` to reproduce them).
seed: 0
