"""The deployment methods of the paper (Sec. IV): each takes plain configs and a generator and
returns a result record holding a :class:`~aiotlib.model.deployment.Deployment` and its runtime.

``METHODS`` maps ``method.name`` to the optimiser; later issues add ``lp``, ``rl`` and ``lp_rl``.
"""

from aiotlib.methods.grid import optimize_grid
from aiotlib.methods.lp import optimize_lp

METHODS = {"grid": optimize_grid, "lp": optimize_lp}

#: Whether a method's result depends only on its config and scenario (not on its generator), so
#: that Monte Carlo runs of one scenario may share a single optimisation.
DETERMINISTIC = {
    "grid": lambda cfg: cfg.orientation != "random",
    "lp": lambda cfg: True,
}

__all__ = ["DETERMINISTIC", "METHODS", "optimize_grid", "optimize_lp"]
