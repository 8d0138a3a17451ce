"""coop from Python: URDF chains and their dynamics, scenarios, the simulation step and the
cooperative controller (docs/python.md).

    import coop, numpy as np
    chain = coop.Chain.from_urdf("robots/ur5.urdf", base="base_link", tip="tool0")
    tau = chain.rnea(q, qd, qdd)
    sim = coop.Simulation(coop.Scenario.load("examples/dual_two_link/ctc.toml"))
    summary = sim.run()
"""

from ._errors import (
    CoopError,
    ConfigError,
    DynamicsError,
    FileError,
    ScenarioError,
    SimulationStopped,
    UrdfError,
)
from ._coop import Chain, CooperativeController, Scenario, Simulation, Sweep, __version__
from ._coop import Measurement
from ._coop import SimState

__all__ = [
    "Chain",
    "Scenario",
    "Simulation",
    "CooperativeController",
    "Sweep",
    "Measurement",
    "SimState",
    "CoopError",
    "ConfigError",
    "DynamicsError",
    "FileError",
    "ScenarioError",
    "SimulationStopped",
    "UrdfError",
    "__version__",
]
