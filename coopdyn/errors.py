"""coopdyn's exceptions: one small hierarchy, every message names the file, key or item at fault.

All errors raised on purpose by coopdyn derive from :class:`CoopdynError`, so a caller can catch
``coopdyn.CoopdynError`` and be sure that nothing else was meant to escape.
"""

from __future__ import annotations


class CoopdynError(Exception):
    """Base class of every error coopdyn raises on purpose."""


class ModelError(CoopdynError):
    """A URDF, mesh or physical parameter is unusable (names the file and the element)."""


class ConfigError(CoopdynError):
    """A system (TOML) file is invalid (names the file, the dotted key, the value and what was expected)."""


class StateError(CoopdynError):
    """A runtime input (q, dq, pose, twist, tau, ...) has the wrong shape, is not finite, or is inconsistent."""


class KinematicsError(CoopdynError):
    """Inverse kinematics failed, a pose is unreachable, or a Jacobian is singular."""


class DynamicsError(CoopdynError):
    """A dynamic model cannot be evaluated or cannot produce what was asked."""


class SimulationError(CoopdynError):
    """A time integration diverged or could not continue."""
