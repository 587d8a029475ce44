"""Simulator: virtual Slocum gliders flown through a synthetic ocean, written as a real-format
deployment archive (the built-in demo), and the two-glider twin experiment.

Public API: :func:`load_scenario`, :func:`simulate` / :class:`SimResult`, :func:`twin` /
:class:`TwinResult`. Scenario keys and the models: ``docs/simulator.md``.
"""

from pipeline.sim.scenario import Scenario, load_scenario
from pipeline.sim.simulate import SimResult, simulate
from pipeline.sim.twin import TwinResult, twin

__all__ = ["Scenario", "SimResult", "TwinResult", "load_scenario", "simulate", "twin"]
