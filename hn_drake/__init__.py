"""hn_drake: head-neck postural stabilisation under trunk perturbation (MPC model of the
CNS, after Messiou, Happee & Papaioannou) on Drake's systems framework."""

from hn_drake.scenario import CONFIGURATIONS, ControllerConfig, Scenario
from hn_drake.simulate import SimulationResult, simulate

__all__ = ["CONFIGURATIONS", "ControllerConfig", "Scenario", "SimulationResult", "simulate"]
__version__ = "0.1.0"
