# ReinDiffuse fine-tuning that moves skate, float and penetrate toward the corpus together at equal
# FID on the first, 6 k-step `small` base (docs/results.md "What was tried": two seeds, evaluated
# at guidance 2.5): the paper-PPO config (models/finetune-paper-ppo.yaml) with a smaller policy sigma (0.1, less exploration noise on
# every feature) and L_simple weighted 2 instead of the paper's 0.4 (holds the samples to the data:
# at 0.4 the same sigma lowers float by a third but FID rises by a third).
sigma: 0.1
gamma: 0.2
lambda: 2.0
lr: 3.0e-5
inner_epochs: 4
batch_size: 32
steps: 300
normalise_rewards: true
behaviour: frozen
rewards:
  contact_source: predicted
  # Flight of any length free, as when this recipe was measured (the rewards' default since
  # counts airborne stretches over 1 s as floating).
  max_flight_s: null
seed: 0
