# Paper Fig. "temp2": instantaneous coverage Cov(t) (eq. 9) over a 200 ms stretch.
name: instantaneous_trace
notebook: instantaneous_trace.ipynb
methods: [grid, lp, rl, lp_rl, decay_greedy]    # curves
n_devices: 100                    # N (paper: 100)
fov_deg: 60.0
f_max: 0.1                        # paper: 10^-1
start_s: 5.0                      # the stretch starts here: batteries start empty at t = 0 and are
                                  # warm after about 1 s (the buffer's random walk mixes), horizon 10 s
duration_s: 0.2                   # paper: 200 ms
plot_run: 0                       # the Monte Carlo run whose trace is drawn; the table uses all runs
# The deployments are those of Fig. "temp1" at this f_max (same training keys), re-operated with
# this figure's own phases and harvests, mc_runs times.
