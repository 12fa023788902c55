# Paper Fig. "temp1": deployment layouts (top) and time-coverage maps (middle, bottom).
name: layouts_time_maps
notebook: layouts_time_maps.ipynb
methods: [grid, lp, rl, lp_rl, decay_greedy]    # columns
n_devices: 100                    # N (paper: 100, i.e. rho = 0.25 per m^2)
fov_deg: 60.0
f_max: [0.01, 0.1]                # map rows; every method is optimised separately for each f_max
layout_f_max: 0.1                 # the top row draws the deployment optimised for this f_max (one of f_max)
map_resolution_m: 0.2             # maps are stored as block means on this grid (a multiple of the
                                  # profile's h; the profile's h when coarser); block means keep the mean
# Monte Carlo: the profile's mc_runs re-operate ONE trained deployment per (f_max, method) (phases and
# harvests redrawn), so each map belongs to the layout drawn above it.
