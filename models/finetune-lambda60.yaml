# The root-anchor recipe (finetune-root-anchor.yaml) with L_simple weighted twice (lambda 60;
# docs/results.md "What was tried"). On the 39 k-step small-tokens base, 3 seeds x 3 reps against
# 6 pretrained reps, guidance 1.5: FID 0.662 (pretrained 0.765: -13 %), R-precision 0.869, skate
# 0.077 (-38 %, against lambda 30's -42 %), float 0.642 (+15 % of the corpus's),
# penetration 0.009, clip 0. Not shipped: lambda trades the sliding for the FID.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 60
policy_guidance: 1.5
guidance_param: 1.5
reward_scale: 100.0
lambda: 60.0
anchor: 200.0
root_anchor: 10.0
late_steps: 10
grad_steps: 5
sample_steps: 50
grad_clip: 1.0
rewards:
  contact_source: ramp
  contact_height_m: 0.10
  max_flight_s: 0.6
seed: 0
