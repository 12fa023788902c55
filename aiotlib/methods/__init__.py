"""The deployment methods of the paper (Sec. IV): each takes plain configs and a generator and
returns a result record holding a :class:`~aiotlib.model.deployment.Deployment` and its runtime.

``METHODS`` maps ``method.name`` to the optimiser; later issues add ``lp``, ``rl`` and ``lp_rl``.
"""

from aiotlib.methods.grid import optimize_grid

METHODS = {"grid": optimize_grid}

__all__ = ["METHODS", "optimize_grid"]
