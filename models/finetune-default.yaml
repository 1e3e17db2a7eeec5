# The rewards' gradient as session 6 left it (finetune --method reward-grad; docs/rl.md,
# docs/results.md "Session 6"): the costs of rl::rewards back-propagated through recover_from_ric
# into the guided x0 at late states of the model's own chain, with
# - the swing-ramp contact gate: a skimming swing foot may lift off to stop sliding, the stance
#   foot may only stop (lifting it lifts the body: floating);
# - airborne stretches longer than 1 s as floating (rewards.max_flight_s, the default);
# - a strong anchor to the frozen model (200) and L_simple (lambda 30), which keep FID and
#   R-precision: on the shipped pretrained model (seed 0, 60 steps, 1 repetition, guidance 1.5)
#   FID 10.24 -> 8.65, R-precision 0.578 -> 0.565, skate 0.266 -> 0.163, float 0.564 -> 0.533
#   (corpus 0.557), penetration 0.560 -> 0.029, clip 0.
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
