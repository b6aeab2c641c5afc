# The docs site: `make docs` builds it (mkdocs build --strict, into build/site/),
# `make docs-serve` serves it at http://127.0.0.1:8000.
site_name: phydrl-bench
site_description: A benchmark harness for physics-regulated deep reinforcement learning (Phy-DRL)
docs_dir: docs
site_dir: build/site
exclude_docs: |
  results/pages.yaml
theme:
  name: material
  features:
    - navigation.sections
    - navigation.top
    - content.code.copy
    - search.highlight
markdown_extensions:
  - admonition
  - attr_list
  - tables
  - toc:
      permalink: true
  - pymdownx.superfences
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
validation:
  omitted_files: warn
  absolute_links: warn
  unrecognized_links: warn
  anchors: warn
nav:
  - Home: index.md
  - Scenarios and protocol: scenarios.md
  - Metrics and tables: metrics.md
  - Agents: agents.md
  - Plants: plants.md
  - Running: running.md
  - Architecture: architecture.md
  - Development: development.md
  - Results:
      - results/index.md
      - Reproducing the paper: results/cartpole_authors.md
      - Why pure DRL learns nothing: results/drl_trials.md
      - drl against the authors' code: results/drl_differential.md
      - cartpole_nominal: results/cartpole_nominal.md
      - cartpole_mismatch: results/cartpole_mismatch.md
      - The A1 sweep: results/a1_sweep.md
      - The A1 on snow and wet (Fig. 4): results/a1_fig4.md
      - The A1's safe region: results/a1_safe_region.md
      - Safe baselines: results/safe_baselines.md
      - SB3 TD3 against drl: results/sb3_td3.md
      - cartpole_actuator: results/cartpole_actuator.md
      - lane_wet_road: results/lane_wet_road.md
      - suspension_rough_road: results/suspension_rough_road.md
      - suspension_iso_road: results/suspension_iso_road.md
      - drone_wind: results/drone_wind.md
      - Certified invariance: results/certified_invariance.md
      - Batched evaluation: results/batched_evaluation.md
