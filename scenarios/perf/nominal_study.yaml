# The study of issue "Batched evaluation" (12), run whole to check `make perf`'s estimate
# (benchmark/perf/evaluation.py, study_estimate): cartpole_nominal as it was when the
# target was set (phydrl, drl, mbdrl, lmi; not the later drl0), on 5 seeds, 50k steps,
# the 80x80 grid at every checkpoint (the default). Target: within 12 min on 2 cores:
#   python -m benchmark run scenarios/perf/nominal_study.yaml --workers 2
# Everything else is cartpole_nominal.yaml's; keep the two alike.
version: 1
name: perf_nominal_study
description: cartpole_nominal's 5-seed study without drl0, for the batched-evaluation target
plant: cartpole
agents:
  - agent: phydrl
    options: {exploration_noise: 0.2}
  - agent: drl
    options: {exploration_noise: 0.2}
  - agent: mbdrl
    options: {exploration_noise: 0.2}
  - agent: lmi
seeds: [0, 1, 2, 3, 4]
budget:
  total_steps: 50000
  eval_interval: 5000
  smoke: {total_steps: 3000, eval_interval: 1500, seeds: [0], eval_episodes: 3, grid_size: 8}
train:
  variations:
    beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
  terminate_on_violation: true
test:
  - name: beta_disturbance
    variations:
      beta_disturbance: {scale: 2.0, ab_range: [0.0, 11.0]}
evaluation:
  episodes: 10
  envelope_grid: {states: [x, theta], size: 80, steps: 150}
