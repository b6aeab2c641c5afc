# The harness-overhead run of `make perf`: a mid-size cart-pole run (one seed, the
# authors' evaluation protocol at a 40x40 grid), long enough that the fixed costs
# (design, tables, plots) weigh as they would in a full run.
version: 1
name: perf_overhead
description: Harness overhead benchmark, mid-size cart-pole run
plant: cartpole
agents:
  - agent: phydrl
  - agent: lmi
seeds: [0]
budget:
  total_steps: 20000
  eval_interval: 5000
  smoke: {total_steps: 20000, eval_interval: 5000}
train:
  variations: {beta_disturbance: {}}
test:
  - name: beta
    variations: {beta_disturbance: {}}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 40, steps: 150}
