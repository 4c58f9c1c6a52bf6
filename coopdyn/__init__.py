"""coopdyn — dynamics of cooperative robot arms holding a rigid, flexible or articulated object.

Pinocchio gives each arm's dynamics (:class:`Arm`), a small finite-element module the object's modes and
generalized Newton–Euler inertia (:class:`RigidObject`, :class:`BeamObject`, :class:`ArticulatedObject`), and the
coupling layer the paper's direct and inverse models (:class:`CooperativeSystem`). :func:`load` reads a system
file, :func:`simulate` integrates the direct model.
"""

from coopdyn.arm import Arm, selection_matrix
from coopdyn.config import load
from coopdyn.errors import (
    ConfigError,
    CoopdynError,
    DynamicsError,
    KinematicsError,
    ModelError,
    SimulationError,
    StateError,
)
from coopdyn.objects import ArticulatedObject, BeamObject, RigidObject
from coopdyn.simulate import Trajectory, simulate
from coopdyn.system import Classification, CooperativeSystem, InitialSpec, Solution, State

__version__ = "0.1.0"

__all__ = [
    "Arm",
    "ArticulatedObject",
    "BeamObject",
    "Classification",
    "ConfigError",
    "CoopdynError",
    "CooperativeSystem",
    "DynamicsError",
    "InitialSpec",
    "KinematicsError",
    "ModelError",
    "RigidObject",
    "SimulationError",
    "Solution",
    "State",
    "StateError",
    "Trajectory",
    "__version__",
    "load",
    "selection_matrix",
    "simulate",
]
