# Paper Fig. "min_density": minimum device density reaching each mean-effective-coverage target,
# FoV 180 deg, 3 x 3 panels (rows t_ev, columns f_max).
name: min_density
notebook: min_density.ipynb
fov_deg: 180.0                    # one FoV, as in the paper's figure
t_ev_s: [1.0, 0.1, 0.01]          # rows, top to bottom (t_ev = 1 s is coverage_vs_density's FoV 180 column)
f_max: [0.001, 0.01, 0.1]         # columns
methods: [grid, lp, rl, lp_rl, decay_greedy]    # curves; the bounds are always drawn
# Coverage targets on the x-axis, each in (0, 1]. Derived from the coverage curves after the sweep,
# so changing them (or `interpolation`) recomputes nothing.
targets: [0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9]
# How the minimum density is read off the Monte Carlo mean coverage c(rho) of the sweep:
#   linear: the first sweep density rho_k with c(rho_k) >= target, moved back linearly between
#           (rho_{k-1}, c_{k-1}) and (rho_k, c_k) to where the segment meets the target;
#   none:   rho_k itself (a staircase on the sweep's densities).
# Either way a target reached only at the smallest density gives that density (no extrapolation),
# and a target never reached within the sweep is reported as "not reached" (drawn as such).
interpolation: linear
# The density sweep of this figure, per profile; a profile not listed uses profile.densities.
# Quick: fewer points than the profile's nine, since a t_ev = 10 ms evaluation has 1000 windows
# per horizon (measured: about 9 s per method and run set at rho = 1, f_max = 0.1).
densities_for_profile:
  quick: [0.01, 0.03, 0.1, 0.3, 1.0]
