# python -m aiotlib optimize method=grid scenario.fov_deg=60 scenario.f_max=0.1 scenario.n_devices=100 seed=0 output=dep.json
defaults:
  - scenario: paper
  - method: grid
  - profile: quick
  - _self_
seed: 0
output: deployment.json
