# python -m aiotlib.experiments.run_figures [profile=quick|paper] [figures=[coverage_vs_density]]
defaults:
  - scenario: paper
  - profile: quick
  - paths: default
  - method@methods.grid: grid
  - method@methods.lp: lp
  - method@methods.rl: rl
  - method@methods.lp_rl: lp_rl
  - method@methods.decay_greedy: decay_greedy
  - figure@figure_configs.coverage_vs_density: coverage_vs_density
  - figure@figure_configs.min_density: min_density
  - figure@figure_configs.mu_sensitivity: mu_sensitivity
  - figure@figure_configs.layouts_time_maps: layouts_time_maps
  - figure@figure_configs.instantaneous_trace: instantaneous_trace
  - figure@figure_configs.runtime_comparison: runtime_comparison
  - table@table_configs.grid_ablation: grid_ablation
  - table@table_configs.runtime: runtime
  - table@table_configs.paper_tables: paper_tables
  - table@table_configs.resolution_study: resolution_study
  - table@table_configs.claims: claims
  - _self_
seed: 0
figures:                          # which figures to (re)build, in order
  - coverage_vs_density
  - min_density
  - layouts_time_maps
  - instantaneous_trace
  - mu_sensitivity
  - runtime_comparison
tables: [grid_ablation, runtime, paper_tables, resolution_study, claims]  # tables written under figures/ (claims last: it reads the figures)
stale_results: compute           # committed results made by other code or config: compute (say so, then recompute) | plot (say so, plot them)
commit_results: false             # true: copy each figure's finished table into paths.committed_dir (to commit it)
kernel_name: aiot-coverage        # Jupyter kernel registered by the Makefile
