# Fig. 4 protocol of the paper (METHOD §5), snow half: train on a snow road at
# 0.5 m/s, test on snow at 1.0 and 0.5 m/s. wet_road.yaml is the wet half; both train
# under the same condition.
#
# Floor friction (`friction`: MuJoCo's sliding friction, written into the floor and
# all four feet, so it is the coefficient in force; a foot pressed by its load holds
# below it and slides above it, as in Coulomb's law):
#   snow 0.25, wet 0.30 (wet_road.yaml), nominal 0.6 (a1_latency.yaml).
# Sources:
#   - the authors' code (HP-CAO/phy_rl at c10355e, lib/env/locomotion/envs/a1_env.py):
#     PyBullet floor lateral friction 0.6, with 0.575 and 0.44 commented out as the
#     lower values they tried; their stance QP assumes mu = 0.45
#     (lib/env/locomotion/agents/whole_body_controller/qp_torque_optimizer.py);
#   - peak tyre-road friction, J. Y. Wong, "Theory of Ground Vehicles", 4th ed.,
#     Wiley 2008, Table 1.3: dry asphalt 0.8-0.9, wet asphalt 0.5-0.7, packed snow 0.2,
#     ice 0.1;
#   - wet pavement as road design assumes it: AASHTO, "A Policy on Geometric Design of
#     Highways and Streets", a braking deceleration of 3.4 m/s^2 (0.35 g) for the
#     stopping sight distance on wet roads.
# Snow 0.25 lies between packed snow under a tyre (0.2) and the authors' lowest floor
# (0.44): a rubber foot pressed into snow grips a little better than a rolling tyre.
# Wet 0.30 lies a little below the wet-road design value (0.35): a smooth rubber ball
# on a wet surface grips less than a treaded tyre. Both sit below the authors' 0.44
# because in this simulator the model-based controller alone (the convex MPC) walks
# every command of the protocol on friction 0.4 and more (a1_sweep.yaml): roads of 0.44
# would not tell agents apart. Where in these ranges the values fall was chosen by
# measurement (below), so that the training condition walks and the test conditions
# span "lmi walks" to "lmi falls".
#
# The controller's friction belief (`assumed_friction`, the mu of its MPC's friction
# pyramid) is a design input, the same on every road: 0.45, the authors' QP value. On
# snow it over-trusts the floor. Measured with `lmi` alone in a1_sweep.yaml (3 episodes
# of 20 s per condition from the task's reset range, run seed 0): on snow it walks at
# 0.5 m/s (the training condition: 0 of 3 fall) and falls at 1.0 m/s (3 of 3 roll
# beyond 30 degrees), so the test conditions span "lmi walks" (snow_0.5) to "lmi
# falls" (snow_1.0). On 0.4 and more it falls at 1.0 m/s on none.
version: 1
name: snow_road
description: A1 trained on snow at 0.5 m/s; tested on snow at 1.0 and 0.5 m/s (Fig. 4)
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
