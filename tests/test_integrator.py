"""The implicit integration of ``coopdyn.simulate``: its Jacobian against finite differences, and Radau's work on
the paper's flexible case (held still, and moved by a torque step) counted in right-hand sides, not timed."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.integrate

import coopdyn
from coopdyn import control

CASES = Path(__file__).resolve().parent.parent / "models" / "cases"
STEP = np.array([1.0, 0.0, 0.0])  # N·m on arm 1's shoulder (benchmarks/exudyn_flexible.py's "step")


class _Captured(Exception):
    pass


def integrator_inputs(monkeypatch, system, state, tau, method="Radau"):
    """The right-hand side, Jacobian and y0 that ``simulate`` hands to ``solve_ivp`` (which is not run)."""
    captured = {}

    def capture(fun, t_span, y0, **options):
        captured.update(fun=fun, y0=y0, **options)
        raise _Captured

    monkeypatch.setattr(scipy.integrate, "solve_ivp", capture)
    with pytest.raises(_Captured):
        coopdyn.simulate(system, state, lambda t, s: tau, 1.0, 0.1, method=method)
    monkeypatch.undo()
    return captured["fun"], captured["jac"], captured["y0"]


def moving_state(system, seed=0):
    """A closed state near the initial pose, moving: twist, elastic coordinates and rates all non-zero."""
    rng = np.random.default_rng(seed)
    start = system.initial_state()
    n = system.n_modes
    qe = 1e-5 * rng.standard_normal(n) if n else None
    dqe = 1e-3 * rng.standard_normal(n) if n else None
    twist = 0.05 * rng.standard_normal(system.dim)
    return system.state_from_object(start.pose, twist, qe, dqe, start.q)


def finite_differences(fun, y, steps):
    """Central differences of ``fun(0, y)`` column by column; ``steps`` (y.size,), 0 to skip a column."""
    jacobian = np.zeros((y.size, y.size))
    for j, step in enumerate(steps):
        if step:
            plus, minus = y.copy(), y.copy()
            plus[j] += step
            minus[j] -= step
            jacobian[:, j] = (fun(0.0, plus) - fun(0.0, minus)) / (2 * step)
    return jacobian


def material_midpoint(system, trajectory):
    """World position (T, 3) of the beam's material midpoint ``p + R (0 + Φ_d(0) q_e)`` along a trajectory."""
    return np.array(
        [
            pose[:3, 3] + pose[:3, :3] @ system.object.displacement(np.zeros(3), qe)[:3]
            for pose, qe in zip(trajectory.pose, trajectory.qe, strict=True)
        ]
    )


def blocks(system, y):
    n_pose = 3 if system.motion == "planar" else 7
    d, n = system.dim, system.n_modes
    twist = np.arange(n_pose, n_pose + d)
    qe = np.arange(n_pose + d, n_pose + d + n)
    dqe = np.arange(n_pose + d + n, n_pose + d + 2 * n)
    return n_pose, twist, qe, dqe, y.size - 2, y.size - 1


def relative(analytic, numeric):
    return np.linalg.norm(analytic - numeric) / np.linalg.norm(numeric)


@pytest.mark.parametrize("case", ["rigid", "articulated", "flexible", "spatial_ur5_beam"])
def test_work_and_dissipation_rows_match_finite_differences(monkeypatch, case):
    """d(τ·q̇_a)/dν = W_s τ and d(q̇_eᵀ D q̇_e)/dq̇_e = 2 D q̇_e, and the kinematic rows, against central differences
    of the right-hand side in the velocities (1e-6, far above the inverse-kinematics rounding of ~1e-12)."""
    system = coopdyn.load(CASES / f"{case}.toml")
    state = moving_state(system)
    tau = np.linspace(1.0, 3.0, system.n_actuated)
    fun, jac, y = integrator_inputs(monkeypatch, system, state, tau)
    n_pose, twist, qe, dqe, work, dissipated = blocks(system, y)
    velocities = np.r_[twist, dqe]
    steps = np.zeros(y.size)
    steps[velocities] = 1e-6
    numeric = finite_differences(fun, y, steps)
    fun(0.0, y)  # the Jacobian is asked for where the last right-hand side was evaluated
    analytic = jac(0.0, y)
    assert np.abs(numeric[work, velocities]).max() > 0.1  # the torques do work on the moving object
    assert relative(analytic[work, velocities], numeric[work, velocities]) < 1e-6
    if system.n_modes:
        assert relative(analytic[dissipated, dqe], numeric[dissipated, dqe]) < 1e-6
    positions = slice(0, 3) if n_pose == 7 else slice(0, n_pose)  # quaternion rows are left out
    assert np.allclose(analytic[positions][:, velocities], numeric[positions][:, velocities], atol=1e-8)
    assert np.allclose(analytic[np.ix_(qe, velocities)], numeric[np.ix_(qe, velocities)], atol=1e-8)


@pytest.mark.parametrize("moving", [False, True])
def test_acceleration_rows_match_finite_differences(monkeypatch, moving):
    """The Jacobian's V̇_p and q̈_e rows (central differences of the direct model, increments 1e-6, 1e-4 in the
    velocities) against central differences of the right-hand side with other increments (pose by 3e-6, twist by
    1e-4, q_e by 3e-7, q̇_e by 3e-5), for the paper's beam (22 modes, up to 18 kHz) under a torque step: at rest in
    the sag, and while the beam moves (where the stiff part alone, −M⁻¹[:, e] K, missed the arms' configuration
    following q_e by 1e-3)."""
    system = coopdyn.load(CASES / "flexible.toml")
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    if moving:
        state = moving_state(system)
    fun, jac, y = integrator_inputs(monkeypatch, system, state, tau_eq + STEP)
    n_pose, twist, qe, dqe, _, _ = blocks(system, y)
    steps = np.zeros(y.size)
    steps[:n_pose], steps[twist], steps[qe], steps[dqe] = 3e-6, 1e-4, 3e-7, 3e-5
    numeric = finite_differences(fun, y, steps)
    fun(0.0, y)
    analytic = jac(0.0, y)
    rows = np.r_[twist, dqe]

    def error(columns):
        exact, approximate = numeric[np.ix_(rows, columns)], analytic[np.ix_(rows, columns)]
        return np.abs(approximate - exact).max() / max(np.abs(exact).max(), 1e-12)

    # Measured: at rest 3e-7 (pose), 0 (twist: both exactly zero), 5e-10 (q_e), 3e-10 (q̇_e); moving (seeds 0–3)
    # <= 2.4e-3, 1.6e-4, 1.6e-8, 4.7e-8. The pose columns of a moving state carry the inverse kinematics' and the
    # solve's rounding (accelerations to ~4e-9, cond(M) ~1.5e9) through both sets of 1e-6 differences: a per-mille
    # Jacobian, ample for Newton. The model is quadratic in the velocities, so their columns take large increments.
    assert error(np.arange(n_pose)) < (1e-2 if moving else 1e-5)
    assert error(twist) < (1e-3 if moving else 1e-5)
    assert error(qe) < 1e-5
    assert error(dqe) < 1e-6


def test_holding_the_beam_still_takes_few_newton_iterations():
    """The flexible case at static equilibrium under its equilibrium torques, 1 s at the default tolerances: Radau
    takes long steps, and its Newton iterations converge (about 1000 right-hand sides and 32 Jacobians before the
    work and dissipation rows were in the Jacobian, about 85 and 4 with them)."""
    system = coopdyn.load(CASES / "flexible.toml")
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    trajectory = coopdyn.simulate(system, state, lambda t, s: tau_eq, 1.0, 0.1)
    assert trajectory.method == "Radau"
    assert 0 < trajectory.nfev < 250, trajectory.nfev
    assert 0 < trajectory.njev <= 10, trajectory.njev
    assert np.max(np.abs(trajectory.pose[:, :3, 3] - state.pose[:3, 3])) < 1e-9  # it does hold still


def test_a_torque_step_at_a_loose_tolerance_stays_accurate():
    """1 N·m step on arm 1's shoulder for 0.2 s at rtol 1e-4, atol 1e-6 (the accuracy-matched tolerance of
    benchmarks/exudyn_flexible.py) against rtol 1e-6, atol 1e-8: the beam's material midpoint agrees within 0.3 µm
    and the energy balance holds to 1e-5 of the work, in a few hundred right-hand sides."""
    system = coopdyn.load(CASES / "flexible.toml")
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    runs = {}
    for rtol, atol in ((1e-4, 1e-6), (1e-6, 1e-8)):
        trajectory = coopdyn.simulate(system, state, lambda t, s: tau_eq + STEP, 0.2, 0.005, rtol=rtol, atol=atol)
        runs[rtol] = (trajectory, {"nfev": trajectory.nfev})
    midpoints = {rtol: material_midpoint(system, trajectory) for rtol, (trajectory, _) in runs.items()}
    assert np.linalg.norm(midpoints[1e-4][-1] - midpoints[1e-4][0]) > 5e-4  # the beam moves (~1 mm)
    assert np.max(np.linalg.norm(midpoints[1e-4] - midpoints[1e-6], axis=1)) < 3e-7
    loose, loose_counts = runs[1e-4]
    balance = loose.energy - loose.energy[0] - (loose.work - loose.dissipated)
    assert np.max(np.abs(balance)) < 1e-5 * np.max(np.abs(loose.work))
    assert loose_counts["nfev"] < 500, loose_counts
