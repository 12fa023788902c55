# Grid + static duty cycling (paper Sec. IV-A). The paper leaves these open; see README "Grid baseline".
name: grid
lattice: square             # square | triangular
fill: centered              # centered | row_major  (last, partly filled row)
orientation: aligned        # aligned | rotating | inward | random (aligned: best mean in the ablation, README)
duty_cycle_fraction: 1.0    # f_j = duty_cycle_fraction * f_max (1 = energy-neutral on average)
t_on_tti: 1                 # burst length of the (t_on, t_off) pattern
phase: random               # random | aligned | staggered (redrawn per Monte Carlo run when random)
