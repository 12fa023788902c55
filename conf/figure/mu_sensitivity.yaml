# Paper Fig. "sens_cov": mean effective coverage vs the reward weight mu of eq. (11), RL and LP+RL.
name: mu_sensitivity
notebook: mu_sensitivity.ipynb
# The paper does not list its mu values; ours span a factor 32 around the default mu = 1
# (conf/rl/base.yaml), log-spaced. Each must be > 0.
mu: [0.25, 0.5, 1.0, 2.0, 4.0, 8.0]
methods: [rl, lp_rl]              # learning methods only (mu is their reward weight)
scenario:                         # merged into the scenario (conf/scenario/paper.yaml)
  fov_deg: 60.0
  f_max: 0.1
  n_devices: 100                  # the paper's N = 100
  density: null
references: [grid, lp, decay_greedy]  # the starting methods of RL and LP+RL, and ours, drawn as flat lines (no mu)
# Policies trained per (method, mu): min(profile.mc_runs, max(profile.training_runs, this)); null:
# profile.training_runs. The error bars are the std across the profile's mc_runs evaluation runs;
# run r re-operates policy r % training_runs. With one policy (quick: training_runs = 1) they would
# show only the operation's randomness, nearly nil here (about 100 activations per device and window).
min_training_runs: 3
