# Ablation of the grid baseline's open choices (README "Grid baseline"). Each variant overrides
# conf/method/grid.yaml; 'default' changes nothing.
name: grid_ablation
scenarios:
  - {fov_deg: 60.0, f_max: 0.001, density: 0.2}
  - {fov_deg: 60.0, f_max: 0.1, density: 0.2}
  - {fov_deg: 180.0, f_max: 0.001, density: 0.2}
  - {fov_deg: 180.0, f_max: 0.1, density: 0.2}
  - {fov_deg: 360.0, f_max: 0.001, density: 0.2}
  - {fov_deg: 360.0, f_max: 0.01, density: 0.05}
variants:
  default: {}
  orientation=rotating: {orientation: rotating}
  lattice=triangular: {lattice: triangular}
  fill=row_major: {fill: row_major}
  orientation=inward: {orientation: inward}
  orientation=random: {orientation: random}
  phase=aligned: {phase: aligned}
  phase=staggered: {phase: staggered}
  t_on_tti=10: {t_on_tti: 10}
  duty_cycle_fraction=0.9: {duty_cycle_fraction: 0.9}
