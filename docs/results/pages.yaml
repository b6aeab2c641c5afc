# The results pages of docs/results/ and the scenario runs behind each, read by
# `make paper` and tests/test_results_page.py. `make paper` runs (or resumes) every
# scenario at its full budget, then writes its block into the page:
#   python -m benchmark report <run folder> --out docs/results/<page>.md
# `certify: true`: `benchmark certify` the run before its block is written.
# A page with no scenarios holds figures that no run folder has (make perf's printout).
cartpole_authors:
  - scenario: scenarios/cartpole_authors.yaml
drl_trials:
  - scenario: scenarios/trials/drl_agent_options.yaml
  - scenario: scenarios/trials/drl_reward_P.yaml
  - scenario: scenarios/trials/drl_no_termination.yaml
  - scenario: scenarios/trials/drl_authors_wrapped.yaml
  - scenario: scenarios/trials/drl_authors_terminate.yaml
  - scenario: scenarios/trials/exploration_phydrl.yaml
cartpole_nominal:
  - scenario: scenarios/cartpole_nominal_8seeds.yaml
  - scenario: scenarios/perf/nominal_study.yaml
cartpole_mismatch:
  - scenario: scenarios/cartpole_mismatch.yaml
a1_sweep:
  - scenario: scenarios/a1_sweep.yaml
a1_fig4:
  - scenario: scenarios/wet_road.yaml
  - scenario: scenarios/snow_road.yaml
  - scenario: scenarios/a1_fig4.yaml
a1_safe_region:
  - scenario: scenarios/wet_road.yaml
  - scenario: scenarios/a1_friction_curriculum.yaml
safe_baselines:
  - scenario: scenarios/cartpole_safe_baselines.yaml
sb3_td3:
  - scenario: scenarios/trials/td3_sb3_vs_drl.yaml
cartpole_actuator:
  - scenario: scenarios/cartpole_actuator.yaml
lane_wet_road:
  - scenario: scenarios/lane_wet_road.yaml
suspension_rough_road:
  - scenario: scenarios/suspension_rough_road.yaml
suspension_iso_road:
  - scenario: scenarios/suspension_iso_road.yaml
drone_wind:
  - scenario: scenarios/drone_wind.yaml
certified_invariance:
  - scenario: scenarios/cartpole_authors.yaml
    certify: true
  - scenario: scenarios/cartpole_nominal.yaml
    certify: true
batched_evaluation: []
drl_differential:
  - scenario: scenarios/trials/drl_authors_networks.yaml
