# RL (paper Sec. IV-B): REINFORCE from the grid deployment. Settings in conf/rl/base.yaml.
defaults:
  - /rl@_here_: base
  - grid@init
  - _self_
name: rl
