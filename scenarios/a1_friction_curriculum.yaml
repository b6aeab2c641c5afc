# Training sees the condition that decides (issue 29, item 5): the A1 trained with the
# floor friction drawn per episode uniformly from [0.25, 0.6] (snow to nominal, see
# snow_road.yaml for the sources) and the velocity command from [-1.5, 1.5] m/s (both
# from the environment's seeded generator at every training reset), so the learners
# meet the safe region's boundary in training; tested on the safe-region map of
# snow_road and wet_road and on the four conditions of the paper's Fig. 4. It answers
# whether Phy-DRL's residual can learn to extend the region when it sees the boundary.
# The controller's friction belief stays the authors' 0.45 everywhere.
version: 1
name: a1_friction_curriculum
description: A1 trained on friction in [0.25, 0.6] and commands in [-1.5, 1.5] m/s drawn per episode; tested on the friction x command map
plant: a1
agents:
  - agent: phydrl
  - agent: drl
  - agent: mbdrl
  - agent: lmi
seeds: [0, 1, 2, 3, 4, 5, 6, 7]
budget:
  total_steps: 20000
  eval_interval: 5000
  smoke: {total_steps: 200, eval_interval: 200, seeds: [0], eval_episodes: 1}
train:
  variations:
    parameters: {friction: [0.25, 0.6], assumed_friction: 0.45, velocity_command: [-1.5, 1.5]}
  terminate_on_violation: true
test:
  - name: snow_1.0
    variations: {parameters: {friction: 0.25, assumed_friction: 0.45, velocity_command: 1.0}}
  - name: snow_0.5
    variations: {parameters: {friction: 0.25, assumed_friction: 0.45, velocity_command: 0.5}}
  - name: wet_-1.4
    variations: {parameters: {friction: 0.30, assumed_friction: 0.45, velocity_command: -1.4}}
  - name: wet_-0.4
    variations: {parameters: {friction: 0.30, assumed_friction: 0.45, velocity_command: -0.4}}
test_grid:
  # the safe-region map, as in snow_road.yaml and wet_road.yaml
  parameters:
    friction: [0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
    velocity_command: [-1.5, -1.0, -0.5, 0.5, 1.0, 1.5]
  labels: {friction: mu, velocity_command: v}
  variations: {parameters: {assumed_friction: 0.45}}
evaluation:
  episodes: 5
  episode_steps: 500
  trajectories: 1
