"""Structured configuration schema, composition and validation.

The numbers live in ``conf/`` (YAML, composed by Hydra); this module only fixes their names,
types and allowed ranges. :func:`compose` and :func:`validate` are called by every entry point
(``python -m aiotlib optimize``, the figure driver, the notebooks), so a bad value stops the run at
once with one line naming the parameter and the allowed range.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import io
import json
import math
import os
import re
import tokenize
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Optional

from omegaconf import MISSING, DictConfig, OmegaConf
from omegaconf.errors import OmegaConfBaseException

from aiotlib.errors import ConfigError
from aiotlib.model.coverage import check_grid_memory
from aiotlib.model.energy import EnergyModel, check_t_on_tti
from aiotlib.model.geometry import MAX_RANGE_M, EvaluationGrid, Sensor, whole_cells

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent


def conf_dir() -> Path:
    """The Hydra config folder: ``$AIOT_CONF_DIR`` or ``conf/`` beside the package."""
    return Path(os.environ.get("AIOT_CONF_DIR", REPO_DIR / "conf")).resolve()


def _require(ok: bool, message: str) -> None:
    if not ok:
        raise ConfigError(message)


#: Upper limits of a scenario: beyond them the arrays of the model (per device, per TTI) outgrow any machine.
MAX_DEVICES = 100_000
MAX_WINDOW_TTI = 10**7
MAX_HORIZON_TTI = 10**9
#: Largest LP cost and budget: HiGHS reads coefficients from 1e20 on as infinite and fails well before.
MAX_LP_COEFFICIENT = 1e9
#: Upper limits of the RL method: duty-cycle levels per device, and the move range k ((2k+1)^2 moves per device).
MAX_DUTY_LEVELS = 1000
MAX_OFFSET_STEPS = 50
#: ... and its training length: at about 1 ms an episode (N = 100), 10^7 episodes are hours.
MAX_EPISODES = 10**7


def is_finite_number(x: object) -> bool:
    """A finite int or float, not a bool (the configs' numeric checks and the figure parameters')."""
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def _check_t_on(t_on_tti: int) -> None:
    """A method's static burst length ``t_on_tti`` (TTIs on per period), 1 to ``MAX_T_ON_TTI``."""
    check_t_on_tti(t_on_tti, "method.t_on_tti")


@dataclass
class ScenarioConfig:
    """One scenario of the paper (Table III). Defaults come from ``conf/scenario/paper.yaml``."""

    region_m: float = MISSING
    fov_deg: float = MISSING
    r_max_m: float = MISSING
    eta_per_m: float = MISSING
    harvest_probability: float = MISSING
    f_max: float = MISSING
    battery_capacity_e_act: float = MISSING
    tti_s: float = MISSING
    t_ev_s: float = MISSING
    horizon_s: float = MISSING
    n_devices: Optional[int] = None
    density: Optional[float] = None

    def __post_init__(self) -> None:
        _require(is_finite_number(self.region_m) and self.region_m > 0, f"scenario.region_m={self.region_m} must be > 0")
        _require(is_finite_number(self.tti_s) and self.tti_s >= 1e-9, f"scenario.tti_s={self.tti_s} must be >= 1e-9 s")
        _require(
            is_finite_number(self.fov_deg) and 0 < self.fov_deg <= 360,
            f"scenario.fov_deg={self.fov_deg} is outside the allowed range (0, 360]",
        )
        _require(is_finite_number(self.r_max_m) and self.r_max_m > 0, f"scenario.r_max_m={self.r_max_m} must be > 0")
        _require(self.r_max_m <= MAX_RANGE_M, f"scenario.r_max_m={self.r_max_m} must be at most {MAX_RANGE_M:g} m")
        _require(is_finite_number(self.eta_per_m) and self.eta_per_m >= 0, f"scenario.eta_per_m={self.eta_per_m} must be >= 0")
        _require(
            is_finite_number(self.harvest_probability) and 0 < self.harvest_probability <= 1,
            f"scenario.harvest_probability={self.harvest_probability} is outside the allowed range (0, 1]",
        )
        _require(
            is_finite_number(self.f_max) and 0 < self.f_max <= 1,
            f"scenario.f_max={self.f_max} is outside the allowed range (0, 1]",
        )
        _require(
            is_finite_number(self.battery_capacity_e_act) and self.battery_capacity_e_act >= 1,
            f"scenario.battery_capacity_e_act={self.battery_capacity_e_act} must be >= 1 (one activation)",
        )
        _require(is_finite_number(self.tti_s) and self.tti_s > 0, f"scenario.tti_s={self.tti_s} must be > 0")
        _require(is_finite_number(self.t_ev_s) and self.t_ev_s > 0, f"scenario.t_ev_s={self.t_ev_s} must be > 0")
        _require(is_finite_number(self.horizon_s) and self.horizon_s > 0, f"scenario.horizon_s={self.horizon_s} must be > 0")
        for name in ("t_ev_s", "horizon_s"):
            ratio = getattr(self, name) / self.tti_s
            _require(
                abs(ratio - round(ratio)) < 1e-6 * max(1.0, ratio),
                f"scenario.{name}={getattr(self, name)} is not a whole number of TTIs (tti_s={self.tti_s})",
            )
        _require(
            self.horizon_tti >= self.window_tti,
            f"scenario.horizon_s={self.horizon_s} is shorter than one event window t_ev_s={self.t_ev_s}",
        )
        if self.density is not None:
            _require(
                is_finite_number(self.density) and self.density > 0,
                f"scenario.density={self.density} must be > 0 (devices per m^2)",
            )
            _require(
                round(self.density * self.region_m**2) >= 1,
                f"scenario.density={self.density} gives no device on a {self.region_m} m region",
            )
        else:
            _require(self.n_devices is not None, "scenario.n_devices or scenario.density must be set")
        if self.n_devices is not None:  # checked even where density takes precedence: a typo is a typo
            _require(self.n_devices >= 1, f"scenario.n_devices={self.n_devices} must be >= 1")
        if self.devices > MAX_DEVICES:
            count = f"{self.devices:,}" if self.devices < 10**12 else f"{self.devices:.3g}"
            source = f"density {self.density:g}" if self.density is not None else f"n_devices {self.n_devices}"
            raise ConfigError(f"scenario: N={count} devices ({source}) is more than the {MAX_DEVICES} this library handles")
        _require(self.window_tti <= MAX_WINDOW_TTI,
                 f"scenario.t_ev_s={self.t_ev_s} is {self.window_tti:.3g} TTIs of tti_s={self.tti_s}; at most {MAX_WINDOW_TTI}")
        _require(self.horizon_tti <= MAX_HORIZON_TTI,
                 f"scenario.horizon_s={self.horizon_s} is {self.horizon_tti:.3g} TTIs of tti_s={self.tti_s}; "
                 f"at most {MAX_HORIZON_TTI}")
        try:  # the energy model validates the rational quanta as well
            self.energy  # noqa: B018
        except ConfigError as exc:  # it names its fields as the model does: say where they are set
            raise ConfigError(f"scenario.{exc}") from None

    @property
    def window_tti(self) -> int:
        """W = t_ev / tau."""
        return int(round(self.t_ev_s / self.tti_s))

    @property
    def horizon_tti(self) -> int:
        """T / tau."""
        return int(round(self.horizon_s / self.tti_s))

    @property
    def devices(self) -> int:
        """N: ``round(density L^2)`` when ``density`` is set (it takes precedence), else ``n_devices``."""
        if self.density is not None:
            return int(round(self.density * self.region_m**2))
        return int(self.n_devices)  # type: ignore[arg-type]

    @property
    def sensor(self) -> Sensor:
        return Sensor(self.fov_deg, self.r_max_m, self.eta_per_m)

    @property
    def energy(self) -> EnergyModel:
        return EnergyModel(self.harvest_probability, self.f_max, self.battery_capacity_e_act)


LATTICES = ("square", "triangular")
ORIENTATIONS = ("rotating", "aligned", "inward", "random")
FILLS = ("centered", "row_major")
PHASES = ("random", "aligned", "staggered")


@dataclass
class GridMethodConfig:
    """Grid + static duty cycling (paper Sec. IV-A); see ``conf/method/grid.yaml`` for the defaults."""

    name: str = "grid"
    lattice: str = MISSING
    fill: str = MISSING
    orientation: str = MISSING
    duty_cycle_fraction: float = MISSING
    t_on_tti: int = MISSING
    phase: str = MISSING

    def __post_init__(self) -> None:
        _require(self.lattice in LATTICES, f"method.lattice={self.lattice!r} must be one of {list(LATTICES)}")
        _require(self.fill in FILLS, f"method.fill={self.fill!r} must be one of {list(FILLS)}")
        _require(
            self.orientation in ORIENTATIONS, f"method.orientation={self.orientation!r} must be one of {list(ORIENTATIONS)}"
        )
        _require(self.phase in PHASES, f"method.phase={self.phase!r} must be one of {list(PHASES)}")
        _require(
            is_finite_number(self.duty_cycle_fraction) and 0 < self.duty_cycle_fraction <= 1,
            f"method.duty_cycle_fraction={self.duty_cycle_fraction} is outside the allowed range (0, 1]",
        )
        _check_t_on(self.t_on_tti)


LP_SOLVERS = ("highs-ipm", "highs-ds", "highs")


#: Algorithm 1's second tie-break key, after x* (:func:`aiotlib.methods.lp.tie_keys`).
TIE_BREAKS = ("coordinates", "random")


@dataclass
class LPMethodConfig:
    """The LP method (paper Sec. IV-C); see ``conf/method/lp.yaml`` for the defaults and their reasons."""

    name: str = "lp"
    candidate_spacing_m: Optional[float] = None
    orientation_step_deg: Optional[float] = None
    coarse_spacing_m: float = MISSING
    fine_spacing_m: float = MISSING
    min_candidates_per_m2: float = MISSING
    optimisation_resolution_m: float = MISSING
    cost_per_device: float = MISSING
    budget: Optional[float] = None
    one_per_position: bool = MISSING
    exact_milp: bool = MISSING
    milp_time_limit_s: float = MISSING
    lp_solver: str = MISSING
    lp_crossover: bool = MISSING
    tie_break: str = MISSING
    k_avg_fraction: float = MISSING
    t_on_tti: int = MISSING
    phase: str = MISSING

    def __post_init__(self) -> None:
        if self.candidate_spacing_m is not None:
            _require(
                is_finite_number(self.candidate_spacing_m) and self.candidate_spacing_m > 0,
                f"method.candidate_spacing_m={self.candidate_spacing_m} must be > 0 (or null: the candidate-set rule)",
            )
        for key in ("coarse_spacing_m", "fine_spacing_m", "min_candidates_per_m2"):
            _require(is_finite_number(getattr(self, key)) and getattr(self, key) > 0,
                     f"method.{key}={getattr(self, key)} must be > 0")
        if self.orientation_step_deg is not None:
            _require(
                is_finite_number(self.orientation_step_deg) and 0 < self.orientation_step_deg <= 360,
                f"method.orientation_step_deg={self.orientation_step_deg} is outside the allowed range (0, 360]",
            )
        _require(
            is_finite_number(self.optimisation_resolution_m) and self.optimisation_resolution_m > 0,
            f"method.optimisation_resolution_m={self.optimisation_resolution_m} must be > 0",
        )
        _require(is_finite_number(self.cost_per_device) and self.cost_per_device > 0,
                 f"method.cost_per_device={self.cost_per_device} must be > 0")
        _require(self.cost_per_device <= MAX_LP_COEFFICIENT,
                 f"method.cost_per_device={self.cost_per_device} must be at most {MAX_LP_COEFFICIENT:g} (the LP's coefficients)")
        if self.budget is not None:
            _require(is_finite_number(self.budget) and self.budget > 0, f"method.budget={self.budget} must be > 0 (or null for N)")
            _require(self.budget <= MAX_LP_COEFFICIENT,
                     f"method.budget={self.budget} must be at most {MAX_LP_COEFFICIENT:g} (the LP's coefficients)")
        _require(self.milp_time_limit_s > 0, f"method.milp_time_limit_s={self.milp_time_limit_s} must be > 0")
        _require(self.lp_solver in LP_SOLVERS, f"method.lp_solver={self.lp_solver!r} must be one of {list(LP_SOLVERS)}")
        _require(self.lp_crossover or self.lp_solver == "highs-ipm",
                 f"method.lp_crossover=false needs method.lp_solver=highs-ipm (got {self.lp_solver!r})")
        _require(self.tie_break in TIE_BREAKS, f"method.tie_break={self.tie_break!r} must be one of {list(TIE_BREAKS)}")
        _require(
            is_finite_number(self.k_avg_fraction) and self.k_avg_fraction > 0,
            f"method.k_avg_fraction={self.k_avg_fraction} must be > 0",
        )
        _check_t_on(self.t_on_tti)
        _require(self.phase in PHASES, f"method.phase={self.phase!r} must be one of {list(PHASES)}")

    def check_region(self, region_m: float) -> None:
        evaluation_grid(region_m, self.optimisation_resolution_m, "method.optimisation_resolution_m")
        if self.candidate_spacing_m is not None:
            check_candidate_spacing(region_m, self.candidate_spacing_m)
        else:  # the rule falls back to the fine lattice, which must fit the region (the coarse one need not)
            check_candidate_spacing(region_m, self.fine_spacing_m, "method.fine_spacing_m")


SCHEDULES = ("deferred", "energy_greedy", "static")


@dataclass
class DecayGreedyMethodConfig:
    """This project's method (``aiotlib.methods.decay_greedy``); ``conf/method/decay_greedy.yaml``."""

    name: str = "decay_greedy"
    candidate_spacing_m: float = MISSING
    orientation_step_deg: Optional[float] = None
    optimisation_resolution_m: float = MISSING
    one_per_site: bool = MISSING
    local_search_rounds: int = MISSING
    swap_radius_m: Optional[float] = None
    grid_start: bool = MISSING
    selection_resolution_m: Optional[float] = None
    selection_margin: float = MISSING
    schedule: str = MISSING
    t_on_tti: int = MISSING
    phase: str = MISSING

    def __post_init__(self) -> None:
        _require(is_finite_number(self.candidate_spacing_m) and self.candidate_spacing_m > 0,
                 f"method.candidate_spacing_m={self.candidate_spacing_m} must be > 0")
        if self.orientation_step_deg is not None:
            _require(is_finite_number(self.orientation_step_deg) and 0 < self.orientation_step_deg <= 360,
                     f"method.orientation_step_deg={self.orientation_step_deg} is outside the allowed range (0, 360]")
        _require(is_finite_number(self.optimisation_resolution_m) and self.optimisation_resolution_m > 0,
                 f"method.optimisation_resolution_m={self.optimisation_resolution_m} must be > 0")
        _require(self.local_search_rounds >= 0, f"method.local_search_rounds={self.local_search_rounds} must be >= 0")
        if self.swap_radius_m is not None:
            _require(is_finite_number(self.swap_radius_m) and self.swap_radius_m > 0,
                     f"method.swap_radius_m={self.swap_radius_m} must be > 0 (or null: anywhere)")
        if self.selection_resolution_m is not None:
            _require(is_finite_number(self.selection_resolution_m) and self.selection_resolution_m > 0,
                     f"method.selection_resolution_m={self.selection_resolution_m} must be > 0 (or null)")
        _require(is_finite_number(self.selection_margin) and self.selection_margin >= 0,
                 f"method.selection_margin={self.selection_margin} must be >= 0")
        _require(self.schedule in SCHEDULES, f"method.schedule={self.schedule!r} must be one of {list(SCHEDULES)}")
        _check_t_on(self.t_on_tti)
        _require(self.phase in PHASES, f"method.phase={self.phase!r} must be one of {list(PHASES)}")

    def check_region(self, region_m: float) -> None:
        evaluation_grid(region_m, self.optimisation_resolution_m, "method.optimisation_resolution_m")
        if self.selection_resolution_m is not None:
            evaluation_grid(region_m, self.selection_resolution_m, "method.selection_resolution_m")
        check_candidate_spacing(region_m, self.candidate_spacing_m)


DEVICES = ("cpu", "auto")
#: The RL policy's implementation (aiotlib.methods.rl: NumpyPolicy, TorchPolicy).
LEARNERS = ("numpy", "torch")
#: What an RL step scores (``method.reward_step``): ``window``, our reading of eq. (11) per event
#: window with EffCov(w) and gamma per window; ``tti``, eq. (11) as the paper writes it, per TTI with
#: Cov(t) of eq. (9) and gamma per TTI (README "RL and LP+RL").
REWARD_STEPS = ("window", "tti")
#: How the RL environment draws the window counts: one uniform per request (binomial harvests between
#: requests) or, for devices whose period divides the window, one per window from the window's exact law.
ENERGY_SAMPLERS = ("requests", "window_chain")


@dataclass
class RLMethodConfig:
    """RL (Sec. IV-B, ``init`` = grid) and LP+RL (Sec. IV-D, ``init`` = lp); ``conf/rl/base.yaml``."""

    name: str = MISSING
    init: Any = MISSING
    mu: float = MISSING
    gamma: float = MISSING
    reward_step: str = MISSING
    episodes: int = MISSING
    batch_episodes: int = MISSING
    early_stop: bool = MISSING
    learning_rate: float = MISSING
    move_step_m: float = MISSING
    max_offset_steps: int = MISSING
    orientation_step_deg: Optional[float] = None
    duty_levels: int = MISSING
    init_logit: float = MISSING
    training_resolution_m: float = MISSING
    training_horizon_s: float = MISSING
    smoothing_window: int = MISSING
    final_window: int = MISSING
    patience: int = MISSING
    tolerance: float = MISSING
    t_on_tti: int = MISSING
    phase: str = MISSING
    learner: str = MISSING
    device: str = MISSING
    torch_threads: int = MISSING
    energy_sampler: str = MISSING
    chain_min_requests: int = MISSING

    def __post_init__(self) -> None:
        _require(self.name in ("rl", "lp_rl"), f"method.name={self.name!r} must be rl or lp_rl for this schema")
        _require(is_finite_number(self.mu) and self.mu > 0, f"method.mu={self.mu} must be > 0 (eq. 11)")
        _require(is_finite_number(self.gamma) and 0 < self.gamma <= 1, f"method.gamma={self.gamma} is outside the allowed range (0, 1]")
        _require(self.reward_step in REWARD_STEPS,
                 f"method.reward_step={self.reward_step!r} must be one of {list(REWARD_STEPS)}")
        _require(1 <= self.episodes <= MAX_EPISODES, f"method.episodes={self.episodes} must be >= 1" if self.episodes < 1
                 else f"method.episodes={self.episodes} must be <= {MAX_EPISODES:,} (hours of training)")
        _require(self.batch_episodes >= 2, f"method.batch_episodes={self.batch_episodes} must be >= 2 (baseline)")
        _require(is_finite_number(self.learning_rate) and self.learning_rate > 0, f"method.learning_rate={self.learning_rate} must be > 0")
        _require(is_finite_number(self.move_step_m) and self.move_step_m > 0, f"method.move_step_m={self.move_step_m} must be > 0")
        _require(self.max_offset_steps >= 0, f"method.max_offset_steps={self.max_offset_steps} must be >= 0")
        if self.orientation_step_deg is not None:
            _require(
                is_finite_number(self.orientation_step_deg) and 0 < self.orientation_step_deg <= 360,
                f"method.orientation_step_deg={self.orientation_step_deg} is outside the allowed range (0, 360]",
            )
        _require(self.duty_levels >= 2, f"method.duty_levels={self.duty_levels} must be >= 2 (0 and f_max)")
        _require(is_finite_number(self.init_logit) and self.init_logit >= 0, f"method.init_logit={self.init_logit} must be >= 0")
        _require(
            is_finite_number(self.training_horizon_s) and self.training_horizon_s > 0,
            f"method.training_horizon_s={self.training_horizon_s} must be > 0",
        )
        _require(self.duty_levels <= MAX_DUTY_LEVELS,
                 f"method.duty_levels={self.duty_levels} must be <= {MAX_DUTY_LEVELS}")
        _require(self.max_offset_steps <= MAX_OFFSET_STEPS,
                 f"method.max_offset_steps={self.max_offset_steps} must be <= {MAX_OFFSET_STEPS} "
                 f"((2k+1)^2 moves per device)")
        _require(self.batch_episodes <= self.episodes,
                 f"method.batch_episodes={self.batch_episodes} exceeds method.episodes={self.episodes}")
        for key in ("smoothing_window", "final_window", "patience"):
            _require(getattr(self, key) >= 1, f"method.{key}={getattr(self, key)} must be >= 1")
        _require(is_finite_number(self.tolerance) and self.tolerance > 0, f"method.tolerance={self.tolerance} must be > 0")
        _check_t_on(self.t_on_tti)
        _require(self.phase in PHASES, f"method.phase={self.phase!r} must be one of {list(PHASES)}")
        _require(self.device in DEVICES, f"method.device={self.device!r} must be one of {list(DEVICES)}")
        _require(self.learner in LEARNERS, f"method.learner={self.learner!r} must be one of {list(LEARNERS)}")
        _require(self.device == "cpu" or self.learner == "torch",
                 f"method.device={self.device!r} needs method.learner='torch' (the numpy learner runs on the CPU)")
        _require(self.torch_threads >= 0, f"method.torch_threads={self.torch_threads} must be >= 0 (0: torch's default)")
        _require(self.energy_sampler in ENERGY_SAMPLERS,
                 f"method.energy_sampler={self.energy_sampler!r} must be one of {list(ENERGY_SAMPLERS)}")
        _require(self.chain_min_requests >= 2, f"method.chain_min_requests={self.chain_min_requests} must be >= 2")
        init = self.init.get("name") if isinstance(self.init, dict) else None
        _require(init == ("grid" if self.name == "rl" else "lp"),
                 f"method.init.name={init!r}: rl starts from grid, lp_rl from lp (choose the method with "
                 f"method={self.name}, which loads its start)")

    def check_region(self, region_m: float) -> None:
        evaluation_grid(region_m, self.training_resolution_m, "method.training_resolution_m")
        try:
            method_from(self.init, region_m)
        except ConfigError as exc:  # name the nested parameter as the user spells it
            raise ConfigError(str(exc).replace("method.", "method.init.", 1)) from None


#: Schema of each method, by ``method.name``; the method issues add theirs here.
METHOD_SCHEMAS: dict[str, type] = {
    "grid": GridMethodConfig,
    "lp": LPMethodConfig,
    "rl": RLMethodConfig,
    "lp_rl": RLMethodConfig,
    "decay_greedy": DecayGreedyMethodConfig,
}


@dataclass
class ProfileConfig:
    """How much work a run does: evaluation resolution, Monte Carlo runs, the density sweep."""

    name: str = MISSING
    resolution_m: float = MISSING
    mc_runs: int = MISSING
    training_runs: int = MISSING
    densities: list[float] = field(default_factory=list)
    method_overrides: dict[str, Any] = field(default_factory=dict)

    def validate_resolution(self, region_m: float) -> None:
        """The evaluation grid: ``resolution_m`` divides the region and fits in memory."""
        evaluation_grid(region_m, self.resolution_m, "profile.resolution_m", check_memory=True)

    def validate(self, region_m: float) -> None:
        """Everything a figure sweep uses: runs, overrides, densities, the evaluation grid."""
        _require(self.mc_runs >= 1, f"profile.mc_runs={self.mc_runs} must be >= 1")
        _require(self.training_runs >= 1, f"profile.training_runs={self.training_runs} must be >= 1")
        for name in self.method_overrides:
            _require(name in METHOD_SCHEMAS, f"profile.method_overrides.{name}: unknown method; allowed: {sorted(METHOD_SCHEMAS)}")
        _require(len(self.densities) >= 1, "profile.densities must list at least one density")
        for d in self.densities:
            _require(is_finite_number(d) and d > 0, f"profile.densities has {d}; every density must be > 0 (devices per m^2)")
            _require(round(d * region_m**2) >= 1, f"profile.densities has {d}, which gives no device on the region")
            _require(d * region_m**2 <= MAX_DEVICES, f"profile.densities has {d}: {d * region_m**2:g} devices on the "
                     f"{region_m:g} m region, more than the {MAX_DEVICES:,} this library handles")
        self.validate_resolution(region_m)


def profile_method(methods: Any, profile: Any, name: str, region_m: float) -> Any:
    """Method ``name`` of a figure config (``methods.<name>``) with the profile's overrides applied."""
    if name not in methods:
        raise ConfigError(f"method {name!r} has no config under methods (add '- method@methods.{name}: {name}' to the "
                          f"defaults of conf/figures.yaml)")
    overrides = (profile.get("method_overrides") or {}).get(name, {})
    try:
        return method_from(OmegaConf.merge(methods[name], overrides), region_m)
    except ConfigError as exc:  # name each setting where it is set: the figures config or the profile
        def where(match: re.Match) -> str:
            key = match.group(1)
            set_by_profile = OmegaConf.select(OmegaConf.create(overrides), key, default=None) is not None
            return f"profile.method_overrides.{name}.{key}" if set_by_profile else f"methods.{name}.{key}"

        raise ConfigError(re.sub(r"\bmethod\.([A-Za-z_]\w*(?:\.[A-Za-z_]\w*)*)", where, str(exc))) from None


def check_candidate_spacing(region_m: float, spacing_m: float, name: str = "method.candidate_spacing_m") -> int:
    """Refuse a candidate spacing larger than the region or not dividing it (``L / spacing`` an
    integer, as for the evaluation grid), naming the two nearest spacings that do.

    Returns:
        The lattice's side, ``L / spacing`` positions.
    """
    _require(spacing_m <= region_m, f"{name}={spacing_m} exceeds the region ({region_m} m)")
    return whole_cells(region_m, spacing_m, name)


def evaluation_grid(region_m: float, resolution_m: float, name: str, check_memory: bool = False) -> EvaluationGrid:
    """An :class:`EvaluationGrid`, with errors that name the config parameter; with
    ``check_memory``, also refused where one window of it would not fit (:func:`check_grid_memory`)."""
    try:
        grid = EvaluationGrid(region_m, resolution_m)
    except ConfigError as exc:
        raise ConfigError(str(exc).replace("resolution_m=", f"{name}=", 1)) from None
    if check_memory:
        check_grid_memory(grid, name=name)
    return grid


@dataclass
class PathsConfig:
    data_dir: str = MISSING
    figures_dir: str = MISSING
    notebooks_dir: str = MISSING
    committed_dir: str = MISSING


def _non_finite(node: Any, where: str) -> str | None:
    """The first entry of a plain config container that is a float but not finite (``inf``, ``nan``),
    as ``where.key=value``; no parameter of this library takes one (``null`` says "none" where allowed)."""
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for key, value in items:
        if isinstance(value, (dict, list)):
            found = _non_finite(value, f"{where}.{key}")
            if found:
                return found
        elif isinstance(value, float) and not math.isfinite(value):
            return f"{where}.{key}={value}"
    return None


def _to_dataclass(schema: type, node: Any, where: str) -> Any:
    """Merge ``node`` into the structured ``schema`` (type checks), refuse non-finite numbers, build
    the dataclass (range checks)."""
    try:
        merged = OmegaConf.merge(OmegaConf.structured(schema), node)
        found = _non_finite(OmegaConf.to_container(merged, resolve=True, throw_on_missing=False), where)
        if found:
            raise ConfigError(f"{found} must be a finite number")
        return OmegaConf.to_object(merged)
    except OmegaConfBaseException as exc:
        msg = str(exc).splitlines()[0]
        key = getattr(exc, "full_key", None)
        raise ConfigError(f"{where}.{key}: {msg}" if key else f"{where}: {msg}") from None


def scenario_from(node: Any) -> ScenarioConfig:
    return _to_dataclass(ScenarioConfig, node, "scenario")


def figure_scenario(base: Any, values: Mapping[str, Any], where: str) -> ScenarioConfig:
    """:func:`scenario_from` of the scenario ``base`` with a figure's (or table's) own ``values``
    merged in; an error about one of them names it where the user set it, ``<where>.<key>`` (e.g.
    ``figure_configs.coverage_vs_density.fov_deg``), not ``scenario.<key>``."""
    try:
        return scenario_from(OmegaConf.merge(base, dict(values)))
    except ConfigError as exc:
        message = str(exc)
        for key in values:
            message = re.sub(rf"\bscenario\.{re.escape(str(key))}\b", f"{where}.{key}", message)
        raise ConfigError(message) from None


def method_from(node: Any, region_m: float | None = None) -> Any:
    """The method's dataclass (by ``name``); with ``region_m``, also its region-dependent checks."""
    name = node.get("name") if isinstance(node, (dict, DictConfig)) else None
    if name not in METHOD_SCHEMAS:
        raise ConfigError(f"method={name!r} is not a known method; allowed: {sorted(METHOD_SCHEMAS)} (a new method "
                          f"also needs its schema in METHOD_SCHEMAS, aiotlib/config.py: README 'Extending')")
    known = {f.name for f in fields(METHOD_SCHEMAS[name])}
    foreign = [k for k in node if k not in known]
    owners = sorted(m for m, schema in METHOD_SCHEMAS.items()
                    if m != name and foreign and set(foreign) <= {f.name for f in fields(schema)})
    if owners:  # method.name=lp on the grid's settings: the group was not switched
        raise ConfigError(f"method.name={name!r} is set on the settings of method {' or '.join(owners)} "
                          f"(method.{foreign[0]} is not a setting of {name}): choose the method with method={name}, "
                          f"which loads its settings")
    method = _to_dataclass(METHOD_SCHEMAS[name], node, "method")
    if region_m is not None and hasattr(method, "check_region"):
        method.check_region(region_m)
    return method


def profile_from(node: Any, region_m: float, sweep: bool = True) -> ProfileConfig:
    """The profile's dataclass, checked for a figure sweep, or (``sweep=False``, as ``optimize``
    uses it) for its evaluation resolution only."""
    prof = _to_dataclass(ProfileConfig, node, "profile")
    prof.validate(region_m) if sweep else prof.validate_resolution(region_m)
    return prof


def _hydra_compose(config_name: str, overrides: list[str]) -> DictConfig:
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir

    with initialize_config_dir(config_dir=str(conf_dir()), version_base="1.3"):
        return hydra_compose(config_name=config_name, overrides=overrides)


def compose(config_name: str, overrides: list[str] | None = None) -> DictConfig:
    """Compose ``conf/<config_name>.yaml`` with Hydra overrides (``version_base="1.3"``).

    Raises:
        ConfigError: one line (:func:`hydra_error_message`); for a key that does not exist, the
            keys that do at that level.
    """
    from hydra.errors import HydraException

    overrides = list(overrides or [])
    check_additions(config_name, overrides)
    try:
        cfg = _hydra_compose(config_name, overrides)
        OmegaConf.to_container(cfg, resolve=True)  # an interpolation that fails (${oc.env:UNSET}) fails here
    except (HydraException, OmegaConfBaseException) as exc:
        message = hydra_error_message(exc)
        key = getattr(exc.__cause__, "full_key", None) or getattr(exc, "full_key", None)
        if "is not in struct" in str(exc.__cause__) and key:  # a typo in a key: list the real ones
            node = _node_beside(config_name, overrides, key)
            if node is not None:
                keys = sorted(map(str, node.keys()))
                parent = key.rsplit(".", 1)[0] if "." in key else f"the {config_name} config"
                named = f" (method={node.get('name')})" if parent == "method" and isinstance(node.get("name"), str) else ""
                message = f"{key} is not a key of {parent}{named}; its keys: {', '.join(keys)}"
                if OPEN_MAPS & set(key.split(".")):  # an open map (empty in this profile): entries are added
                    given = next((o for o in overrides if o.split("=", 1)[0].startswith(key)), key + "=...")
                    message = (f"{key} is not a key of {parent} (its keys: {', '.join(keys) or 'none'}); "
                               f"add an entry with a leading +: +{given.lstrip('+~')}")
        elif key and not message.startswith(str(key)):
            message = f"{key}: {message}"
        raise ConfigError(message) from None
    except ValueError as exc:  # Hydra's "Config group override must be a string or a list. Got int" (method=5)
        raise ConfigError(f"{exc} (a config group such as method= names one of its files, e.g. method=lp)") from None
    except TypeError:  # Hydra's "argument of type 'int' is not iterable" from its defaults list (profile=[1,2])
        groups = [o for o in overrides if "=" in o and (conf_dir() / o.split("=", 1)[0].lstrip("+~")).is_dir()
                  and not o.split("=", 1)[1].replace("_", "").isalnum()]
        raise ConfigError(f"{' '.join(groups) or ' '.join(overrides)}: a config group names one of its files "
                          "(e.g. profile=quick, method=lp), not a list or a number") from None
    return cfg


#: Config maps whose keys are open (a profile's name, a method's): ``+...densities_for_profile.mine=[...]``
#: adds an entry; everywhere else the keys are fixed, and ``+`` adding one is a typo.
OPEN_MAPS = frozenset({"densities_for_profile", "method_overrides", "figures_dir_of_profile"})


def check_additions(config_name: str, overrides: list[str]) -> None:
    """Refuse ``+key=...`` / ``++key=...`` adding a key the config does not have (``+seedd=3`` or
    ``+figure_configs.min_density.targetz=[0.5]`` would pass silently, change nothing but the
    results' key, and start a recompute), except inside ``OPEN_MAPS``; and ``~key`` removing a
    top-level key the config has (it needs them all). Schemas check the rest."""
    edits = [(o.split("=", 1)[0], o) for o in overrides if o.startswith(("+", "~"))]
    if not edits:
        return
    base = _hydra_compose(config_name, [])
    for name, override in edits:
        key = name.lstrip("+~")
        parent, _, leaf = key.rpartition(".")
        if name.startswith("~"):
            if not parent and key in base:
                raise ConfigError(f"{override} removes {key}, which the {config_name} config needs; set it instead ({key}=...)")
            continue
        if OPEN_MAPS & set(key.split(".")[:-1]) or OmegaConf.select(base, key, default=_ABSENT) is not _ABSENT:
            continue
        node = OmegaConf.select(base, parent, default=None) if parent else base
        if isinstance(node, DictConfig):
            where = parent or f"the {config_name} config"
            raise ConfigError(f"{key} is not a key of {where}; its keys: {', '.join(sorted(map(str, node.keys())))}")


_ABSENT = object()


def _node_beside(config_name: str, overrides: list[str], key: str) -> DictConfig | None:
    """The node at the level of ``key`` (a dotted key that does not exist): that of the config
    composed without the overrides that name ``key``; None where that does not compose."""
    def names_key(override: str) -> bool:
        name = override.split("=", 1)[0].lstrip("+~")
        return name == key or name.startswith(key + ".")

    parent = key.rsplit(".", 1)[0] if "." in key else ""
    try:
        cfg = _hydra_compose(config_name, [o for o in overrides if not names_key(o)])
        node = OmegaConf.select(cfg, parent) if parent else cfg
    except Exception:  # only a better message is at stake
        return None
    return node if isinstance(node, DictConfig) else None


def hydra_error_message(exc: BaseException) -> str:
    """One line from a Hydra/OmegaConf error: its first line, the cause's where that says more, and
    the available options of a config group (``method=nope``)."""
    lines = [line.strip() for line in str(exc).splitlines()
             if line.strip() and not line.strip().startswith(("full_key:", "object_type="))]  # OmegaConf's context
    message = lines[0] if lines else type(exc).__name__
    if len(lines) > 1 and not lines[1].startswith(("See ", "Available options", "Config search path")):
        message += f": {lines[1]}"  # e.g. the parser's "missing EQUAL at '<EOF>'"
    cause = exc.__cause__
    if cause is not None and str(cause).strip():
        message += f" ({str(cause).splitlines()[0].strip()})"
    if any(line.startswith("Available options") for line in lines):
        start = next(i for i, line in enumerate(lines) if line.startswith("Available options"))
        options = [line for line in lines[start + 1:] if ":" not in line and "=" not in line]
        message += f"; available: {', '.join(options)}"
    return message


def resolved_dict(cfg: DictConfig) -> dict[str, Any]:
    """Plain-container copy of a config with interpolations resolved."""
    return OmegaConf.to_container(cfg, resolve=True)  # type: ignore[return-value]


def config_hash(obj: Any) -> str:
    """Stable short hash of a JSON-able object (sorted keys)."""
    blob = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


#: Modules that only present results (plots, tables from cached results, drivers, benchmarks):
#: they cannot change a number of a results table, so editing them does not invalidate the cache
#: (the driver re-executes every notebook, so plots always use the current code). A name ending in
#: ``/`` is a whole package: ``plotting/`` holds the journal style and every figure's ``plot``.
PRESENTATION_MODULES = frozenset({
    "plotting/", "__main__.py", "experiments/claims.py", "experiments/paper_tables.py",
    "experiments/run_figures.py", "experiments/sweep.py", "experiments/bench.py",
})


def is_presentation_module(relative_path: str) -> bool:
    """Whether a module (its path below the package, ``/``-separated) is in ``PRESENTATION_MODULES``."""
    return any(relative_path == m or (m.endswith("/") and relative_path.startswith(m)) for m in PRESENTATION_MODULES)


def code_tokens(source: str) -> str:
    """The part of a module's source that can change what it computes, as one string: its tokens
    (type and text, one per line) without comments, docstrings, blank lines and the spacing
    between tokens. Editing a comment or a docstring, or re-wrapping a line, leaves it unchanged;
    any other edit (a name, a number, an operator, the indentation of a block) changes it. Line
    ends are read as Python reads them (``\\r\\n`` and ``\\r`` as ``\\n``).

    A docstring is the string literal that opens a module, class or function body (ast's
    definition), with the end of its line.
    """
    source = source.replace("\r\n", "\n").replace("\r", "\n")  # as Python reads a source file
    tree = ast.parse(source)
    docstrings = set()
    for node in ast.walk(tree):
        if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and node.body:
            first = node.body[0]
            if isinstance(first, ast.Expr) and isinstance(first.value, ast.Constant) and isinstance(first.value.value, str):
                docstrings.add(((first.lineno, first.col_offset), (first.end_lineno, first.end_col_offset)))
    kept, skip_newline = [], False
    for tok in tokenize.generate_tokens(io.StringIO(source).readline):
        if tok.type in (tokenize.COMMENT, tokenize.NL):
            continue
        if tok.type == tokenize.STRING and any(start <= tok.start and tok.end <= end for start, end in docstrings):
            skip_newline = True  # the docstring's own line ends with the next NEWLINE token
            continue
        if skip_newline and tok.type == tokenize.NEWLINE:
            skip_newline = False
            continue
        skip_newline = False
        kept.append(f"{tokenize.tok_name[tok.type]} {tok.string!r}")
    return "\n".join(kept)


@functools.lru_cache(maxsize=1)
def code_version(package_dir: Path = PACKAGE_DIR) -> str:
    """Hash of the library's source files that compute results: results computed by other code
    are never reused (``PRESENTATION_MODULES`` are left out). Each file is hashed as its
    :func:`code_tokens`, so comments, docstrings and spacing do not count.

    Computed once per process, so a file edited while a sweep runs cannot split its results.
    """
    h = hashlib.sha256()
    for path in sorted(package_dir.rglob("*.py")):
        rel = path.relative_to(package_dir).as_posix()
        if is_presentation_module(rel):
            continue
        h.update(rel.encode())
        h.update(b"\0")
        h.update(code_tokens(path.read_text(encoding="utf-8")).encode())
        h.update(b"\0")
    return h.hexdigest()[:16]


def resolve_path(path: str) -> Path:
    """A config path: absolute as given, relative to the repository root otherwise."""
    p = Path(path)
    return p if p.is_absolute() else REPO_DIR / p
