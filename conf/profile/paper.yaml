# The paper's sweep: 150 Monte Carlo runs over rho in [0.01, 1] per m^2.
name: paper
resolution_m: 0.05          # evaluation grid spacing h (paper: 0.01); see README "Configuration and profiles"
mc_runs: 150                # each run redraws phases and harvests
training_runs: 10           # RL / LP+RL trained with 10 seeds per scenario, 15 operation runs each
densities: [0.01, 0.025, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0]
method_overrides: {}
