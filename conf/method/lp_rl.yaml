# LP+RL (paper Sec. IV-D): REINFORCE from the LP method's deployment and duty cycles.
defaults:
  - /rl@_here_: base
  - lp@init
  - _self_
name: lp_rl
