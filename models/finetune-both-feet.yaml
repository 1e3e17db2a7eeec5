# The swing-ramp recipe (finetune-swing-ramp.yaml) with the contact gate on both feet, reaching to
# 10 cm (docs/results.md "What was tried"): the stance foot may lift off too, which halves the
# sliding of runs and jogs (their stance toe glides on the ground; 60 % of that model's skating).
# On the 39 k-step small-tokens base (2 seeds x 3 reps, guidance 1.5): skate 0.126 -> 0.076 (-40 %), penetration
# 0.246 -> 0.008, FID 0.738 -> 0.701, R-precision 0.848 -> 0.861, but float 0.726 (+30 % of the
# corpus's 0.557): not shipped. With `--grad-steps 5` (DRaFT-5, anchor at the state as measured):
# skate 0.066, float 0.644, FID 1.105, and fewer held-out walks right. finetune-root-anchor.yaml
# adds 0.6 s flights, DRaFT-5 and the root anchor to it.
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
  contact_source: ramp
  contact_height_m: 0.10
seed: 0
