"""coopdyn — dynamics of cooperative robot arms holding a rigid, flexible or articulated object."""

from coopdyn.errors import (
    ConfigError,
    CoopdynError,
    DynamicsError,
    KinematicsError,
    ModelError,
    SimulationError,
    StateError,
)

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "CoopdynError",
    "DynamicsError",
    "KinematicsError",
    "ModelError",
    "SimulationError",
    "StateError",
    "__version__",
]
