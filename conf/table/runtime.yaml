# Runtime per scenario of each method (paper Fig. "complexity" and Sec. V-D), from the coverage sweep.
name: runtime
source: coverage_vs_density          # results table the runtimes are read from
representative: {fov_deg: 60.0, f_max: 0.1, density: 0.25}   # the paper's N = 100 scenario
paper_runtime_s: {grid: 0.091, lp: 1.845, rl: 21.508, lp_rl: 2.373}   # paper Sec. V-D (MATLAB R2023a, i7-12700H laptop)
