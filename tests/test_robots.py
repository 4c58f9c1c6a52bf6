"""Tests of coopdyn.robots: example-robot-data's URDFs located offline."""

from __future__ import annotations

import pytest

from coopdyn.errors import ModelError
from coopdyn.robots import ROBOTS, robot_package_dir, robot_urdf


def test_known_robots_exist() -> None:
    for name in ROBOTS:
        path = robot_urdf(name)
        assert path.is_file() and path.suffix == ".urdf"
        assert path.is_relative_to(robot_package_dir())
    assert robot_urdf("ur5").relative_to(robot_package_dir()).as_posix() == "ur_description/urdf/ur5_robot.urdf"
    assert robot_urdf("UR5") == robot_urdf("ur5")


def test_package_dir_resolves_mesh_packages() -> None:
    root = robot_package_dir()
    assert root.as_posix().endswith("cmeel.prefix/share/example-robot-data/robots")
    for package in ("ur_description", "panda_description", "baxter_description"):
        assert (root / package).is_dir()


def test_unknown_robot_lists_known_ones() -> None:
    with pytest.raises(ModelError, match=r"unknown robot 'ur6'; known robots: .*baxter.*panda.*ur5"):
        robot_urdf("ur6")
