# The 8-cell grid of `make perf` (executor scaling): 2 learning agents x 4 seeds on the
# cart-pole, each cell a few seconds of training and evaluation.
version: 1
name: perf_grid8
description: Executor scaling benchmark, 8 equal cells
plant: cartpole
agents:
  - agent: drl
  - agent: phydrl
seeds: [0, 1, 2, 3]
budget:
  total_steps: 4000
  eval_interval: 2000
  smoke: {total_steps: 4000, eval_interval: 2000}
train:
  variations: {beta_disturbance: {}}
test:
  - name: beta
    variations: {beta_disturbance: {}}
evaluation:
  episodes: 2
  episode_steps: 300
