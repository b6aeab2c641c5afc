# The paper's Fig. 4 (METHOD §5) in one run: both halves, wet_road.yaml and
# snow_road.yaml, which train alike (snow, 0.5 m/s) and test on the same safe-region
# map, differing only in their two written-out conditions. Here the four conditions
# share one training and one map per agent and seed, at about half the two runs' cost
# (85.9 min with --workers 2 on two free cores, 2026-12-25). The trainings are the
# halves' (an evaluation never draws from the training's generators), and so are the
# snow conditions' numbers, which come first here as in snow_road.yaml. The wet
# conditions and the map are other starts of the same law: an evaluation's generators
# are keyed by (run seed, condition index, episode), and they sit two places further
# down than in wet_road.yaml (docs/results/a1_fig4.md, "Both roads in one run"). The
# friction values and their sources: snow_road.yaml's header.
version: 1
name: a1_fig4
description: A1 trained on snow at 0.5 m/s; tested on snow at 1.0 and 0.5 m/s and on a wet road at -1.4 and -0.4 m/s (Fig. 4)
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
    parameters: {friction: 0.25, assumed_friction: 0.45, velocity_command: 0.5}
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
  # the safe-region map of snow_road.yaml and wet_road.yaml
  parameters:
    friction: [0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
    velocity_command: [-1.5, -1.0, -0.5, 0.5, 1.0, 1.5]
  labels: {friction: mu, velocity_command: v}
  variations: {parameters: {assumed_friction: 0.45}}
evaluation:
  episodes: 5
  episode_steps: 500
  trajectories: 1
