# The next candidate default (session 13, docs/results.md "Session 13", X5): recipe K
# (models/finetune-default.yaml) with the anchors loosened (anchor 100, lambda 15) and airborne
# stretches free up to 0.6 s again. The looser anchors alone (X1) slide 8 % less than K but lower
# the jumps, and float falls 21 % below the corpus's; the longer free flight gives the jumps back.
# Seeds 0 / 1 / 2, one repetition each at 2.5 on the 74 k base (AMD EPYC): skate 0.066 / 0.064 /
# 0.068, float 0.519 / 0.579 / 0.504 (corpus 0.557), FID 0.303 / 0.416 / 0.244, penetration
# 0.006-0.007, clip 0; K's seeds 0 / 1 on the same CPU: skate 0.073 / 0.066. Not shipped: ~5 % less
# sliding, inside the seeds' spread, one repetition each; the runs still slide (the card's limits).
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 60
policy_guidance: 1.5
# Sampled at MDM's 2.5 (written into config.json; the weights do not depend on it): on the
# paraphrase-trained base the held-out prompts are right more often there (44 vs 43 of 48) at a
# lower FID; the rewards are scored on the 1.5-guided x0 (policy_guidance).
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
seed: 0
