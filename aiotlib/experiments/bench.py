"""``make bench``: timings of the hot paths and of the grid method, next to the paper's runtimes.

Timings are printed, never asserted (tests never time anything). Each case runs ``repeat`` times
and reports the best and the median wall-clock time on this machine.
"""

from __future__ import annotations

import argparse
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np

from aiotlib.config import compose, method_from, scenario_from
from aiotlib.methods.grid import optimize_grid
from aiotlib.methods.lp import optimize_lp
from aiotlib.model.coverage import Layout, evaluate_counts
from aiotlib.model.energy import EnergyModel, window_counts
from aiotlib.model.geometry import EvaluationGrid, Sensor
from aiotlib.model.operation import operate_static_schedule

def timed(fn: Callable[[], object], repeat: int) -> tuple[float, float]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times), statistics.median(times)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m aiotlib.experiments.bench")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--skip-1cm", action="store_true", help="skip the h = 1 cm kernel case")
    args = parser.parse_args(argv)
    rng = np.random.default_rng(0)
    n = 400
    energy = EnergyModel(0.1, 0.1, 10)
    rows = []

    def sim():
        return operate_static_schedule(np.full(n, 0.1), energy, 10_000, np.random.default_rng(1))

    rows.append(("energy simulator, N=400, T=10,000 TTIs, f=0.1", *timed(sim, args.repeat)))
    counts = window_counts(sim().sensed, 1000)
    layout = Layout(rng.random(n) * 20, rng.random(n) * 20, rng.random(n) * 360, Sensor(360.0, 3.0, 1.0))
    for h in (0.05, 0.01):
        if h == 0.01 and args.skip_1cm:
            continue
        grid = EvaluationGrid(20.0, h)
        rows.append((f"coverage kernel, N=400, FoV 360, K=10, h={h} m ({grid.n_points:,} points)",
                     *timed(lambda: evaluate_counts(layout, counts, grid), max(1, args.repeat if h > 0.01 else 1))))
    cfg = compose("optimize", ["scenario.n_devices=100", "scenario.fov_deg=60", "scenario.f_max=0.1"])
    scenario, method = scenario_from(cfg.scenario), method_from(cfg.method)
    rows.append(("grid method (optimisation only), N=100, FoV 60, f_max=0.1",
                 *timed(lambda: optimize_grid(scenario, method, np.random.default_rng(0)), args.repeat)))
    lp_cfg = compose("optimize", ["method=lp", "scenario.n_devices=100", "scenario.fov_deg=60", "scenario.f_max=0.1"])
    lp_scenario, lp_method = scenario_from(lp_cfg.scenario), method_from(lp_cfg.method, 20.0)
    breakdowns = []

    def lp_run():
        breakdowns.append(optimize_lp(lp_scenario, lp_method, None).runtime_breakdown_s)

    rows.append(("LP method (matrix + relaxation + Algorithm 1 + knapsack), N=100, FoV 60, f_max=0.1",
                 *timed(lp_run, args.repeat)))
    from aiotlib.methods.rl import optimize_rl
    from aiotlib.rng import derive_rng

    rl_reports = {}
    for name in ("rl", "lp_rl"):
        rl_cfg = compose("optimize", [f"method={name}", "scenario.n_devices=100", "scenario.fov_deg=60",
                                      "scenario.f_max=0.1"])
        rl_scenario, rl_method = scenario_from(rl_cfg.scenario), method_from(rl_cfg.method, 20.0)

        def rl_run(s=rl_scenario, m=rl_method, key=name):
            rl_reports[key] = optimize_rl(s, m, derive_rng(0, "bench", key))

        rows.append((f"{name} method ({rl_method.episodes} episodes), N=100, FoV 60, f_max=0.1", *timed(rl_run, 1)))
    print(f"# aiot-coverage benchmarks ({platform.processor() or platform.machine()}, Python {platform.python_version()})")
    print(f"{'case':<90} {'best s':>9} {'median s':>9}")
    for name, best, med in rows:
        print(f"{name:<90} {best:9.4f} {med:9.4f}")
    best = min(breakdowns, key=lambda b: sum(b.values()))
    print("LP method, where the time goes (best run): " + ", ".join(f"{k} {v:.3f}" for k, v in best.items()))
    for key, res in rl_reports.items():
        conv = res.convergence_episode
        print(f"{key}: " + ", ".join(f"{k} {v:.3f}" for k, v in res.runtime_breakdown_s.items())
              + f"; eq. (14) convergence at episode {conv} after {res.convergence_time_s:.2f} s")
    paper = dict(compose("figures", []).table_configs.runtime.paper_runtime_s)
    print(f"paper's reported runtimes (MATLAB, laptop; conf/table/runtime.yaml): {paper}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
