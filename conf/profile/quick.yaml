# Small but honest: every figure in minutes on 2 cores.
name: quick
resolution_m: 0.1           # evaluation grid spacing h (paper: 0.01)
mc_runs: 3                  # Monte Carlo runs per point (paper: 150)
densities: [0.01, 0.05, 0.1, 0.2, 0.25, 0.35, 0.5, 0.75, 1.0]   # 0.25: the paper's N = 100
