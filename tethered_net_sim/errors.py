"""The error a run can stop with, importable without the physics (PyBullet, numba).

Bad input is a ScenarioError (scenario.py), raised before a run starts; a SimulationError is
a state the model cannot continue from, met during the run.
"""
from __future__ import annotations


class SimulationError(RuntimeError):
    """The run cannot go on; the text says when and why."""
