# The paper's simulation parameters (Table III and Sec. V text); the project's model notes (MODEL.md, not in this
# repository: README "The model" summarises them) fix the rest.
region_m: 20.0              # xi = 20 x 20 m
fov_deg: 60.0               # FoV in {60, 180, 360} deg
r_max_m: 3.0                # maximum sensing radius
eta_per_m: 1.0              # decay of p = exp(-eta r)
harvest_probability: 0.1    # lambda^H
f_max: 0.1                  # maximum energy-neutral duty cycle, {1e-3, 1e-2, 1e-1}
battery_capacity_e_act: 10.0  # E_max in units of E_act (MODEL.md default)
tti_s: 0.001                # TTI = 1 ms
t_ev_s: 1.0                 # event window t_ev
horizon_s: 10.0             # horizon T (MODEL.md default)
n_devices: 100              # N (used when density is null)
density: null               # devices per m^2; when set, N = round(density * region_m^2)
