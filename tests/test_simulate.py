"""Simulation of the direct model: energy conservation and balance, closure, determinism, outputs, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import coopdyn
from coopdyn import control, validation
from coopdyn.config import load

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "models" / "cases"


UNDAMPED = {
    "rigid": {},
    "articulated": {"damping = [5.0, 5.0, 0.02]": "damping = [0.0, 0.0, 0.0]"},
    # The paper's 22 modes reach 18 kHz and cost about a minute per simulated second (benchmarks/); energy
    # conservation of the beam model is checked over the full second with its 4 lowest modes (up to 650 Hz).
    "flexible": {"damping_ratio = 0.01": "damping_ratio = 0.0", "n_modes = 22": "n_modes = 4"},
}


def kinetic_energies(system, trajectory):
    energies = [system.energy(validation.state_at(system, trajectory, k)) for k in range(trajectory.t.size)]
    return np.array([e["arm_kinetic"] + e["object_kinetic"] for e in energies])


def zero_torque(system):
    return lambda t, state: np.zeros(system.n_actuated)


@pytest.mark.parametrize("case", ["rigid", "articulated", "flexible"])
def test_energy_is_conserved_without_torque_or_damping(case_variant, case):
    """τ = 0, no damping, gravity on: over 1 s the system falls and the total energy stays constant."""
    system = case_variant(case, UNDAMPED[case])
    trajectory = coopdyn.simulate(system, system.initial_state(), zero_torque(system), 1.0, 0.01, method="DOP853")
    exchanged = kinetic_energies(system, trajectory).max()
    assert exchanged > 0.1  # the run does move: energy flows from potential to kinetic
    drift = np.max(np.abs(trajectory.energy - trajectory.energy[0]))
    assert drift < 1e-6 * exchanged, (drift, exchanged)
    assert trajectory.closure.max() < 1e-8


@pytest.mark.parametrize(("case", "t_final", "rtol"), [("articulated", 1.0, 1e-9), ("flexible", 0.05, 1e-6)])
def test_damping_dissipates_energy_monotonically(case, t_final, rtol):
    """τ = 0 with the case's damping: dE/dt = −q̇_eᵀ D q̇_e ≤ 0 at every sample."""
    system = load(CASES / f"{case}.toml")
    state = system.initial_state()
    # Kick every elastic coordinate with the same energy (q̇_e,k ∝ ω_1/ω_k).
    omegas = 2 * np.pi * np.asarray(system.object.frequencies_hz)
    start = system.state_from_object(state.pose, state.twist, state.qe, 0.05 * omegas[0] / omegas, state.q)
    trajectory = coopdyn.simulate(system, start, zero_torque(system), t_final, t_final / 50, rtol=rtol)
    steps = np.diff(trajectory.energy)
    assert trajectory.energy[-1] < trajectory.energy[0] - 1e-6
    assert np.all(steps < 1e-9 * abs(trajectory.energy[0])), steps.max()


def test_power_balance_with_torques(tmp_path):
    """E(t) − E(0) = ∫ τ · q̇_a dt under a computed-torque lift (no damping in the rigid case)."""
    system = load(CASES / "rigid.toml")
    state, _ = control.static_equilibrium(system, system.initial.pose)
    reference = control.translation_reference(system, state.pose, [0.0, 0.1, 0.0], 0.5)
    tau_fn = control.computed_torque(system, reference, 100.0, 20.0, internal=np.array([0.0, 100.0, 0.0]))
    trajectory = coopdyn.simulate(system, state, tau_fn, 0.5, 0.0005)
    work = np.concatenate(
        ([0.0], np.cumsum(0.5 * np.diff(trajectory.t) * (trajectory.power[1:] + trajectory.power[:-1])))
    )
    change = trajectory.energy - trajectory.energy[0]
    assert np.max(np.abs(change - work)) < 1e-4 * np.max(np.abs(change))
    assert abs(trajectory.pose[-1][1, 3] - state.pose[1, 3] - 0.1) < 1e-4  # the lift was tracked


def test_runs_are_deterministic():
    system = load(CASES / "articulated.toml")
    state = system.initial_state()
    runs = [coopdyn.simulate(system, state, zero_torque(system), 0.2, 0.02) for _ in range(2)]
    for name in ("pose", "twist", "qe", "dqe", "q", "tau", "energy"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name


def test_trajectory_outputs(tmp_path):
    system = load(CASES / "rigid.toml")
    trajectory = coopdyn.simulate(system, system.initial_state(), zero_torque(system), 0.1, 0.01)
    assert trajectory.t.shape == (11,)
    assert trajectory.pose.shape == (11, 4, 4)
    assert trajectory.twist.shape == (11, 3)
    assert trajectory.q.shape == (11, 6)
    assert trajectory.wrenches.shape == (11, 6)
    csv_path = trajectory.to_csv(tmp_path / "run.csv")
    header = csv_path.read_text().splitlines()[0].split(",")
    table = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    assert table.shape == (11, len(header))
    assert np.allclose(table[:, header.index("p_y")], trajectory.pose[:, 1, 3])
    npz = np.load(trajectory.to_npz(tmp_path / "run.npz"))
    assert np.array_equal(npz["q"], trajectory.q)
    # Free fall for 0.1 s starting at rest: the object has gone down.
    assert trajectory.pose[-1][1, 3] < trajectory.pose[0][1, 3] - 1e-3


def test_simulation_errors_are_clear():
    system = load(CASES / "rigid.toml")
    state = system.initial_state()
    with pytest.raises(coopdyn.SimulationError, match="tau_fn returned"):
        coopdyn.simulate(system, state, lambda t, s: np.full(6, np.nan), 0.1, 0.01)
    with pytest.raises(coopdyn.SimulationError, match="expected 6"):
        coopdyn.simulate(system, state, lambda t, s: np.zeros(3), 0.1, 0.01)
    with pytest.raises(coopdyn.SimulationError, match="dt"):
        coopdyn.simulate(system, state, zero_torque(system), 0.1, -1.0)


def test_a_branch_jump_of_the_inverse_kinematics_stops_the_run():
    """Closing the loops from a prediction q + q̇ Δt, a joint that lands far from it (beyond MAX_JOINT_JUMP) means
    the inverse kinematics found another branch of the chain (an elbow flip): the run stops and names the joint."""
    from coopdyn.simulate import MAX_JOINT_JUMP, _ObjectCoordinates

    system = load(CASES / "rigid.toml")
    coordinates = _ObjectCoordinates(system)
    seed = system.initial_state().q
    coordinates._check_branch(0.1, seed, seed + 0.9 * MAX_JOINT_JUMP)  # a large but continuous move passes
    moved = seed.copy()
    moved[4] += 2.0 * MAX_JOINT_JUMP  # arm 2's second joint
    arm = system.arms[1]
    with pytest.raises(coopdyn.SimulationError, match=rf"t = 0.1 s.*{arm.name!r}.*{arm.joint_names[1]!r}.*branch"):
        coordinates._check_branch(0.1, seed, moved)
