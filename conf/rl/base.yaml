# Shared settings of the RL method and the LP+RL hybrid (paper Secs. IV-B, IV-D). The paper gives
# the algorithm, not these numbers; each is ours (README "RL and LP+RL").
mu: 1.0                      # reward weight of coverage, eq. (11)
gamma: 0.99                  # discount per step of reward_step, eq. (12)
reward_step: window          # window: r_w = (1 - mean_j n_j(w)/W) + mu EffCov(w) per event window, gamma per window (our
                             # reading, the figures' metric); tti: eq. (11) as written, r(t) = (1 - mean_j delta_j(t))
                             # + mu Cov(t) per TTI, gamma per TTI (Cov(t) is about 1/50 of EffCov: README "RL and LP+RL")
episodes: 960                # at most this many episodes (early_stop may end sooner)
batch_episodes: 16           # episodes simulated together per gradient step (baseline = their mean return)
early_stop: false            # true: stop once eq. (16) holds on the latest final_window; with 1 % it fires at once (README)
learning_rate: 0.3            # Adam on the logits
move_step_m: 0.5             # position move step
max_offset_steps: 2          # offsets in {-2..2} x {-2..2} steps from the start (25 moves)
orientation_step_deg: null   # null: FoV / 2 (one orientation at 360 deg)
duty_levels: 5               # duty cycle in f_max * {0, 1/4, 1/2, 3/4, 1}
init_logit: 6.0              # logit bonus of the starting configuration (grid or LP): local exploration (4 until
                             # 2026-12-24: README "RL and LP+RL", "Coverage and time against the episode budget")
training_resolution_m: 0.5   # coarse grid used during training; the result is evaluated on the profile's
training_horizon_s: 3.0      # simulated time per episode (from empty batteries)
smoothing_window: 16         # eq. (16): moving average of the episode returns
final_window: 32             # eq. (16): r_ref = mean smoothed return over the last episodes
patience: 10                 # eq. (16): consecutive episodes within tolerance
tolerance: 0.01              # eq. (16): 1 %
t_on_tti: 1                  # static pattern of the deployed devices, as for grid and LP
phase: random
energy_sampler: window_chain # requests: one uniform per request (Binomial harvests between requests); window_chain: devices
                             # of an integer period P dividing W draw each window's (activations, battery after) at once
                             # from its exact law given the battery before (the same distribution; README "RL and LP+RL")
chain_min_requests: 20       # window_chain only for devices with at least this many requests per window (W / P)
learner: numpy               # numpy: REINFORCE's gradient written out and Adam as torch.optim.Adam writes it (0.03 s of
                             # learning per training in make bench, from 0.13 s); torch: autograd and torch.optim.Adam (README)
device: cpu                  # cpu | auto (learner: torch only: CUDA for the policy when present; the environment is numpy)
torch_threads: 1             # torch intra-op threads while training (0: torch's default). The tensors are N x 25; with
                             # torch's 2 threads next to a 2-job sweep the learning step took 15x longer (README)
