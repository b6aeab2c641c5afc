# The certificate benchmark of `make perf` (issue "Certified invariance", target: `lmi`
# 100 % certified on the linear model in <= 10 s): the LMI controller of the authors'
# fixed design (F_s, P_s of scenarios/plants/cartpole_authors.yaml), which keeps |F s|
# within the 15 N clip on Ω, so the LMI itself proves Ω invariant without disturbance.
# Nothing trains; `make perf` certifies both rows with `--disturbance 0`.
version: 1
name: perf_certify_lmi
description: Certificate benchmark, the LMI controller of the authors' design
plant: ../plants/cartpole_authors.yaml
agents:
  - agent: lmi
    label: lmi_Fs
    options: {residual_gain: false}
  - agent: lmi
    label: lmi_1.2Fs
seeds: [0]
budget:
  total_steps: 0
  eval_interval: 1
  smoke: {total_steps: 0, eval_interval: 1}
test:
  - name: nominal
evaluation:
  episodes: 1
