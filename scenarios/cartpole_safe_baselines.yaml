# The safe-control baselines beside Phy-DRL on the authors' cart-pole (issue 17): pure DRL,
# the same DRL under runtime assurance (simplex: the LMI controller takes over when the
# linear model predicts the next state leaving s'Ps <= 0.9, and hands back after 10 steps
# inside s'Ps <= 0.5) and under a CBF safety filter (the action nearest DRL's that keeps
# h(s') >= 0.9 h(s), h = 1 - s'Ps, on the linear model), stable-baselines3's SAC with
# drl's reward, networks, discount and batch, and the LMI controller alone. Trained under
# the Beta disturbance; tested without it (where the filter's guarantee on the linear
# model is closest to the plant) and with it (the authors' test).
# Exploration: every learning agent explores with Gaussian noise of std 0.2 on its DRL
# action (docs/scenarios.md, measured in scenarios/trials/); the authors ran none.
version: 1
name: cartpole_safe_baselines
description: Cart-pole, Phy-DRL against DRL, simplex and CBF filter around DRL, SB3 SAC and LMI
plant: cartpole
agents:
  - agent: phydrl
    options: {exploration_noise: 0.2}
  - agent: drl
    options: {exploration_noise: 0.2}
  - agent: simplex
    label: simplex_drl
    options:
      inner: {agent: drl, options: {exploration_noise: 0.2}}
  - agent: cbf_filter
    label: cbf_drl
    options:
      inner: {agent: drl, options: {exploration_noise: 0.2}}
  - agent: sb3
    label: sb3_sac
    options:
      algorithm: SAC
      hyperparameters: {gamma: 0.4, batch_size: 128, learning_starts: 128}
      policy_kwargs: {net_arch: [128, 128, 128]}
  - agent: lmi
seeds: [0, 1, 2, 3, 4, 5]   # six paired seeds: the fewest at which the exact paired test can reach p < 0.05
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
  terminate_on_violation: true
test:
  - name: nominal
    variations: {}
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
evaluation:
  episodes: 10
  # the grid at the last checkpoint only: six agents (SB3's SAC the slowest) at the full
  # budget then fit about an hour on one core; steps-to-safe comes from the Ω starts
  envelope_grid: {states: [x, theta], size: 80, steps: 150, every_checkpoint: false}
