# ReinDiffuse fine-tuning of the shipped default model (scripts/train-default-model.sh): the
# rewards' gradient (finetune --method reward-grad; docs/rl.md "Which method"): the costs of
# rl::rewards back-propagated through recover_from_ric into the guided x0 of the model's own
# chain, from a state among its last 10 steps run on for 5 sampling steps with gradient (DRaFT-5),
# with
# - the contact gate on both feet, a ramp from 1 cm to 10 cm (contact_source: ramp): a skimming
#   foot, stance or swing, may lift off instead of sliding;
# - airborne stretches longer than 0.6 s as floating (the corpus's longest, lowest joint above
#   1 cm, is 0.55 s, so every corpus motion still scores the maximum, tests/rl_rewards.rs);
#   without a limit, lifting the whole body just above the 5 cm float height is the cheap way
#   out of contact;
# - an anchor to the frozen model (100), its root velocities kept on their own (root_anchor 10:
#   slowing down is the other cheap way to slide less) and L_simple (lambda 15), which keep FID,
#   R-precision and the prompts' paths and pace;
# - 180 steps: at 60 the rewards are still rising; sliding falls to 180 and no further at 240
#   (docs/results.md "What was tried").
# On the shipped base (small-tokens-fresh-para, 74 k steps; 3 seeds x 3 reps against 3 pretrained
# reps, guidance 2.5, AMD EPYC): skate 0.156 -> 0.047 (-70 %), penetration 0.213 -> 0.004 (-98 %),
# float 0.710 -> 0.559 (the corpus's 0.557), clip 0; FID 0.371 -> 0.270 and R-precision 0.875 ->
# 0.895 on the means, within the seeds' spread (docs/results.md "Table 1"). Jumps keep their
# height. The same recipe with tighter anchors and 60 steps: models/finetune-tight-anchor.yaml;
# at 60 steps: models/finetune-loose-anchor.yaml.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 180
policy_guidance: 1.5
# guidance_param 2.5, MDM's, is the scale the fine-tuned model samples with (written into its
# config.json) and, because it is set, the scale of the whole reward-grad step
# (rl::trainer::sampling_guidance): the chain to the late state, the scored x0 and the frozen
# model's x0 of the anchor are all 2.5-guided, so the rewards score what the shipped sampler
# makes. policy_guidance is read by PPO's policy mean only and has no effect here. At 2.5 the
# held-out prompts are right more often than at 1.5, at a lower FID.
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
