# A tiny A1 scenario for tests: the lmi agent only, a few seconds of walking.
version: 1
name: tiny_a1
description: Tiny A1 run for tests
plant: a1
agents:
  - agent: lmi
seeds: [0]
budget:
  total_steps: 0
  eval_interval: 100
  smoke: {total_steps: 0, eval_interval: 100}
train:
  variations: {parameters: {velocity_command: 0.5}}
test:
  - name: nominal
    variations: {parameters: {velocity_command: 0.5}}
evaluation:
  episodes: 1
  episode_steps: 60
  trajectories: 1
