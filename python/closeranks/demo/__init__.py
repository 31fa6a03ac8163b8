"""``closeranks demo``: the main job on built-in examples, and its report page."""

from .demo import DEMO_CASES, run_demo
from .page import SIMULATION_CASES, SimulationCase, demo_simulation, run_case, write_demo_report

__all__ = [
    "run_demo",
    "DEMO_CASES",
    "write_demo_report",
    "demo_simulation",
    "run_case",
    "SimulationCase",
    "SIMULATION_CASES",
]
