# The paper's PPO with importance sampling (frozen pretrained behaviour policy, sigma 0.15,
# gamma 0.2, 4 inner epochs, lambda 0.4), made effective (docs/rl.md, docs/results.md):
# - states from the behaviour policy's own guided chain (last 10 of 50 steps, guidance 1.5)
#   instead of q_sample of data: the metrics score the chain;
# - 4 actions per state, advantages normalised within each state's group (DDPO);
# - the log-probability over the 67 dims the rewards see, averaged (not summed over 263): clip
#   fraction 0.03-0.06 and approx KL ~0.008 (was 0.86-0.93 and 2-16);
# - the guided policy mean at the shipped guidance 1.5;
# - 50 steps: penetration is gone by then; longer runs lift the whole body (float of 32
#   validation captions 0.79 at step 50, 1.64 at step 100).
method: ppo
sigma: 0.15
gamma: 0.2
lambda: 0.4
lr: 3.0e-5
inner_epochs: 4
batch_size: 8
group_size: 4
states: chain
late_steps: 10
sample_steps: 50
logprob_dims: seen
logprob_mean: true
policy_guidance: 1.5
guidance_param: 1.5
behaviour: frozen
steps: 50
seed: 0
# Flight of any length free, as when this recipe was measured (the rewards' default since
# counts airborne stretches over 1 s as floating).
rewards:
  max_flight_s: null
