# A former default's recipe (CHANGELOG.md; models/finetune-default.yaml loosens its anchors and
# trains it 3x longer): the rewards' gradient (finetune --method reward-grad; docs/rl.md "Which method"): the costs of
# rl::rewards back-propagated through recover_from_ric into the guided x0 of the model's own
# chain, from a state among its last 10 steps run on for 5 sampling steps with gradient (DRaFT-5),
# with
# - the contact gate on both feet, a ramp from 1 cm to 10 cm (contact_source: ramp): a skimming
#   foot, stance or swing, may lift off instead of sliding;
# - airborne stretches longer than 0.55 s as floating: the corpus's longest (lowest joint above
#   1 cm) is 11 frames, 0.55 s, so every corpus motion still scores the maximum
#   (tests/rl_rewards.rs), while the pretrained model's 12-14-frame jumps cost their height;
#   without a limit lifting the whole body just above the 5 cm float height is the cheap way out
#   of contact;
# - an anchor to the frozen model (200), its root velocities kept on their own (root_anchor 10:
#   slowing down is the other cheap way to slide less) and L_simple (lambda 30), which keep FID,
#   R-precision and the prompts' paths and pace.
# On the small-tokens-para base (74 k steps; 3 seeds x 3 reps against 3 pretrained reps,
# guidance 2.5): skate 0.156 -> 0.073 (-53 %), penetration 0.213 ->
# 0.009 (-96 %), float 0.711 -> 0.585 (+5 % of the corpus's 0.557), R-precision 0.877 -> 0.893,
# clip 0, FID 0.367 -> 0.313; jumps still leave the ground. On the 39 k-step small-tokens base (1.5):
# skate -42 %, penetration -96 %, float +9 %, FID -1 %.
# With flights free to 0.6 s: models/finetune-root-anchor.yaml.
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
lambda: 30.0
anchor: 200.0
late_steps: 10
grad_steps: 5
root_anchor: 10.0
sample_steps: 50
grad_clip: 1.0
rewards:
  contact_source: ramp
  contact_height_m: 0.10
  max_flight_s: 0.55
seed: 0
