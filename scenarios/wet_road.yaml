# Fig. 4 protocol of the paper (METHOD §5), wet half: train on a snow road at
# 0.5 m/s, test on a wet road at -1.4 and -0.4 m/s (walking backwards). snow_road.yaml
# is the snow half, under the same training condition; its header gives the sources
# of the friction values (snow 0.25, wet 0.30, nominal 0.6) and why they were chosen.
#
# Wet 0.30 (a little below the wet-road design friction of 0.35 g, AASHTO; below the
# tyre figures for wet asphalt, 0.5-0.7, Wong 2008, Table 1.3).
#
# The controller assumes mu = 0.45 on every road (`assumed_friction`, the authors' QP
# value), a design input apart from the floor: on the wet road it over-trusts the
# floor by 0.15. Measured with `lmi` alone in a1_sweep.yaml (3 episodes of 20 s per
# condition from the task's reset range, run seed 0): at -0.4 m/s it walks (0 of 3
# fall), at -1.4 m/s it falls (3 of 3), so the test conditions span "lmi walks"
# (wet_-0.4) to "lmi falls" (wet_-1.4). On 0.35 it walks at -1.4 m/s (0 of 3 fall):
# the boundary lies between the two.
version: 1
name: wet_road
description: A1 trained on snow at 0.5 m/s; tested on a wet road at -1.4 and -0.4 m/s (Fig. 4)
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
  - name: wet_-1.4
    variations: {parameters: {friction: 0.30, assumed_friction: 0.45, velocity_command: -1.4}}
  - name: wet_-0.4
    variations: {parameters: {friction: 0.30, assumed_friction: 0.45, velocity_command: -0.4}}
test_grid:
  # the safe-region map (issue 29): floor friction x velocity command, named
  # mu<friction>_v<command> (mu0.3_v-1.0), evaluated at the last checkpoint; the
  # controller's friction belief stays the authors' 0.45 in every cell
  parameters:
    friction: [0.25, 0.3, 0.35, 0.4, 0.5, 0.6]
    velocity_command: [-1.5, -1.0, -0.5, 0.5, 1.0, 1.5]
  labels: {friction: mu, velocity_command: v}
  variations: {parameters: {assumed_friction: 0.45}}
evaluation:
  episodes: 5
  episode_steps: 500
  trajectories: 1
