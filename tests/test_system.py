"""The cooperative models (eqs. (14)–(31)) against the independent closed-chain solution and against themselves.

Tolerances are those of the coupling issue: rigid and articulated objects 1e-9 relative to the reference, beams with
every FE mode retained 1e-6 (the reference solves the beam in its nodal coordinates); direct(inverse(x)) == x.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import coopdyn
from coopdyn import control, coupling, validation
from coopdyn.config import load

ROOT = Path(__file__).resolve().parent.parent
CASES = ROOT / "models" / "cases"


@pytest.fixture(scope="module")
def systems():
    return {name: load(CASES / f"{name}.toml") for name in ("rigid", "flexible", "articulated")}


def random_state(system, rng, scale=1.0):
    """A closed state near the initial pose, with random twist and elastic state."""
    initial = system.initial_state()
    pose = initial.pose.copy()
    angle = 0.1 * scale * rng.standard_normal()
    c, s = np.cos(angle), np.sin(angle)
    pose[:3, :3] = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]) @ pose[:3, :3]
    pose[:2, 3] += 0.03 * scale * rng.standard_normal(2)
    twist = 0.5 * scale * rng.standard_normal(system.dim)
    modal_scale = 1.0 / np.maximum(2 * np.pi * np.asarray(system.object.frequencies_hz), 1.0)
    qe = 1e-3 * scale * rng.standard_normal(system.n_modes) * modal_scale / modal_scale.max(initial=1e-300)
    dqe = 0.05 * scale * rng.standard_normal(system.n_modes)
    return system.state_from_object(pose, twist, qe, dqe, q_guess=initial.q)


def relative(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / max(np.max(np.abs(b)), 1e-300)


@pytest.mark.parametrize("case", ["rigid", "articulated"])
def test_direct_model_matches_closed_chain_reference(systems, case):
    system = systems[case]
    rng = np.random.default_rng(1)
    worst = 0.0
    for _ in range(5):
        state = random_state(system, rng)
        tau = 20.0 * rng.standard_normal(system.n_actuated)
        model = system.direct_solution(state, tau)
        reference = validation.reference_solution(system, state, tau)
        worst = max(
            worst,
            relative(model.dtwist, reference.dtwist),
            relative(np.concatenate(model.wrenches), np.concatenate(reference.wrenches)),
            relative(model.ddq, reference.ddq),
        )
        if system.n_modes:
            worst = max(worst, relative(model.ddqe, reference.ddqe))
    assert worst < 1e-9, worst


def test_flexible_model_with_every_mode_matches_nodal_reference(case_variant):
    # 10 planar elements: 30 elastic modes up to ~60 kHz; the nodal reference has no modal reduction at all.
    system = case_variant("flexible", {"n_elements = 20": "n_elements = 10", "n_modes = 22": "n_modes = 30"})
    rng = np.random.default_rng(2)
    for _ in range(3):
        state = random_state(system, rng)
        tau = 20.0 * rng.standard_normal(system.n_actuated)
        model = system.direct_solution(state, tau)
        reference = validation.reference_solution(system, state, tau, nodal=True)
        assert relative(model.dtwist, reference.dtwist) < 1e-6
        assert relative(model.ddqe, reference.ddqe) < 1e-6
        assert relative(np.concatenate(model.wrenches), np.concatenate(reference.wrenches)) < 1e-6


def test_flexible_case_matches_reference_in_its_own_modes(systems):
    """With the case's 22 modes, the reference solved in the same modal coordinates agrees to 1e-9."""
    system = systems["flexible"]
    rng = np.random.default_rng(3)
    state = random_state(system, rng)
    tau = 20.0 * rng.standard_normal(system.n_actuated)
    model = system.direct_solution(state, tau)
    result = validation.reference_solution(system, state, tau)
    assert relative(model.dtwist, result.dtwist) < 1e-9
    assert relative(model.ddqe, result.ddqe) < 1e-9


def test_classification_and_shapes(systems):
    expected = {
        "rigid": ("rigid", (3, 6), 3),
        "flexible": ("flexible", (25, 3), 3),
        "articulated": ("articulated", (6, 6), 6),
    }
    for name, (kind, shape, rank) in expected.items():
        system = systems[name]
        report = system.classification()
        assert system.classify() == kind
        assert system.Ws(system.initial_state()).shape == shape
        assert report.rank == rank
        assert report.redundancy == shape[1] - rank


@pytest.mark.parametrize("case", ["rigid", "articulated"])
def test_direct_of_inverse_is_identity(systems, case):
    system = systems[case]
    rng = np.random.default_rng(4)
    for _ in range(5):
        state = random_state(system, rng)
        dtwist = rng.standard_normal(system.dim)
        ddqe = rng.standard_normal(system.n_modes) if system.n_modes else None
        tau = system.inverse_dynamics(state, dtwist, ddqe)
        back, back_e = system.direct_dynamics(state, tau)
        assert np.max(np.abs(back - dtwist)) < 1e-10
        if ddqe is not None:
            assert np.max(np.abs(back_e - ddqe)) < 1e-10


def test_flexible_inverse_imposes_object_acceleration(systems):
    system = systems["flexible"]
    rng = np.random.default_rng(5)
    sagging, _ = control.static_equilibrium(system, system.initial.pose)
    moving = system.state_from_object(
        sagging.pose, [0.1, -0.2, 0.3], sagging.qe, 1e-3 * rng.standard_normal(22), sagging.q
    )
    for state in (system.initial_state(), sagging, moving):
        dtwist = rng.standard_normal(3)
        solution = system.inverse_solution(state, dtwist)
        back, back_e = system.direct_dynamics(state, solution.tau)
        # A round trip through eq. (24) loses cond(M) ε ≈ 1.5e9 × 2.2e-16 ≈ 3e-7 at worst; measured over 200 random
        # ν̇ at each of these states: ≤ 3e-10 (V̇_p) and ≤ 4.5e-10 relative (q̈_e), with numpy or compiled assembly.
        assert np.max(np.abs(back - dtwist)) < 1e-9
        assert relative(back_e, solution.ddqe) < 1e-9
        # eq. (24) holds for the (τ, V̇_p, q̈_e) the inverse model returns (backward error).
        equation = system.equation(state)
        residual = equation.Ws @ solution.tau - equation.mass @ np.concatenate((dtwist, solution.ddqe)) - equation.bias
        assert np.max(np.abs(residual)) < 1e-12 * np.max(np.abs(equation.bias))
    with pytest.raises(coopdyn.DynamicsError, match="elastic accelerations cannot be imposed"):
        system.inverse_dynamics(state, dtwist, ddqe=np.zeros(system.n_modes))


def test_two_step_solution_equals_one_shot(systems):
    system = systems["flexible"]
    rng = np.random.default_rng(6)
    state = random_state(system, rng)
    tau = 10.0 * rng.standard_normal(system.n_actuated)
    dtwist, ddqe = system.direct_dynamics(state, tau)
    reduced = system.reduced_rigid_model(state)
    two_step = np.linalg.solve(reduced.A, reduced.J_sys_inv_T @ tau - reduced.c)  # eq. (28)
    assert relative(two_step, dtwist) < 1e-9
    assert relative(reduced.elastic_accelerations(tau, two_step), ddqe) < 1e-9  # eq. (27)
    assert np.all(np.linalg.eigvalsh(reduced.A) > 0)


def test_internal_wrench_changes_no_motion_and_adds_requested_force(systems):
    system = systems["rigid"]
    rng = np.random.default_rng(7)
    state = random_state(system, rng)
    dtwist = rng.standard_normal(3)
    internal = np.array([0.0, 100.0, 0.0])
    plain = system.inverse_solution(state, dtwist)
    loaded = system.inverse_solution(state, dtwist, internal=internal)
    back, _ = system.direct_dynamics(state, loaded.tau)
    assert np.max(np.abs(back - dtwist)) < 1e-10
    assert np.max(np.abs(loaded.wrenches[0] - plain.wrenches[0] - internal)) < 1e-9
    # The internal wrench is balanced: the net wrench on the object is unchanged.
    equation = system.equation(state)
    # Σ W_i L_i ΔF_i = G_Lᵀ ΔF (eq. (16)), the grasp maps' row blocks being (W_i L_i)ᵀ.
    net = equation.grasp_map.T @ (np.concatenate(loaded.wrenches) - np.concatenate(plain.wrenches))
    assert np.max(np.abs(net)) < 1e-9
    basis = system.internal_wrench_basis(state)
    assert basis.shape == (6, 3)
    assert np.max(np.abs(equation.Ws @ basis)) < 1e-9 * np.max(np.abs(equation.Ws))


def test_joint_accelerations_match_reference(systems):
    system = systems["flexible"]
    rng = np.random.default_rng(8)
    state = random_state(system, rng, scale=0.3)
    tau = 5.0 * rng.standard_normal(system.n_actuated)
    solution = system.direct_solution(state, tau)
    ddq = system.joint_accelerations(state, solution.dtwist, solution.ddqe)
    assert relative(ddq, solution.ddq) < 1e-12
    # Each arm's joint-space equation holds with the grasp wrench of eq. (13): A q̈ + c = τ − J_Lᵀ F.
    for i, (arm, q, dq, ddq_i, tau_i) in enumerate(
        zip(
            system.arms,
            system.split_joints(state.q),
            system.split_joints(state.dq),
            system.split_joints(solution.ddq),
            system.split_joints(system.full_torques(tau)),
            strict=True,
        )
    ):
        terms = arm.terms(q, dq)
        lhs = terms.A @ ddq_i + terms.c
        rhs = tau_i - (system.selections[i].T @ terms.J).T @ solution.wrenches[i]
        assert np.max(np.abs(lhs - rhs)) < 1e-8 * max(1.0, np.max(np.abs(lhs)))


def test_drift_matches_finite_difference(systems):
    """h of eq. (15): the grasp point's acceleration is G ν̇ + h along any motion (central differences)."""
    system = systems["flexible"]
    rng = np.random.default_rng(9)
    qe, dqe = 1e-4 * rng.standard_normal(system.n_modes), 1e-2 * rng.standard_normal(system.n_modes)
    nu0 = np.concatenate(([0.2, -0.1, 1.3], dqe))
    dnu = rng.standard_normal(3 + system.n_modes)
    points, modes = system.grasps[1][None, :3, 3], system.grasp_modes[1][None]  # one grasp, stacked

    def kinematics(t):
        # The object moves with constant generalized acceleration dnu from (angle 0, qe, nu0).
        nu = nu0 + t * dnu
        angle = nu0[2] * t + 0.5 * dnu[2] * t**2
        c, s = np.cos(angle), np.sin(angle)
        rotation = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
        qe_t = qe + t * dqe + 0.5 * t**2 * dnu[3:]
        return coupling.grasp_kinematics(
            rotation, np.array([0, 0, nu[2]]), points, modes, qe_t, nu[3:], system.basis
        ), nu

    def grasp_twist(t):
        kin, nu = kinematics(t)
        return kin.grasp_maps[0] @ nu

    h = 1e-5
    numeric = (grasp_twist(h) - grasp_twist(-h)) / (2 * h)
    kin, _ = kinematics(0.0)
    analytic = kin.grasp_maps[0] @ dnu + kin.drifts[0]
    assert np.max(np.abs(numeric - analytic)) < 1e-7 * max(1.0, np.max(np.abs(analytic)))
    assert np.max(np.abs(kin.drifts[0])) > 0.1  # the check is not vacuous


def test_unclosed_state_is_refused(systems):
    system = systems["rigid"]
    state = system.initial_state()
    broken = coopdyn.State(state.q + 1e-3, state.dq, state.pose, state.twist, state.qe, state.dqe)
    with pytest.raises(coopdyn.StateError, match="closure residual"):
        system.direct_dynamics(broken, np.zeros(system.n_actuated))


def test_bad_runtime_inputs_name_the_argument(systems):
    system = systems["rigid"]
    state = system.initial_state()
    with pytest.raises(coopdyn.StateError, match="tau"):
        system.direct_dynamics(state, np.full(6, np.nan))
    with pytest.raises(coopdyn.StateError, match="dtwist"):
        system.inverse_dynamics(state, np.zeros(4))
    with pytest.raises(coopdyn.StateError, match="pose"):
        system.state_from_object(np.full((4, 4), np.nan))
    far = state.pose.copy()
    far[:2, 3] = [5.0, 5.0]
    with pytest.raises(coopdyn.KinematicsError, match="residual"):
        system.state_from_object(far)


def test_inconsistent_velocities_are_refused(systems):
    system = systems["articulated"]
    state = system.initial_state()
    moving = system.state_from_object(state.pose, [0.1, 0.0, 0.2], q_guess=state.q)
    wrong = coopdyn.State(moving.q, moving.dq * 1.01, moving.pose, moving.twist, moving.qe, moving.dqe)
    with pytest.raises(coopdyn.StateError, match=r"eq\. \(14\) residual"):
        system.direct_dynamics(wrong, np.zeros(system.n_actuated))
    system.direct_dynamics(moving, np.zeros(system.n_actuated))  # the consistent one is accepted


def test_implausibly_large_inputs_are_refused(systems):
    system = systems["rigid"]
    with pytest.raises(coopdyn.StateError, match="implausibly large"):
        system.direct_dynamics(system.initial_state(), np.full(6, 1e300))


def test_spatial_ur5_beam_matches_reference_and_round_trips():
    """Two UR5 (example-robot-data) welded to a 3-D beam: the model equals the reference in the same 20 modes."""
    system = load(CASES / "spatial_ur5_beam.toml")
    assert system.classify() == "flexible"
    assert system.Ws(system.initial_state()).shape == (26, 12)
    rng = np.random.default_rng(11)
    initial = system.initial_state()
    omegas = 2 * np.pi * np.asarray(system.object.frequencies_hz)
    state = system.state_from_object(
        initial.pose, 0.2 * rng.standard_normal(6), 1e-5 * omegas[0] / omegas, 1e-3 * rng.standard_normal(20), initial.q
    )
    tau = 10.0 * rng.standard_normal(system.n_actuated)
    model = system.direct_solution(state, tau)
    result = validation.reference_solution(system, state, tau)
    assert relative(model.dtwist, result.dtwist) < 1e-9
    assert relative(model.ddqe, result.ddqe) < 1e-9
    # 12 actuators for 6 rigid DOF: the object acceleration can be imposed (flexible class, two-step inverse).
    # At rest and at the static sag the round trip holds to 1.2e-10; at the random moving state above the elastic
    # forces K q_e are ~1e4 times the accelerations and eq. (24)'s conditioning (~1e9) limits it to ~4e-7.
    sagging, _ = control.static_equilibrium(system, initial.pose)
    for rest in (initial, sagging):
        dtwist = rng.standard_normal(6)
        back, _ = system.direct_dynamics(rest, system.inverse_dynamics(rest, dtwist))
        assert np.max(np.abs(back - dtwist)) < 1e-9
