"""Grid + static duty cycling (paper Sec. IV-A): the baseline and the RL method's starting point.

Devices sit on a regular lattice over the region and follow a fixed periodic active/sleep
pattern ``(t_on, t_off)`` that meets their average harvesting budget, ``f_j = c f_max`` with
``c = duty_cycle_fraction`` (1 = exactly energy-neutral on average). The pattern does not adapt
to the battery: a request that finds the battery below ``E_act`` is simply missed.

The paper fixes neither the lattice for a count N that is not a product, nor the orientations, nor
the phases; each is a config value (``conf/method/grid.yaml``) and the README shows their ablation:

* ``lattice``: ``square`` (``ceil(sqrt N)`` columns) or ``triangular`` (same rows, odd rows
  shifted by half a spacing: the row shift of the triangular lattice that the paper cites from
  Dou et al. as the always-on optimum, not that lattice's spacing of sqrt(3) r_max);
* ``fill``: where the last, partly filled row puts its devices (``centered`` or ``row_major``);
* ``orientation``: ``aligned`` (all 0 deg; the default, best on average in the ablation),
  ``rotating`` (orientation index ``(row + col) mod ceil(360 / fov)``, so that neighbours look
  different ways), ``inward`` (towards the region's centre) or ``random`` (uniform, redrawn per run);
* ``phase``: ``random`` (uniform per device, redrawn per run), ``aligned`` or ``staggered``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from aiotlib.config import GridMethodConfig, ScenarioConfig
from aiotlib.model.deployment import Deployment


def lattice_positions(n_devices: int, region_m: float, lattice: str, fill: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions of N devices on a lattice of cell centres over ``[0, L]^2``.

    Returns:
        ``(x_m, y_m, row, col)``, each of shape ``(N,)``; rows are filled bottom-up.
    """
    n_cols = math.ceil(math.sqrt(n_devices))
    n_rows = math.ceil(n_devices / n_cols)
    dx, dy = region_m / n_cols, region_m / n_rows
    xs, ys, rows, cols = [], [], [], []
    for r in range(n_rows):
        in_row = min(n_cols, n_devices - r * n_cols)
        offset = (n_cols - in_row) / 2.0 if fill == "centered" else 0.0
        # rows alternate -dx/4, +dx/4 (a lone row stays centred: N = 1, 2)
        shift = (0.25 if r % 2 else -0.25) if lattice == "triangular" and n_rows > 1 else 0.0
        for c in range(in_row):
            xs.append((c + 0.5 + offset + shift) * dx)
            ys.append((r + 0.5) * dy)
            rows.append(r)
            cols.append(c)
    return np.asarray(xs), np.asarray(ys), np.asarray(rows), np.asarray(cols)


def lattice_orientations(
    x_m: np.ndarray, y_m: np.ndarray, row: np.ndarray, col: np.ndarray, region_m: float, fov_deg: float, mode: str,
    rng: np.random.Generator,
) -> np.ndarray:
    """FoV centres (degrees) of lattice devices for the ``orientation`` modes of the module doc."""
    n = x_m.shape[0]
    if fov_deg >= 360.0 or mode == "aligned":
        return np.zeros(n)
    if mode == "rotating":
        n_dir = math.ceil(360.0 / fov_deg - 1e-9)
        return ((row + col) % n_dir) * (360.0 / n_dir)
    if mode == "inward":
        return np.degrees(np.arctan2(region_m / 2 - y_m, region_m / 2 - x_m))
    if mode == "random":
        return rng.random(n) * 360.0
    raise ValueError(f"unknown orientation mode {mode!r}")


@dataclass(frozen=True)
class GridResult:
    """Output of :func:`optimize_grid`: the deployment (no counts yet) and the method's runtime."""

    deployment: Deployment
    runtime_s: float


def optimize_grid(scenario: ScenarioConfig, method: GridMethodConfig, rng: np.random.Generator) -> GridResult:
    """Place N devices on the lattice and give each the static duty cycle ``c f_max``; O(N)."""
    start = time.perf_counter()
    n = scenario.devices
    x, y, row, col = lattice_positions(n, scenario.region_m, method.lattice, method.fill)
    orient = lattice_orientations(x, y, row, col, scenario.region_m, scenario.fov_deg, method.orientation, rng)
    duty = np.full(n, method.duty_cycle_fraction * scenario.f_max)
    runtime = time.perf_counter() - start
    dep = Deployment(
        region_m=scenario.region_m,
        sensor=scenario.sensor,
        window_tti=scenario.window_tti,
        x_m=x,
        y_m=y,
        orientation_deg=orient,
        duty_cycle=duty,
        energy=scenario.energy,
        horizon_tti=scenario.horizon_tti,
        t_on_tti=method.t_on_tti,
        method="grid",
    )
    return GridResult(deployment=dep, runtime_s=runtime)

