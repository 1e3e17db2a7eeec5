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
# - 180 steps: three times session 13's 60, where the rewards were still rising; sliding falls
#   to 180 and no further at 240 (docs/results.md "Session 14").
# On the shipped base (small-tokens-fresh-para, 74 k steps; 3 seeds x 3 reps against 3 pretrained
# reps, guidance 2.5, AMD EPYC): skate 0.156 -> 0.047 (-70 %), penetration 0.213 -> 0.004 (-98 %),
# float 0.710 -> 0.559 (the corpus's 0.557), R-precision 0.875 -> 0.895, clip 0, FID 0.371 ->
# 0.270 (-27 %); jumps keep their height (the older small-tokens-para base: the same within the
# intervals, docs/results.md "Session 16").
# Session 12's recipe (anchor 200, lambda 30, flights to 0.55 s, 60 steps) is
# models/finetune-tight-anchor.yaml; session 13's candidate, this one at 60 steps,
# models/finetune-loose-anchor.yaml; session 10's models/finetune-root-anchor.yaml.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 180
policy_guidance: 1.5
# Sampled at MDM's 2.5 (written into config.json; the weights do not depend on it): the held-out
# prompts are right more often there than at 1.5, at a lower FID; the rewards are scored on the
# 1.5-guided x0 (policy_guidance).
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
