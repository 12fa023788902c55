# Paper Fig. "complexity" (Sec. V-D): runtime per scenario of the four methods, and the
# convergence of RL and LP+RL (eq. 16), measured on this machine at the representative scenario.
name: runtime_comparison
notebook: runtime_comparison.ipynb
scenario: {n_devices: 100, fov_deg: 60.0, f_max: 0.1, density: null}   # the paper's representative scenario
methods: [grid, lp, rl, lp_rl, decay_greedy]
repeats: 3                          # timed runs per method (the median is plotted); each with its own seed
method_settings: defaults           # defaults: conf/method/* as they are (the paper's per-scenario setting);
                                    # profile: with the profile's method_overrides (e.g. fewer RL episodes)
paper_runtime_s: ${table_configs.runtime.paper_runtime_s}
