# Small but honest: every figure with every method in minutes on 2 cores.
name: quick
resolution_m: 0.1           # evaluation grid spacing h (paper: 0.01)
mc_runs: 3                  # Monte Carlo runs per point (paper: 150): each redraws phases and harvests
training_runs: 1            # RL / LP+RL trained once per scenario; the runs re-operate that deployment
densities: [0.01, 0.05, 0.1, 0.2, 0.25, 0.35, 0.5, 0.75, 1.0]   # 0.25: the paper's N = 100
method_overrides: {}        # none: RL and LP+RL train for the defaults' 960 episodes (conf/rl/base.yaml). Until
                            # 2026-12-24 quick had 192, too few to move either from its start with the start's
                            # logit bonus of 6 (README "RL and LP+RL", "Coverage and time against the episode budget")
