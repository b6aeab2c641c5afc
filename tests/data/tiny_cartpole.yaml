# A tiny scenario for the runner's tests: seconds, not minutes.
version: 1
name: tiny_cartpole
description: Tiny cart-pole run for tests
plant: cartpole
agents:
  - agent: lmi
  - agent: drl
seeds: [0, 1]
budget:
  total_steps: 400
  eval_interval: 200
  smoke: {total_steps: 200, eval_interval: 100, seeds: [0]}
train:
  variations:
    beta_disturbance: {}
  episode_steps: 200
test:
  - name: beta
    variations: {beta_disturbance: {}}
  - name: delay
    variations: {actuation_latency: {steps: 2, random: true}}
evaluation:
  episodes: 2
  episode_steps: 100
  envelope_grid: {states: [x, theta], size: 4, steps: 30}
  trajectories: 1
