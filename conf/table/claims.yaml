# The claims check: each quantitative or ordinal claim of the paper (abstract, Sec. V, conclusion),
# the paper's value, ours under the active profile, and a verdict computed by the rule below.
# The tolerances are ours (the paper gives none); they are written into figures/claims.md.
name: claims
majority: 0.9            # an ordinal claim "A above B everywhere" holds if it holds in >= 90 % of the scenarios
ratio_tolerance: 0.1     # "up to 2x": reproduced if our largest ratio is >= 2 x (1 - 0.1)
coverage_tolerance: 0.02 # a coverage range such as 0.69-0.71: reproduced if ours lies within +-0.02 of it
runtime_saving_tolerance: 0.1   # "89 % less time": reproduced if ours is >= 89 % - 10 points
convergence_ratio_tolerance: 0.5  # "10x faster to converge": reproduced if ours is >= 10 x (1 - 0.5)
moderate_target: 0.3     # "moderate and high coverage targets" (min density): the targets from 30 % up
noticeable_ratio: 0.1    # "noticeably larger" densities, "considerably smaller" peaks: by at least 10 %
