# Evaluation-resolution study (README "Configuration and profiles"): the same deployments and the
# same activity counts evaluated at several grid spacings h, against the paper's 1 cm.
name: resolution_study
methods: [grid, lp, decay_greedy]       # deterministic methods (no training): the study is about the grid
resolutions_m: [0.2, 0.1, 0.05, 0.02, 0.01]
reference_m: 0.01                        # the paper's resolution
scenarios:
  - {fov_deg: 60.0, f_max: 0.001, density: 0.05}
  - {fov_deg: 60.0, f_max: 0.1, density: 0.25}
  - {fov_deg: 60.0, f_max: 0.01, density: 1.0}
  - {fov_deg: 180.0, f_max: 0.01, density: 0.25}
  - {fov_deg: 360.0, f_max: 0.001, density: 0.25}
  - {fov_deg: 360.0, f_max: 0.1, density: 0.05}
