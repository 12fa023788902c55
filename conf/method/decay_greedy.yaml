# This project's method (README "Beyond the paper"): lazy greedy + 1-swaps on the decay-aware expected
# coverage, one device per site, and a battery-aware (deferred) schedule. Each number is ours:
name: decay_greedy
candidate_spacing_m: 0.5        # candidate sites: cell centres of a 0.5 m lattice (1,600 sites on 20 x 20 m)
orientation_step_deg: null      # null: FoV / 4 (60 deg -> 24 orientations, 180 -> 8, 360 -> 1)
optimisation_resolution_m: 0.25 # grid of the objective's points (0.5 m misses thin FoV-60 sectors: 0.905 vs 0.966 at N = 100, f_max = 0.1)
one_per_site: true              # at most one device per site (a partition matroid: greedy is a 1/2-approximation)
local_search_rounds: 2          # rounds of 1-swaps after the greedy (0: greedy only); each never lowers the objective
swap_radius_m: 3.0              # a swap moves a device to a candidate within this distance (null: anywhere)
grid_start: true                # also run the swaps from the paper's grid layout (its sites become candidates); keep the best
selection_resolution_m: 0.05    # rank the two local optima and the grid layout on this finer grid (null: the 0.25 m one)
selection_margin: 0.005         # ... those within this objective of the best (the 0.25 m grid's error on a sector's area)
schedule: deferred              # deferred: periodic at f_max, a refused request served as soon as the battery allows
                                # | energy_greedy: ask every TTI | static: periodic at f_max (the paper's pattern)
t_on_tti: 1                     # used by schedule=static
phase: random                   # used by schedule=static
