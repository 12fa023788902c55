"""The paper's system model: sensing geometry, energy, coverage, deployments."""

from aiotlib.model.coverage import (
    CoverageResult,
    Footprint,
    Layout,
    evaluate_counts,
    footprints,
    instantaneous_coverage,
    paper_upper_bound,
)
from aiotlib.model.deployment import Deployment, load_deployment, save_deployment
from aiotlib.model.energy import EnergyModel, EnergyTrace, periodic_requests, simulate_energy, window_counts
from aiotlib.model.geometry import EvaluationGrid, Sensor, detection_probability, in_sector
from aiotlib.model.operation import operate_static_schedule

__all__ = [
    "CoverageResult",
    "Deployment",
    "EnergyModel",
    "EnergyTrace",
    "EvaluationGrid",
    "Footprint",
    "Layout",
    "Sensor",
    "detection_probability",
    "evaluate_counts",
    "footprints",
    "in_sector",
    "instantaneous_coverage",
    "load_deployment",
    "operate_static_schedule",
    "paper_upper_bound",
    "periodic_requests",
    "save_deployment",
    "simulate_energy",
    "window_counts",
]
