"""Real robots from example-robot-data, located offline in the installed distribution.

example-robot-data (>= 6.0) ships its URDFs and meshes inside its wheel, under
``cmeel.prefix/share/example-robot-data/robots/<package>/...``; the Python loader that used to find them now lives
in a separate package. This module finds them from the installed distribution's metadata, without network access
and without that loader::

    >>> from coopdyn.robots import robot_urdf
    >>> robot_urdf("ur5").name
    'ur5_robot.urdf'

URDF mesh references of the form ``package://ur_description/meshes/...`` resolve against
:func:`robot_package_dir`. Dynamics never needs them.

Suggested grasp (tool) frames, for :class:`coopdyn.arm.Arm`: ``"tool0"`` (UR arms), ``"panda_hand_tcp"``
(Panda), ``"left_gripper"`` / ``"right_gripper"`` (Baxter, one 7-joint arm each from the same URDF).
"""

from __future__ import annotations

import importlib.metadata
import pathlib
from types import MappingProxyType

from coopdyn.errors import ModelError

__all__ = ["ROBOTS", "robot_package_dir", "robot_urdf"]

_DISTRIBUTION = "example-robot-data"
_ROBOTS_DIR = "cmeel.prefix/share/example-robot-data/robots"

#: Known robot names -> URDF path relative to :func:`robot_package_dir`.
ROBOTS: MappingProxyType[str, str] = MappingProxyType(
    {
        "ur3": "ur_description/urdf/ur3_robot.urdf",
        "ur5": "ur_description/urdf/ur5_robot.urdf",
        "ur10": "ur_description/urdf/ur10_robot.urdf",
        "panda": "panda_description/urdf/panda.urdf",
        "baxter": "baxter_description/urdf/baxter.urdf",
        "kinova": "kinova_description/robots/kinova.urdf",
        "xarm7": "xarm_description/urdf/xarm7.urdf",
        "z1": "z1_description/urdf/z1.urdf",
        "so100": "so_arm_description/urdf/so100.urdf",
        "so101": "so_arm_description/urdf/so101.urdf",
        "double_pendulum": "double_pendulum_description/urdf/double_pendulum.urdf",
    }
)


def robot_package_dir() -> pathlib.Path:
    """Directory holding example-robot-data's ROS packages (``ur_description``, ``panda_description``, ...).

    This is the directory against which ``package://<pkg>/...`` mesh URIs resolve.

    Raises:
        ModelError: example-robot-data is not installed, or its wheel does not have the expected layout.
    """
    try:
        dist = importlib.metadata.distribution(_DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelError(
            f"the Python distribution {_DISTRIBUTION!r} is not installed; install it (pip install "
            f"'{_DISTRIBUTION}>=6.0') to use its robots"
        ) from exc
    root = pathlib.Path(str(dist.locate_file(_ROBOTS_DIR)))
    if not root.is_dir():
        raise ModelError(
            f"{_DISTRIBUTION} {dist.version} is installed but has no robot folder at {root} "
            f"(expected its URDFs under {_ROBOTS_DIR}/, as in version 6.0)"
        )
    return root


def robot_urdf(name: str) -> pathlib.Path:
    """Absolute path of the URDF of a known example-robot-data robot.

    Args:
        name: one of :data:`ROBOTS` (case-insensitive), e.g. ``"ur5"``, ``"panda"``, ``"baxter"``.

    Returns:
        Path of an existing ``.urdf`` file.

    Raises:
        ModelError: unknown name (the message lists the known ones), or the file is missing from the installed
            distribution.
    """
    key = str(name).strip().lower()
    if key not in ROBOTS:
        raise ModelError(f"unknown robot {name!r}; known robots: {', '.join(sorted(ROBOTS))}")
    path = robot_package_dir() / ROBOTS[key]
    if not path.is_file():
        raise ModelError(f"robot {name!r}: its URDF {path} is missing from the installed {_DISTRIBUTION}")
    return path
