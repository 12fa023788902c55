"""The deployment methods of the paper (Sec. IV): each takes plain configs and a generator and
returns a result record holding a :class:`~aiotlib.model.deployment.Deployment` and its runtime.

``METHODS`` maps ``method.name`` to the optimiser: the paper's four and this project's ``decay_greedy``.
"""

from aiotlib.methods.decay_greedy import optimize_decay_greedy
from aiotlib.methods.grid import optimize_grid
from aiotlib.methods.lp import optimize_lp


def optimize_rl(scenario, method, rng):
    """RL / LP+RL (``aiotlib.methods.rl``), imported on first use so that torch loads only when needed."""
    from aiotlib.methods.rl import optimize_rl as _optimize_rl

    return _optimize_rl(scenario, method, rng)


METHODS = {"grid": optimize_grid, "lp": optimize_lp, "rl": optimize_rl, "lp_rl": optimize_rl,
           "decay_greedy": optimize_decay_greedy}

#: Whether a method's result depends only on its config and scenario (not on its generator), so
#: that Monte Carlo runs of one scenario may share a single optimisation.
DETERMINISTIC = {
    "grid": lambda cfg: cfg.orientation != "random",
    "lp": lambda cfg: cfg.tie_break == "coordinates",
    "rl": lambda cfg: False,
    "lp_rl": lambda cfg: False,
    "decay_greedy": lambda cfg: True,
}



def _registered(name: str) -> None:
    """Refuse, naming the registries, a method that has a config and a schema but is missing here."""
    from aiotlib.errors import ConfigError

    missing = [reg for reg, table in (("METHODS", METHODS), ("DETERMINISTIC", DETERMINISTIC)) if name not in table]
    if missing:
        raise ConfigError(f"method={name!r} has a config but is not in {' and '.join(missing)} of "
                          f"aiotlib/methods/__init__.py; known there: {sorted(METHODS)} (README 'Extending')")


def method_function(name: str):
    """The optimiser of method ``name`` (``METHODS[name]``), or a ConfigError naming the registry."""
    _registered(name)
    return METHODS[name]


def is_deterministic(method) -> bool:
    """``DETERMINISTIC[method.name](method)``, or a ConfigError naming the registry."""
    _registered(method.name)
    return bool(DETERMINISTIC[method.name](method))


__all__ = ["DETERMINISTIC", "METHODS", "is_deterministic", "method_function", "optimize_decay_greedy", "optimize_grid",
           "optimize_lp", "optimize_rl"]
