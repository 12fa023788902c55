# For tests: seconds, not meaningful numbers.
name: tiny
resolution_m: 0.5
mc_runs: 2
densities: [0.02, 0.25]
