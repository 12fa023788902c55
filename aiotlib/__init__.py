"""aiotlib: the model and methods of "Energy-Neutral Coverage Optimization by Joint Deployment and
Scheduling in Ambient IoT Devices with Directional Sensing" (Ruiz-Guirola et al.).

Layers: :mod:`aiotlib.model` (sensing, energy, coverage, deployments) -> :mod:`aiotlib.methods`
(grid, LP, RL, LP+RL) -> :mod:`aiotlib.experiments` (CLI pipeline, sweeps, figures, benchmarks).
"""

__version__ = "0.1.0"
