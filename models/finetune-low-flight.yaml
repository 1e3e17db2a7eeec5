# models/finetune-default.yaml with low flights limited too. After the default's fine-tuning the
# runs hover 1-9 cm up (airborne 67 % of frames, the corpus's runs 27 %; docs/results.md "Where the
# remaining sliding and floating are"): lifting them was the cheap way out of penetration, and their
# stance feet glide up there. Airborne stretches whose lowest joint stays under 0.2 m
# (rl::rewards::LOW_FLIGHT_PEAK_M) and that last longer than 0.4 s (8 frames: the corpus's longest
# such flight, in a sequence; its runs' last 3) now cost their height as floating; jumps (0.22 m
# and higher) keep the 0.6 s limit. Every corpus motion still scores the maximum
# (tests/rl_rewards.rs).
# Measured (seed 0, 180 steps from small-tokens-fresh-para, 3 reps at 2.5): FID 0.246, skate
# 0.047, float 0.536, penetration 0.004, against the default recipe's 0.273 / 0.046 / 0.528 /
# 0.004 for the same seed; runs still hover (airborne 65 % of frames against 67 %) and slide as
# much (0.49 against 0.48 over 200 test captions). Not shipped: the limit's cost is too small
# against the anchors to land them.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 180
policy_guidance: 1.5
guidance_param: 2.5
reward_scale: 100.0
lambda: 15.0
anchor: 100.0
late_steps: 10
grad_steps: 5
root_anchor: 10.0
sample_steps: 50
grad_clip: 1.0
rewards:
  contact_source: ramp
  contact_height_m: 0.10
  max_flight_s: 0.6
  max_low_flight_s: 0.4
seed: 0
