"""The RL method (paper Sec. IV-B) and the LP+RL hybrid (Sec. IV-D): centralised episodic REINFORCE.

One readable file, top to bottom (cleanrl style):

* **Policy.** The base station is one agent with a stochastic policy of independent categorical
  softmax distributions per device over (i) a position move, an offset of ``(dx, dy)`` steps of
  ``move_step_m`` from the device's starting position, ``|dx|, |dy| <= max_offset_steps``;
  (ii) the FoV orientation, one of ``360 / orientation_step_deg`` directions (one for FoV 360);
  (iii) the duty-cycle level ``f_max * l / (duty_levels - 1)``, ``l = 0 .. duty_levels - 1``, so it
  never exceeds ``f_max``. The logits are the parameters (float64 arrays); the starting
  configuration (grid for RL, the LP method's deployment and duty cycles for LP+RL) gets a logit
  bonus ``init_logit``, so it is the policy's most likely action at episode 0.
* **Environment.** An episode samples one configuration, operates it for ``training_horizon_s``
  with the paper's model (static pattern at the sampled duty cycles, random phases, Bernoulli
  harvests, batteries from empty, no sensing without energy; ``energy_sampler: window_chain``, the
  default, draws a window's activations of a device whose period divides the window at once from
  their exact law given its battery, the same distribution as request by request) and scores each event window ``w``
  with our reading of eq. (11) on the coarse training grid (``reward_step: window``, the default):
  ``r_w = (1 - mean_j n_j(w) / W) + mu EffCov(w)``, the energy term being the mean fraction of TTIs
  devices spent asleep, and the return ``G = sum_w gamma^w r_w`` (eq. 12). ``reward_step: tti``
  scores eq. (11) as the paper writes it, per TTI, ``r(t) = (1 - mean_j delta_j(t)) + mu Cov(t)``
  with the instantaneous coverage of eq. (9), and ``G = sum_t gamma^t r(t)``: the same energy term,
  but a coverage term about 50 times smaller than EffCov at the paper's scenarios (README).
* **Learning.** ``batch_episodes`` episodes per step are simulated at once (one vectorised
  energy simulation of all their devices); REINFORCE with the batch-mean return as baseline:
  loss ``= -mean_b (G_b - mean G) sum log pi(a_b)``, Adam on the logits. ``learner: numpy`` (the
  default) writes the loss's gradient out, ``-(1/B) sum_b A_b (onehot(a_b) - pi)``, and Adam as
  ``torch.optim.Adam`` does it (:class:`NumpyPolicy`); ``learner: torch`` takes them from autograd and
  ``torch.optim.Adam`` (:class:`TorchPolicy`, with ``device`` and ``torch_threads``). The two agree
  to rounding on the same actions (tested); their samplers differ (numpy's generator, ``torch.multinomial``).
* **Result.** After training the deployment is fixed to the policy's most likely action and the
  learned duty cycles are applied in operation (Sec. IV-D); the per-episode returns give the
  reward curve, and eq. (16) gives the convergence episode.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from aiotlib.config import RLMethodConfig, ScenarioConfig, evaluation_grid, method_from
from aiotlib.errors import ConfigError, check_memory
from aiotlib.methods.lp import fine_orientation_step_deg
from aiotlib.model.coverage import product_factors, sector_table, sparse_footprints_of
from aiotlib.model.deployment import Deployment
from aiotlib.model.energy import EnergyModel, simulate_periodic_counts
from aiotlib.model.geometry import EvaluationGrid, orientation_set
from aiotlib.model.jit import batched_sparse_coverage
from aiotlib.model.operation import draw_phases

# ----------------------------------------------------------------------------------------------
# Convergence (paper eq. 16)
# ----------------------------------------------------------------------------------------------


def smooth(rewards: np.ndarray, window: int) -> np.ndarray:
    """Trailing moving average ``r_bar_ep`` over the last ``window`` episodes (shorter at the start)."""
    r = np.asarray(rewards, dtype=np.float64)
    c = np.concatenate(([0.0], np.cumsum(r)))
    idx = np.arange(1, r.size + 1)
    lo = np.maximum(0, idx - window)
    return (c[idx] - c[lo]) / (idx - lo)


def convergence_episode(
    rewards: np.ndarray, smoothing_window: int = 10, final_window: int = 20, tol: float = 0.01,
    patience: int = 10, eps: float = 1e-5,
) -> int | None:
    """First episode from which the smoothed reward stays within ``tol`` of its final reference.

    Eq. (16): ``|r_bar_ep - r_ref| / max(|r_ref|, eps) <= tol`` for ``patience`` consecutive
    episodes, with ``r_ref`` the mean smoothed reward over the last ``final_window`` episodes.
    Returns the 0-based episode index, or None if no run of ``patience`` such episodes exists or
    the run is shorter than ``final_window + patience`` episodes (then the reference is most of the
    run itself, and "converged at episode 0" would say nothing).
    """
    r_bar = smooth(rewards, smoothing_window)
    if r_bar.size < final_window + patience:
        return None
    r_ref = float(r_bar[-final_window:].mean())
    ok = np.abs(r_bar - r_ref) / max(abs(r_ref), eps) <= tol
    run = 0
    for ep, good in enumerate(ok):
        run = run + 1 if good else 0
        if run == patience:
            return ep - patience + 1
    return None


def plateaued(returns: np.ndarray, method: RLMethodConfig) -> bool:
    """Online form of eq. (16): the last ``patience`` smoothed returns are within ``tolerance`` of
    the mean smoothed return over the latest ``final_window`` episodes."""
    if returns.size < method.final_window + method.patience:
        return False
    r_bar = smooth(returns, method.smoothing_window)
    r_ref = float(r_bar[-method.final_window:].mean())
    recent = r_bar[-method.patience:]
    return bool(np.all(np.abs(recent - r_ref) / max(abs(r_ref), 1e-5) <= method.tolerance))


# ----------------------------------------------------------------------------------------------
# Action spaces
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ActionSpace:
    """Per-device choices: position offsets (metres), orientations (degrees), duty levels."""

    offsets_m: np.ndarray  # (n_moves, 2)
    orientations_deg: np.ndarray  # (n_orient,)
    duty_levels: np.ndarray  # (n_levels,)


def action_space(scenario: ScenarioConfig, method: RLMethodConfig) -> ActionSpace:
    k = method.max_offset_steps
    steps = np.arange(-k, k + 1, dtype=np.float64) * method.move_step_m
    ox, oy = np.meshgrid(steps, steps)
    offsets = np.stack([ox.ravel(), oy.ravel()], axis=1)
    orients = orientation_set(scenario.fov_deg, fine_orientation_step_deg(scenario.fov_deg, method.orientation_step_deg))
    levels = scenario.f_max * np.arange(method.duty_levels) / (method.duty_levels - 1)
    return ActionSpace(offsets, orients, levels)


def nearest_index(values: np.ndarray, targets: np.ndarray, period: float | None = None) -> np.ndarray:
    """Index of the closest entry of ``values`` for each target (angles wrap with ``period``)."""
    d = targets[:, None] - values[None, :]
    if period is not None:
        d = (d + period / 2) % period - period / 2
    return np.argmin(np.abs(d), axis=1)


# ----------------------------------------------------------------------------------------------
# Environment: one batch of episodes
# ----------------------------------------------------------------------------------------------


class FootprintBank:
    """Sparse footprints on the training grid of every (device, move, orientation) seen so far.

    Slot ``slot[j, m, o]`` (-1 until needed) indexes a CSR bank
    (:class:`~aiotlib.model.coverage.SparseFootprints`); the footprints a batch needs that are not
    there yet are computed together, vectorised (:func:`~aiotlib.model.coverage.sparse_footprints_of`),
    with the kernel's product factors (:func:`~aiotlib.model.coverage.product_factors`). The CSR
    arrays grow in place (capacity doubled when full, so a batch's few new footprints do not copy the
    whole bank); ``ptr``, ``index``, ``log_miss``, ``miss``, ``inverse`` and ``deepest`` are views of their filled part.
    """

    def __init__(self, start: Deployment, space: ActionSpace, scenario: ScenarioConfig, grid: EvaluationGrid):
        self.start, self.space, self.scenario, self.grid = start, space, scenario, grid
        self.sectors = sector_table(space.orientations_deg, scenario.sensor)  # boxes and directions, once
        self.slot = np.full((start.n_devices, len(space.offsets_m), len(space.orientations_deg)), -1, dtype=np.int64)
        # miss, inverse (per entry) and deepest (per slot): exp(log_miss), exp(-log_miss) and -min log_miss,
        # the kernel's product path, computed once per footprint
        self._arrays = {"ptr": np.zeros(1, dtype=np.int64), "index": np.zeros(0, dtype=np.int64),
                        "log_miss": np.zeros(0), "miss": np.zeros(0), "inverse": np.zeros(0), "deepest": np.zeros(0)}
        self._filled = {name: a.size for name, a in self._arrays.items()}

    def _append(self, name: str, values: np.ndarray) -> None:
        a, n = self._arrays[name], self._filled[name]
        if n + values.size > a.size:
            grown = np.empty(max(2 * a.size, n + values.size, 16), dtype=a.dtype)
            grown[:n] = a[:n]
            self._arrays[name] = a = grown
        a[n:n + values.size] = values
        self._filled[name] = n + values.size

    def _view(self, name: str) -> np.ndarray:
        return self._arrays[name][:self._filled[name]]

    ptr = property(lambda self: self._view("ptr"))
    index = property(lambda self: self._view("index"))
    log_miss = property(lambda self: self._view("log_miss"))
    miss = property(lambda self: self._view("miss"))
    inverse = property(lambda self: self._view("inverse"))
    deepest = property(lambda self: self._view("deepest"))

    def positions(self, device: np.ndarray, move: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions after a move, clipped to the region."""
        x = np.clip(self.start.x_m[device] + self.space.offsets_m[move, 0], 0.0, self.scenario.region_m)
        y = np.clip(self.start.y_m[device] + self.space.offsets_m[move, 1], 0.0, self.scenario.region_m)
        return x, y

    def slots(self, moves: np.ndarray, orients: np.ndarray) -> np.ndarray:
        """Slot of each (episode, device) of a batch, shape ``(B, N)``; adds the missing footprints."""
        device = np.broadcast_to(np.arange(moves.shape[1]), moves.shape)
        slots = self.slot[device, moves, orients]
        missing = slots < 0
        if missing.any():
            # the missing (device, move, orientation) keys, ascending: unique flat indices of ``slot``
            # (the lexicographic order of the triples, without np.unique(axis=0)'s structured sort)
            flat = np.unique(np.ravel_multi_index((device[missing], moves[missing], orients[missing]), self.slot.shape))
            keys = np.stack(np.unravel_index(flat, self.slot.shape), axis=1)
            x, y = self.positions(keys[:, 0], keys[:, 1])
            new = sparse_footprints_of(x, y, keys[:, 2], self.sectors, self.grid)
            first = self._filled["ptr"] - 1
            self.slot[keys[:, 0], keys[:, 1], keys[:, 2]] = first + np.arange(keys.shape[0])
            miss, inverse, deepest = product_factors(new.log_miss, new.ptr)
            self._append("ptr", self.ptr[-1] + new.ptr[1:])
            self._append("index", new.index)
            self._append("log_miss", new.log_miss)
            self._append("miss", miss)
            self._append("inverse", inverse)
            self._append("deepest", deepest)
            slots = self.slot[device, moves, orients]
        return slots


def discounted_return(energy_term: np.ndarray, coverage: np.ndarray, mu: float, gamma: float) -> np.ndarray:
    """Discounted return of eqs. (11)-(12) along the last axis, the reward steps:
    ``Σ_k γ^k [energy_term_k + μ coverage_k]``, where ``energy_term_k = 1 − mean_j δ_j`` over step k
    (dimensionless) and ``coverage_k`` is EffCov(w) (window steps) or Cov(t) (TTI steps). Shapes
    ``(..., K)`` in, ``(...)`` out."""
    discount = gamma ** np.arange(coverage.shape[-1])
    return ((energy_term + mu * coverage) * discount).sum(axis=-1)


def run_episodes(
    bank: FootprintBank, moves: np.ndarray, orients: np.ndarray, levels: np.ndarray,
    scenario: ScenarioConfig, method: RLMethodConfig, rng: np.random.Generator, energy_laws: dict | None = None,
    energy: EnergyModel | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Operate B sampled configurations (action indices of shape ``(B, N)``) and score them.

    The energy model runs for all ``B N`` devices at once (binomial harvests between requests, or
    one draw per window of the window's law with ``energy_sampler: window_chain``, its laws kept in
    ``energy_laws`` between calls: :func:`~aiotlib.model.energy.simulate_periodic_counts`); effective coverage of all B
    configurations comes from one compiled pass over the bank's sparse footprints
    (:func:`~aiotlib.model.jit.batched_sparse_coverage`). Returns ``(returns (B,), mean effective
    coverage (B,))``. ``energy`` is the scenario's energy model (its property builds a new one at each access),
    passed in by a caller that runs many batches.
    """
    b, n = moves.shape
    energy = scenario.energy if energy is None else energy
    horizon = int(round(method.training_horizon_s / scenario.tti_s))
    w = scenario.window_tti
    f = bank.space.duty_levels[levels]
    # each episode's phases as one deployment's ("staggered" is j / N within every episode)
    phases = np.concatenate([draw_phases(n, method.phase, rng) for _ in range(b)])
    step = 1 if method.reward_step == "tti" else w  # the TTIs one reward step spans
    laws = None  # the requests sampler
    if method.energy_sampler == "window_chain":
        laws = {} if energy_laws is None else energy_laws
    counts = simulate_periodic_counts(f.ravel(), phases, horizon, step, energy, rng, method.t_on_tti,
                                      chain_laws=laws, chain_min_requests=method.chain_min_requests)
    counts = counts.reshape(b, n, -1)  # (B, N, K) windows, or (B, N, T) delta_j(t) per TTI
    # C order whatever B and N (the transposed samples give F order, or C where N = 1): one compiled
    # signature, so the warm-up's compilation is the one every run uses
    slots = np.ascontiguousarray(bank.slots(moves, orients))

    def coverage(c: np.ndarray) -> np.ndarray:  # EffCov of each column of counts; Cov(t) for one-TTI columns
        return batched_sparse_coverage(slots, bank.ptr, bank.index, bank.log_miss, bank.miss, bank.inverse,
                                       bank.deepest, c, bank.grid.n_points)

    cov = coverage(counts)  # (B, K) EffCov(w), or (B, T) Cov(t) of eq. (9)
    energy_term = 1.0 - counts.mean(axis=1) / step  # eq. (11), first term, per step: (B, K) or (B, T)
    returns = discounted_return(energy_term, cov, method.mu, method.gamma)
    if step == 1:  # report the episode's EffCov all the same: its aligned windows of delta_j(t)
        k = horizon // w
        cov = coverage(np.ascontiguousarray(counts[:, :, :k * w].reshape(b, n, k, w).sum(axis=3)))
    return returns, cov.mean(axis=1)


# ----------------------------------------------------------------------------------------------
# Training
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RLResult:
    """Output of :func:`optimize_rl`: final deployment, runtimes, reward curve, convergence."""

    deployment: Deployment
    runtime_s: float
    runtime_breakdown_s: dict[str, float] = field(default_factory=dict)
    episode_returns: np.ndarray = field(default_factory=lambda: np.zeros(0))
    episode_coverage: np.ndarray = field(default_factory=lambda: np.zeros(0))
    episode_times_s: np.ndarray = field(default_factory=lambda: np.zeros(0))  # wall time since start at each episode's end
    convergence_episode: int | None = None
    convergence_time_s: float = math.nan
    start: Deployment | None = None

    def report(self) -> dict:
        """Scalars for the deployment file's ``reported`` block."""
        return {
            "episodes": int(self.episode_returns.size),
            "convergence_episode": self.convergence_episode,
            "convergence_time_s": None if math.isnan(self.convergence_time_s) else self.convergence_time_s,
            "final_smoothed_return": float(self.episode_returns[-16:].mean()) if self.episode_returns.size else None,
        }


def starting_deployment(scenario: ScenarioConfig, method: RLMethodConfig, rng: np.random.Generator):
    """The grid (RL) or LP (LP+RL) deployment the policy starts from, with that method's runtime."""
    from aiotlib.methods import method_function

    init = method_from(method.init, scenario.region_m)
    result = method_function(init.name)(scenario, init, rng)
    return result.deployment, result.runtime_s


# ----------------------------------------------------------------------------------------------
# Policy: independent softmax heads per device, REINFORCE, Adam
# ----------------------------------------------------------------------------------------------


class NumpyPolicy:
    """Independent categorical softmax heads, one row of logits per device and head (``learner: numpy``).

    ``logits[h]`` is float64 of shape ``(N, K_h)``. :meth:`sample` draws ``B`` actions per device by
    inverse CDF from its own generator (seeded by ``seed``); :meth:`update` takes one REINFORCE step on
    ``loss = -(1/B) sum_b A_b sum_h sum_j log pi_h(a_bjh)``, whose gradient in the logits of head ``h``
    is ``-(1/B) sum_b A_b (onehot(a_bh) - pi_h)`` (the softmax's), with Adam exactly as
    ``torch.optim.Adam``'s defaults write it (betas 0.9 and 0.999, eps 1e-8, no weight decay).
    """

    def __init__(self, logits: list[np.ndarray], learning_rate: float, seed: int,
                 betas: tuple[float, float] = (0.9, 0.999), eps: float = 1e-8):
        self.logits = [np.array(z, dtype=np.float64) for z in logits]
        self.rng = np.random.default_rng(seed)
        self.learning_rate, self.betas, self.eps = learning_rate, betas, eps
        self.first_moment = [np.zeros_like(z) for z in self.logits]
        self.second_moment = [np.zeros_like(z) for z in self.logits]
        self.steps = 0
        self.sampled: list[np.ndarray] | None = None  # pi of the current logits, kept by sample() for update()

    def probabilities(self) -> list[np.ndarray]:
        """``pi_h`` of each head, shape ``(N, K_h)``, rows summing to 1."""
        out = []
        for z in self.logits:
            e = np.exp(z - z.max(axis=1, keepdims=True))
            out.append(e / e.sum(axis=1, keepdims=True))
        return out

    def sample(self, n_episodes: int) -> list[np.ndarray]:
        """``B`` independent actions of every device and head: int64 arrays of shape ``(B, N)``."""
        actions = []
        self.sampled = self.probabilities()
        for p in self.sampled:
            cdf = np.cumsum(p, axis=1)[:, :-1]  # (N, K - 1): the last category takes the rest
            u = self.rng.random((n_episodes, p.shape[0]))
            actions.append((u[:, :, None] >= cdf[None, :, :]).sum(axis=2, dtype=np.int64))
        return actions

    def gradients(self, actions: list[np.ndarray], advantages: np.ndarray,
                  probabilities: list[np.ndarray] | None = None) -> list[np.ndarray]:
        """The loss's gradient in each head's logits, ``(N, K_h)``, for actions ``(B, N)`` and ``A`` ``(B,)``;
        ``probabilities`` is :meth:`probabilities` of the current logits where the caller has it."""
        b = advantages.size
        out = []
        for z, a, p in zip(self.logits, actions, self.probabilities() if probabilities is None else probabilities):
            n, k = z.shape
            flat = (a + k * np.arange(n)).ravel()  # sum_b A_b onehot(a_bj): one weighted count per (j, action)
            hits = np.bincount(flat, weights=np.broadcast_to(advantages[:, None], a.shape).ravel(), minlength=n * k)
            out.append(-(hits.reshape(n, k) - advantages.sum() * p) / b)
        return out

    def update(self, actions: list[np.ndarray], advantages: np.ndarray) -> None:
        """One Adam step on :meth:`gradients` (in place), at the pi :meth:`sample` drew from if no
        step has moved the logits since (else pi of the current logits)."""
        pi, self.sampled = self.sampled, None
        beta1, beta2 = self.betas
        self.steps += 1
        step_size = self.learning_rate / (1 - beta1 ** self.steps)
        correction2 = (1 - beta2 ** self.steps) ** 0.5
        for z, m, v, g in zip(self.logits, self.first_moment, self.second_moment, self.gradients(actions, advantages, pi)):
            m += (1 - beta1) * (g - m)  # torch's lerp
            v *= beta2
            v += (1 - beta2) * g * g
            z -= step_size * m / (np.sqrt(v) / correction2 + self.eps)

    def mode(self) -> list[np.ndarray]:
        """The most likely action of each device and head, int64 ``(N,)``."""
        return [z.argmax(axis=1) for z in self.logits]


class TorchPolicy:
    """The same policy on torch tensors (``learner: torch``): ``torch.multinomial`` draws, autograd,
    ``torch.optim.Adam``; the logits on CUDA with ``device: auto`` where there is one."""

    def __init__(self, logits: list[np.ndarray], learning_rate: float, seed: int, device: str = "cpu"):
        import torch

        self.torch = torch
        self.device = torch.device("cuda" if device == "auto" and torch.cuda.is_available() else "cpu")
        self.generator = torch.Generator(device="cpu").manual_seed(seed)
        self.heads = [torch.as_tensor(z, dtype=torch.float64).to(self.device).requires_grad_(True) for z in logits]
        self.optimiser = torch.optim.Adam(self.heads, lr=learning_rate)

    def distributions(self) -> list:
        """The categorical distribution of each head at the current logits."""
        # (validate_args=False: the logits are ours and finite; the checks cost a tenth of the learning step)
        return [self.torch.distributions.Categorical(logits=h, validate_args=False) for h in self.heads]

    def sample(self, n_episodes: int) -> list[np.ndarray]:
        torch = self.torch
        return [torch.multinomial(d.probs.cpu(), n_episodes, replacement=True, generator=self.generator).T.numpy()
                for d in self.distributions()]

    def update(self, actions: list[np.ndarray], advantages: np.ndarray) -> None:
        """One Adam step at the current logits (those :meth:`sample` drew ``actions`` from)."""
        torch = self.torch
        logp = sum(d.log_prob(torch.as_tensor(a).to(self.device)).sum(dim=1)
                   for d, a in zip(self.distributions(), actions))
        adv = torch.as_tensor(advantages, dtype=torch.float64, device=self.device)
        loss = -(adv * logp).mean()
        self.optimiser.zero_grad()
        loss.backward()
        self.optimiser.step()

    def mode(self) -> list[np.ndarray]:
        with self.torch.no_grad():
            return [h.argmax(dim=1).cpu().numpy().astype(np.int64) for h in self.heads]


@contextmanager
def torch_threads(n: int):
    """Run the block with ``n`` torch intra-op threads (0: leave torch's setting), then restore it."""
    import torch

    before = torch.get_num_threads()
    if n > 0:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        torch.set_num_threads(before)


def check_training_horizon(scenario: ScenarioConfig, method: RLMethodConfig) -> None:
    """An episode must hold at least one event window and a whole number of TTIs."""
    ratio = method.training_horizon_s / scenario.tti_s
    if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
        raise ConfigError(f"method.training_horizon_s={method.training_horizon_s} is not a whole number of TTIs "
                          f"(tti_s={scenario.tti_s})")
    if round(ratio) < scenario.window_tti:
        raise ConfigError(f"method.training_horizon_s={method.training_horizon_s} is shorter than one event window "
                          f"(scenario.t_ev_s={scenario.t_ev_s}): an episode would score nothing")
    if method.reward_step == "tti":  # delta_j(t) of a batch, (B, N, T) int64, and a window-summed copy
        check_memory(2 * 8 * method.batch_episodes * scenario.devices * round(ratio),
                     f"method.reward_step='tti' keeps delta_j(t) of {method.batch_episodes} episodes x "
                     f"{scenario.devices} devices x {round(ratio):,} TTIs",
                     "use a shorter method.training_horizon_s, fewer method.batch_episodes or reward_step=window")


def import_torch_lazy_modules() -> None:
    """Import what torch loads only on first use, so that no run's ``runtime_s`` holds it.

    Building the first ``torch.optim`` optimiser of a process imports ``torch._dynamo`` (1.2-1.5 s
    on this project's VM); like ``import torch`` itself, that is start-up, not optimisation, and
    the first RL run of each process would otherwise carry it. Idempotent and cheap after the first call.
    """
    import torch._dynamo  # noqa: F401


def optimize_rl(scenario: ScenarioConfig, method: RLMethodConfig, rng: np.random.Generator) -> RLResult:
    """Train the policy from its starting deployment and return the fixed final deployment. With
    ``learner: torch`` it trains with ``method.torch_threads`` torch threads, and the timed region
    starts after the one-off imports of :func:`import_torch_lazy_modules`."""
    check_training_horizon(scenario, method)
    if method.learner == "numpy":
        return _train(scenario, method, rng)
    import_torch_lazy_modules()
    with torch_threads(method.torch_threads):
        return _train(scenario, method, rng)


def _train(scenario: ScenarioConfig, method: RLMethodConfig, rng: np.random.Generator) -> RLResult:
    t0 = time.perf_counter()
    grid = evaluation_grid(scenario.region_m, method.training_resolution_m, "method.training_resolution_m",
                           check_memory=True)  # before the start: a grid that cannot fit fails at once
    start, init_runtime = starting_deployment(scenario, method, rng)
    space = action_space(scenario, method)
    n = start.n_devices
    seed = int(rng.integers(2**62))  # the policy's sampler

    # Parameters: logits per device and head, biased towards the starting configuration.
    stay = int(np.flatnonzero(np.all(space.offsets_m == 0.0, axis=1))[0])
    o0 = nearest_index(space.orientations_deg, start.orientation_deg, period=360.0)
    l0 = nearest_index(space.duty_levels, start.duty_cycle)
    logits = []
    for size, first in ((len(space.offsets_m), np.full(n, stay)), (len(space.orientations_deg), o0),
                        (len(space.duty_levels), l0)):
        z = np.zeros((n, size))
        z[np.arange(n), first] = method.init_logit
        logits.append(z)
    policy = (NumpyPolicy(logits, method.learning_rate, seed) if method.learner == "numpy"
              else TorchPolicy(logits, method.learning_rate, seed, method.device))

    returns_log, coverage_log, times_log = [], [], []
    bank = FootprintBank(start, space, scenario, grid)
    energy_laws: dict = {}  # window_chain's laws, built once per run
    energy = scenario.energy  # one model per run (the property builds a new one at every access)
    n_steps = max(1, math.ceil(method.episodes / method.batch_episodes))
    env_time = 0.0
    for _ in range(n_steps):
        actions = policy.sample(method.batch_episodes)  # each (B, N)
        t_env = time.perf_counter()
        g, cov = run_episodes(bank, *actions, scenario, method, rng, energy_laws, energy)
        env_time += time.perf_counter() - t_env
        policy.update(actions, g - g.mean())
        returns_log.extend(g.tolist())
        coverage_log.extend(cov.tolist())
        times_log.extend([time.perf_counter() - t0] * len(g))
        if method.early_stop and plateaued(np.asarray(returns_log), method):
            break

    # Final deployment: the most likely action of each head; learned duty cycles in operation.
    best = policy.mode()
    x, y = bank.positions(np.arange(n), best[0])
    dep = Deployment(
        region_m=scenario.region_m, sensor=scenario.sensor, window_tti=scenario.window_tti,
        x_m=x, y_m=y, orientation_deg=space.orientations_deg[best[1]].copy(),
        duty_cycle=space.duty_levels[best[2]].copy(), energy=energy,
        horizon_tti=scenario.horizon_tti, t_on_tti=method.t_on_tti, method=method.name,
    )
    runtime = time.perf_counter() - t0
    rets = np.asarray(returns_log)
    conv = convergence_episode(rets, method.smoothing_window, method.final_window, method.tolerance, method.patience)
    conv_time = times_log[conv] if conv is not None else math.nan
    return RLResult(
        deployment=dep, runtime_s=runtime,
        runtime_breakdown_s={"init_s": init_runtime, "environment_s": env_time,
                             "learning_s": runtime - init_runtime - env_time},
        episode_returns=rets, episode_coverage=np.asarray(coverage_log), episode_times_s=np.asarray(times_log),
        convergence_episode=conv,
        convergence_time_s=conv_time, start=start,
    )
