# For tests: seconds, not meaningful numbers.
name: tiny
resolution_m: 0.5
mc_runs: 2
training_runs: 1
densities: [0.02, 0.25]
method_overrides:
  lp: {optimisation_resolution_m: 1.0}
  decay_greedy: {optimisation_resolution_m: 0.5, selection_resolution_m: null}
  rl: {episodes: 32, training_horizon_s: 1.0, training_resolution_m: 1.0}
  lp_rl: {episodes: 32, training_horizon_s: 1.0, training_resolution_m: 1.0, init: {optimisation_resolution_m: 1.0}}
