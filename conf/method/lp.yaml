# The LP method (paper Sec. IV-C). The paper gives the model, not these numbers; each is ours:
name: lp
candidate_spacing_m: null       # candidate positions: cell centres of a lattice of this spacing; null: the rule below
orientation_step_deg: null      # null: FoV with the coarse lattice (60 deg -> 6), FoV / 2 with the fine one (180 -> 4, 360 -> 1)
coarse_spacing_m: 2.0           # the rule (candidate_spacing_m null): this lattice (100 sites on 20 x 20 m) with orientations
                                # every FoV where it divides the region and gives at least min_candidates_per_m2
                                # configurations per m^2, else fine_spacing_m with orientations every FoV / 2. On the
                                # paper's region: coarse at FoV 60 (M = 600), fine at 180 and 360 (1,600 and 400); the
                                # coarse set is 3-14x faster at FoV 60 (median 5x), mean coverage +0.006 (README "LP method")
fine_spacing_m: 1.0             # the fine lattice (400 sites on 20 x 20 m); candidate_spacing_m=1.0 was the default until 2026-12-24
min_candidates_per_m2: 1.0      # M >= this x region area: the paper's densest scenario (1 device per m^2) finds M >= N
optimisation_resolution_m: 0.5  # coarse grid of the P points of a_{i,m} (1,600 points; 0.25 m makes the IPM 10-20x slower, README)
cost_per_device: 1.0            # c_m, the same for every candidate configuration
budget: null                    # C_budget; null: N * cost_per_device (N devices)
one_per_position: false         # eq. (13) as written allows co-located configurations; true adds the grouping constraint
exact_milp: false               # true: solve eq. (13) exactly (HiGHS B&B) instead of Algorithm 1
milp_time_limit_s: 60.0         # time limit of the exact MILP; the optimality gap is reported
lp_solver: highs-ipm            # linprog method for the relaxation
lp_crossover: true              # false (highs-ipm only): stop at the interior-point optimum, no crossover to a vertex:
                                # 0.2 s instead of 0.75 s at N = 100, FoV 60, but x* then spreads over the optimal face
                                # and the greedy's coverage falls (81 quick scenarios, random tie-break: mean -0.021,
                                # down to -0.124); README "LP method"
tie_break: random               # Algorithm 1's ties after x* (the paper says no more): random (an order drawn from
                                # the run's training seed, so the LP method is optimised profile.training_runs times)
                                # or coordinates (lowest x, y, orientation: deterministic, but it packs the devices
                                # that add no binary coverage at the low-x edge); README "LP method"
k_avg_fraction: 1.0             # K_avg = k_avg_fraction * N * f_max (the fleet's energy-neutral activity)
t_on_tti: 1                     # static pattern of the deployed devices, as for the grid
phase: random
