# Fig. 4 protocol of the paper (METHOD §5), wet half: train on a snow road at
# 0.5 m/s, test on a wet road at -1.4 and -0.4 m/s (walking backwards).
# Friction coefficients (MuJoCo sliding friction of feet and floor, set together):
#   snow 0.30, wet 0.55, from the peak tyre-road friction tables in J. Y. Wong,
#   "Theory of Ground Vehicles", 4th ed., Wiley 2008, Table 1.3 (asphalt dry 0.8-0.9,
#   wet 0.5-0.7; snow, packed 0.2; ice 0.1), moved toward the rubber-foot values seen in
#   related A1 code (nominal 0.6-1.0, icy 0.35-0.44): a rubber foot bites into snow
#   better than a tyre rolls on it, so snow sits between the tyre figure and "icy".
version: 1
name: wet_road
description: A1 trained on snow at 0.5 m/s; tested on a wet road at -1.4 and -0.4 m/s (Fig. 4)
plant: a1
agents:
  - agent: phydrl
  - agent: drl
  - agent: mbdrl
  - agent: lmi
seeds: [0, 1, 2]
budget:
  total_steps: 20000
  eval_interval: 5000
  smoke: {total_steps: 200, eval_interval: 200, seeds: [0], eval_episodes: 1}
train:
  variations:
    parameters: {friction: 0.30, velocity_command: 0.5}
  terminate_on_violation: true
test:
  - name: wet_-1.4
    variations: {parameters: {friction: 0.55, velocity_command: -1.4}}
  - name: wet_-0.4
    variations: {parameters: {friction: 0.55, velocity_command: -0.4}}
evaluation:
  episodes: 5
  episode_steps: 500
  trajectories: 1
