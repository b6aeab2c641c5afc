# Issue 32: which of the two network differences from the authors' code keeps drl unsafe in
# their setting. The differential test (docs/results/drl_differential.md) trained our drl in
# the harness from their TensorFlow initial weights on their raw inputs, and it learned
# where cartpole_authors's drl (scaled inputs, torch's initialisation) never does. Here each
# difference alone and both together, in cartpole_authors's setting (their plant, task,
# disturbance law and zero exploration), on 6 paired seeds:
# * input_scaling: false: the networks see [x, x_dot, sin theta, cos theta, theta_dot] as
#   their code feeds them, not [x/5, x_dot/20, sin, cos, theta_dot/40];
# * initialisation: glorot_uniform: Keras's Dense default (U(+-sqrt(6/(fan_in+fan_out))),
#   zero biases), not torch's U(+-1/sqrt(fan_in)) weights and biases.
# Run: python -m benchmark run scenarios/trials/drl_authors_networks.yaml --workers 2
version: 1
name: trial_drl_authors_networks
description: drl in the authors' setting with their raw inputs, their initialisation, or both
plant: ../plants/cartpole_authors.yaml
agents:
  - agent: drl                      # as cartpole_authors runs it
  - agent: drl
    label: drl_raw_glorot           # both: the networks as the authors' code builds and feeds them
    options: {input_scaling: false, initialisation: glorot_uniform}
  - agent: drl
    label: drl_raw                  # their raw inputs, our initialisation
    options: {input_scaling: false}
  - agent: drl
    label: drl_glorot               # their initialisation, our scaled inputs
    options: {initialisation: glorot_uniform}
# 6 seeds: the smallest p of n paired seeds is 2/2^n (docs/metrics.md)
seeds: [0, 1, 2, 3, 4, 5]
budget:
  total_steps: 50000
  eval_interval: 25000
  smoke: {total_steps: 600, eval_interval: 300, seeds: [0], eval_episodes: 2, grid_size: 4}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0], law: authors}
    parameters: {integrator: 1}
  terminate_on_violation: false
test:
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0], law: authors}
      parameters: {integrator: 1}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 80, steps: 150, every_checkpoint: false}
report:
  reference: drl
