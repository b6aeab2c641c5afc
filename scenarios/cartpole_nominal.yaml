# The authors' cart-pole setting (METHOD §3, §4, §6): train under the Beta disturbance,
# test under it from random starts and on the 80x80 envelope grid.
version: 1
name: cartpole_nominal
description: Cart-pole, the authors' setting (Beta disturbance in training and test)
plant: cartpole
agents:
  - agent: phydrl
  - agent: drl
  - agent: mbdrl
  - agent: lmi
seeds: [0, 1, 2]
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
  terminate_on_violation: true
test:
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 80, steps: 150}
