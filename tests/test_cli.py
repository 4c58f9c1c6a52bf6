"""The ``coopdyn`` command: every subcommand on the paper's cases, and one-line errors with exit status 1."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import coopdyn
from coopdyn.cli import main

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "models" / "cases"


def test_info_reports_class_rank_and_modes(capsys):
    assert main(["info", str(CASES / "flexible.toml")]) == 0
    out = capsys.readouterr().out
    assert "flexible: W_s is 25x3, rank 3" in out
    assert "redundancy 0" in out
    assert "72.68" in out  # first free-free bending frequency (Hz)
    assert "passive ['joint1', 'joint3']" in out


def test_inverse_writes_torques_equal_to_the_api(tmp_path):
    system = coopdyn.load(CASES / "rigid.toml")
    start = system.initial_state()
    trajectory = tmp_path / "lift.csv"
    rows = [[t, 0.6, 0.7 + 0.05 * t**2, 0.0, 0.0, 0.1 * t, 0.0, 0.0, 0.1, 0.0] for t in (0.0, 0.1, 0.2)]
    with trajectory.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(["t", "x", "y", "theta", "vx", "vy", "wz", "ax", "ay", "alphaz"])
        writer.writerows(rows)
    out = tmp_path / "tau.csv"
    assert main(["inverse", str(CASES / "rigid.toml"), "--trajectory", str(trajectory), "--out", str(out)]) == 0
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert table.shape == (3, 7)
    pose = start.pose.copy()
    pose[1, 3] = 0.7 + 0.05 * 0.2**2
    state = system.state_from_object(pose, [0.0, 0.02, 0.0], q_guess=start.q)
    expected = system.inverse_dynamics(state, np.array([0.0, 0.1, 0.0]))
    assert np.max(np.abs(table[2, 1:] - expected)) < 1e-9


def test_simulate_writes_csv_and_figure(tmp_path):
    out = tmp_path / "run"
    assert main(["simulate", str(CASES / "rigid.toml"), "--t", "0.1", "--dt", "0.01", "--out", str(out)]) == 0
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert table.shape[0] == 11
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    # Held by its static-equilibrium torques, the object stays put.
    assert np.max(np.abs(table[:, header.index("p_y")] - 0.7)) < 1e-9
    assert (out / "trajectory.png").stat().st_size > 10_000


def test_simulate_with_a_torque_file(tmp_path):
    torques = tmp_path / "tau.csv"
    torques.write_text("t,tau_0,tau_1,tau_2,tau_3,tau_4,tau_5\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n")
    out = tmp_path / "fall"
    args = ["simulate", str(CASES / "rigid.toml"), "--t", "0.05", "--dt", "0.01", "--tau", str(torques)]
    assert main([*args, "--out", str(out)]) == 0
    table = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert table[-1, header.index("p_y")] < 0.7 - 1e-4  # with no torque it falls


def test_reproduce_one_case(tmp_path, capsys):
    assert main(["reproduce", "--case", "rigid", "--out", str(tmp_path)]) == 0
    summary = (tmp_path / "summary.md").read_text()
    assert "| rigid | rigid | 3×6 rank 3 |" in summary
    assert (tmp_path / "fig4_rigid_acceleration.png").exists()
    assert (tmp_path / "fig5_rigid_internal_force.png").exists()
    row = next(line for line in summary.splitlines() if line.startswith("| rigid"))
    acceleration_error = float(row.split("|")[5])
    assert acceleration_error < 1e-9


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["info", "missing.toml"], "missing.toml"),
        (["simulate", str(CASES / "rigid.toml"), "--t", "-1"], "t_final"),
        (["inverse", str(CASES / "rigid.toml"), "--trajectory", "nope.csv"], "nope.csv"),
    ],
)
def test_errors_are_one_line_with_status_1(argv, message, capsys):
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert err.startswith("coopdyn: error: ")
    assert message in err
    assert err.count("\n") == 1


def test_bad_system_file_names_the_key(tmp_path, capsys):
    broken = tmp_path / "broken.toml"
    text = (CASES / "rigid.toml").read_text().replace("mass = 2.0", "mass = -2.0")
    broken.write_text(text.replace('"../planar_3r/', f'"{ROOT / "models" / "planar_3r"}/'))
    assert main(["info", str(broken)]) == 1
    err = capsys.readouterr().err
    assert "broken.toml" in err and "object.mass" in err


def test_console_entry_point_help():
    result = subprocess.run(
        [sys.executable, "-m", "coopdyn", "--help"], capture_output=True, text=True, check=False, timeout=60
    )
    assert result.returncode == 0
    for command in ("info", "inverse", "simulate", "reproduce"):
        assert command in result.stdout
