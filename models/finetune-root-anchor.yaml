# A former default's recipe (CHANGELOG.md; models/finetune-tight-anchor.yaml is it with flights
# over 0.55 s as floating): the rewards' gradient (finetune --method reward-grad; docs/rl.md "Which method"): the costs of
# rl::rewards back-propagated through recover_from_ric into the guided x0 of the model's own
# chain, from a state among its last 10 steps run on for 5 sampling steps with gradient (DRaFT-5),
# with
# - the contact gate on both feet, a ramp from 1 cm to 10 cm (contact_source: ramp): a skimming
#   foot, stance or swing, may lift off instead of sliding;
# - airborne stretches longer than 0.6 s as floating (the corpus's longest is 0.55 s): without it
#   lifting the whole body just above the 5 cm float height is the cheap way out of contact;
# - an anchor to the frozen model (200), its root velocities kept on their own (root_anchor 10:
#   slowing down is the other cheap way to slide less) and L_simple (lambda 30), which keep FID,
#   R-precision and the prompts' paths and pace.
# On the small-tokens base (39 k steps; 3 seeds x 3 reps against 6 pretrained reps, guidance
# 1.5): skate 0.125 -> 0.073 (-42 %), penetration 0.245 -> 0.009, float 0.766 -> 0.647 (+16 % of
# the corpus's 0.557: the 12-frame jumps fly free under the 0.6 s limit), R-precision 0.845 -> 0.866, clip 0, FID 0.765 -> 0.761.
method: reward-grad
lr: 1.0e-4
batch_size: 16
steps: 60
policy_guidance: 1.5
guidance_param: 1.5
reward_scale: 100.0
lambda: 30.0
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
