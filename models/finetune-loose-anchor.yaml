# The shipped default's recipe at 60 steps: the tight-anchor recipe
# (models/finetune-tight-anchor.yaml) with the anchors loosened (anchor 100, lambda 15) and airborne
# stretches free up to 0.6 s again. The looser anchors alone slide 8 % less than the tight ones but lower
# the jumps, and float falls 21 % below the corpus's; the longer free flight gives the jumps back.
# Seeds 0 / 1 / 2, one repetition each at 2.5 on the 74 k base (AMD EPYC): skate 0.066 / 0.064 /
# 0.068, float 0.519 / 0.579 / 0.504 (corpus 0.557), FID 0.303 / 0.416 / 0.244, penetration
# 0.006-0.007, clip 0; the tight-anchor recipe's seeds 0 / 1 on the same CPU: skate 0.073 / 0.066.
# At 60 steps the rewards are still rising: models/finetune-default.yaml is this recipe at 180.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 60
policy_guidance: 1.5
# Sampled at MDM's 2.5 (written into config.json): on the paraphrase-trained base the held-out
# prompts are right more often there (44 vs 43 of 48) at a lower FID. Set, guidance_param is also
# the scale the rewards score the x0 at (rl::trainer::sampling_guidance); policy_guidance is read
# by PPO's policy mean only and has no effect on reward-grad.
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
