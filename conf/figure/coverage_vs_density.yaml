# Paper Fig. "results1": mean effective coverage vs device density, 3 x 3 panels.
name: coverage_vs_density
notebook: coverage_vs_density.ipynb
fov_deg: [60.0, 180.0, 360.0]     # columns
f_max: [0.001, 0.01, 0.1]         # rows
methods: [grid, lp, rl, lp_rl, decay_greedy]    # curves; the bound is always drawn
