# The fine-tuning of a former default model (2026-12-17 to 12-18, CHANGELOG.md; the default now
# is models/finetune-default.yaml): the rewards' gradient (finetune --method reward-grad; docs/rl.md "Which method"): the costs of
# rl::rewards back-propagated through recover_from_ric into the guided x0 at late states of the
# model's own chain, with
# - the swing-ramp contact gate: a skimming swing foot may lift off to stop sliding, the stance
#   foot may only stop (lifting it lifts the body: floating);
# - airborne stretches longer than 1 s as floating (rewards.max_flight_s, the default);
# - a strong anchor to the frozen model (200) and L_simple (lambda 30), which keep FID and
#   R-precision. On the small-tokens base (39 k steps; 2 seeds x 3 reps, guidance 1.5):
#   penetration 0.246 -> 0.010, skate 0.126 -> 0.088, float
#   0.759 -> 0.622 (corpus 0.557), FID 0.738 -> 0.681, R-precision 0.848 -> 0.858, clip 0.
#   (On the first, 6 k-step `small` base: skate 0.266 -> 0.173, penetration 0.560 -> 0.032.)
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 60
policy_guidance: 1.5
guidance_param: 1.5
reward_scale: 100.0
lambda: 30.0
anchor: 200.0
late_steps: 10
sample_steps: 50
grad_clip: 1.0
rewards:
  contact_source: swing-ramp
seed: 0
