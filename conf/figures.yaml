# python -m aiotlib.experiments.run_figures [profile=quick|paper] [figures=[coverage_vs_density]]
defaults:
  - scenario: paper
  - profile: quick
  - paths: default
  - method@methods.grid: grid
  - method@methods.lp: lp
  - method@methods.rl: rl
  - method@methods.lp_rl: lp_rl
  - figure@figure_configs.coverage_vs_density: coverage_vs_density
  - table@table_configs.grid_ablation: grid_ablation
  - table@table_configs.runtime: runtime
  - table@table_configs.paper_tables: paper_tables
  - _self_
seed: 0
figures: [coverage_vs_density]    # which figures to (re)build, in order
tables: [grid_ablation, runtime, paper_tables]  # tables written under figures/
kernel_name: aiot-coverage        # Jupyter kernel registered by the Makefile
