# The shipped recipe (finetune-default.yaml) with L_simple weighted twice (lambda 60): the next
# candidate default (docs/results.md, session 10). On the shipped base, 2 seeds x 3 reps, guidance
# 1.5: FID 0.750 (pretrained 0.738: +2 %), R-precision 0.868, skate 0.075 (-40 %), float 0.641
# (+15 % of the corpus's, on the bar's line), penetration 0.010, clip 0; not yet evaluated at 2.5
# or on the held-out prompts.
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
