"""The fast paths of issue 7 against the straightforward formulas they replace (no timing here: benchmarks/)."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg

import coopdyn
from coopdyn import _compiled, coupling
from coopdyn.arm import ArmTerms, operational_terms
from coopdyn.config import load
from coopdyn.simulate import _ObjectCoordinates
from coopdyn.system import _rigid_transform

CASES = Path(__file__).resolve().parent.parent / "models" / "cases"


@pytest.fixture(scope="module")
def systems():
    return {name: load(CASES / f"{name}.toml") for name in ("rigid", "flexible", "articulated", "spatial_ur5_beam")}


def moving_state(system, rng):
    initial = system.initial_state()
    pose = initial.pose.copy()
    pose[:2, 3] += 0.01 * rng.standard_normal(2)
    return system.state_from_object(
        pose,
        0.3 * rng.standard_normal(system.dim),
        1e-6 * rng.standard_normal(system.n_modes),
        1e-3 * rng.standard_normal(system.n_modes),
        q_guess=initial.q,
    )


def straightforward_operational(terms, L, actuated):
    """Eq. (11) as first written: SVD condition number, J⁻ᵀ by a solve against the identity."""
    J_L = L.T @ terms.J
    sv = np.linalg.svd(J_L, compute_uv=False)
    J_inv_T = np.linalg.solve(J_L.T, np.eye(J_L.shape[1]))
    A_x = J_inv_T @ terms.A @ J_inv_T.T
    A_x = 0.5 * (A_x + A_x.T)
    return sv[0] / sv[-1], A_x, J_inv_T @ terms.c - A_x @ (L.T @ terms.drift), J_inv_T, J_inv_T[:, actuated]


@pytest.mark.parametrize("case", ["rigid", "spatial_ur5_beam"])
def test_operational_terms_equal_the_straightforward_formula(systems, case):
    system = systems[case]
    rng = np.random.default_rng(1)
    state = moving_state(system, rng)
    for arm, q, dq, L in zip(
        system.arms, system.split_joints(state.q), system.split_joints(state.dq), system.selections, strict=True
    ):
        terms = arm.terms(q, dq)
        fast = operational_terms(terms, L, arm.actuated, arm.name)
        _, A_x, c_x, J_inv_T, J_a_inv_T = straightforward_operational(terms, L, arm.actuated)
        for got, expected in ((fast.A_x, A_x), (fast.c_x, c_x), (fast.J_inv_T, J_inv_T), (fast.J_a_inv_T, J_a_inv_T)):
            np.testing.assert_array_equal(got, expected)  # bit for bit: the same LAPACK calls
            assert not got.flags.writeable


def _terms_with_jacobian(J: np.ndarray) -> ArmTerms:
    m = J.shape[1]
    return ArmTerms(A=np.eye(m), c=np.zeros(m), J=J, drift=np.zeros(6), pose=np.eye(4))


@pytest.mark.parametrize("condition", [1e3, 5e8, 2e9, 1e14])
def test_conditioning_check_decides_exactly_as_the_svd(condition):
    """The Frobenius bound only skips the SVD when κ₂ is certainly below the limit; near it the SVD decides."""
    rng = np.random.default_rng(2)
    U, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    V, _ = np.linalg.qr(rng.standard_normal((6, 6)))
    J = U @ np.diag(np.geomspace(1.0, 1.0 / condition, 6)) @ V.T
    kappa = np.linalg.cond(J)
    terms = _terms_with_jacobian(J)
    if kappa <= 1e9:
        operational_terms(terms, "weld", range(6), arm_name="probe")
    else:
        with pytest.raises(coopdyn.KinematicsError, match=r"'probe'.*condition number"):
            operational_terms(terms, "weld", range(6), arm_name="probe")


def test_exactly_singular_jacobian_is_refused_with_its_condition_number():
    J = np.eye(6)
    J[5] = 0.0
    with pytest.raises(coopdyn.KinematicsError, match=r"'probe'.*condition number inf"):
        operational_terms(_terms_with_jacobian(J), "weld", range(6), arm_name="probe")


def test_grasp_jacobian_inverse_matches_inv_and_names_the_singular_arm(systems):
    system = systems["spatial_ur5_beam"]
    state = moving_state(system, np.random.default_rng(3))
    jacobian = system.equation(state).grasp_jacobian
    np.testing.assert_allclose(
        system._grasp_jacobian_inverse(jacobian) @ jacobian, np.eye(system.nq), rtol=0, atol=1e-12
    )
    singular = jacobian.copy()
    second = system._joint_slices[1]
    singular[second.start + 5, second] = singular[second.start + 4, second] * (1 + 1e-13)  # arm 2 loses a rank
    arm = system.arms[1]
    with pytest.raises(coopdyn.KinematicsError, match=rf"{arm.name!r}.*condition number.*{arm.urdf_path.name}"):
        system._grasp_jacobian_inverse(singular)


def test_grasp_maps_equal_screw_transform_times_basis(systems):
    rng = np.random.default_rng(4)
    for system in systems.values():
        state = moving_state(system, rng)
        rotation, omega = state.pose[:3, :3], (system.basis @ state.twist)[3:]
        kin = system._grasp_kinematics(rotation, omega, state.qe, state.dqe)
        dim = system.dim
        for i, (grasp, modes) in enumerate(zip(system.grasps, system.grasp_modes, strict=True)):
            lever = rotation @ (grasp[:3, 3] + modes[:3] @ state.qe)
            np.testing.assert_allclose(kin.levers[i], lever, rtol=0, atol=1e-15)
            np.testing.assert_allclose(
                kin.grasp_maps[i, :, :dim], coupling.screw_transform(lever) @ system.basis, rtol=0, atol=1e-15
            )
            np.testing.assert_allclose(kin.grasp_maps[i, :3, dim:], rotation @ modes[:3], rtol=0, atol=1e-15)
            np.testing.assert_allclose(kin.grasp_maps[i, 3:, dim:], rotation @ modes[3:], rtol=0, atol=1e-15)


@pytest.mark.parametrize("case", ["rigid", "flexible", "articulated", "spatial_ur5_beam"])
def test_joint_space_assembly_equals_the_papers_operational_form(systems, case):
    """Eq. (24) as the paper writes it — Σ W_iL A_xi W_iLᵀ, Σ W_iL (A_xi L_iᵀ h_i + c_xi), [W_iL J̄ᵀ_ai] from each
    arm's operational terms (eq. (11)) — equals the stacked joint-space assembly Kᵀ A K, Kᵀ (A d + c), (S K)ᵀ."""
    system = systems[case]
    state = moving_state(system, np.random.default_rng(10))
    equation = system.equation(state)
    rotation, omega = state.pose[:3, :3], (system.basis @ state.twist)[3:]
    kin = system._grasp_kinematics(rotation, omega, state.qe, state.dqe)
    object_mass, object_bias = system.object.newton_euler(rotation, omega, state.qe, state.dqe, system.gravity)
    T = scipy.linalg.block_diag(system.basis, np.eye(system.n_modes))
    mass, bias, ws = T.T @ object_mass @ T, T.T @ object_bias, []
    for i, (arm, q, dq, L) in enumerate(
        zip(system.arms, system.split_joints(state.q), system.split_joints(state.dq), system.selections, strict=True)
    ):
        op = operational_terms(arm.terms(q, dq), L, arm.actuated, arm.name)
        sl, tau_sl = system._joint_slices[i], system._tau_slices[i]
        # relative to each matrix's scale, as below (entries near zero carry the cancellation of the large ones)
        A_x, J_a_inv_T = equation.operational_inertia()[sl, sl], equation.actuated_map[sl, tau_sl]
        assert np.max(np.abs(A_x - op.A_x)) <= 1e-12 * np.max(np.abs(op.A_x))
        assert np.max(np.abs(J_a_inv_T - op.J_a_inv_T)) <= 1e-12 * np.max(np.abs(op.J_a_inv_T))
        wrench_map = kin.grasp_maps[i].T @ L  # W_i L_i, eq. (16)
        mass += wrench_map @ op.A_x @ wrench_map.T
        bias += wrench_map @ (op.A_x @ (L.T @ kin.drifts[i]) + op.c_x)
        ws.append(wrench_map @ op.J_a_inv_T)
    for got, expected in ((equation.mass, mass), (equation.bias, bias), (equation.Ws, np.hstack(ws))):
        assert np.max(np.abs(got - expected)) <= 1e-12 * np.max(np.abs(expected))


def test_spd_solve_agrees_with_scipy_cholesky():
    """The compiled scaled Cholesky against scipy's on the same Jacobi-scaled system (cond ~1e9 unscaled), for one
    and several right-hand sides, and its refusal of an indefinite matrix (LAPACK potrf's info > 0)."""
    rng = np.random.default_rng(5)
    X = rng.standard_normal((25, 25))
    matrix = X @ X.T + 25 * np.diag(10.0 ** rng.uniform(-3, 6, 25))
    rhs = rng.standard_normal((25, 4))
    scale = 1.0 / np.sqrt(np.abs(np.diag(matrix)))
    factor = scipy.linalg.cho_factor(matrix * scale[:, None] * scale[None, :], check_finite=False)
    expected = scale[:, None] * scipy.linalg.cho_solve(factor, scale[:, None] * rhs, check_finite=False)
    # Both backward stable on the scaled system (condition 5.4): its solutions D⁻¹ x measured 6e-16 apart.
    for got, want in (
        (coupling._spd_solve(matrix, rhs), expected),
        (coupling._spd_solve(matrix, rhs[:, 0]), expected[:, 0]),
    ):
        assert got.shape == want.shape
        unscale = 1.0 / (scale if want.ndim == 1 else scale[:, None])
        assert np.max(np.abs((got - want) * unscale)) < 1e-14 * np.max(np.abs(want * unscale))
    with pytest.raises(coopdyn.DynamicsError, match="not positive definite"):
        coupling._spd_solve(-matrix, rhs)
    indefinite = matrix.copy()
    indefinite[7, 7] = -indefinite[7, 7]
    with pytest.raises(coopdyn.DynamicsError, match="not positive definite"):
        coupling._spd_solve(indefinite, rhs)


def test_rigid_transform_check_agrees_with_numpy():
    rng = np.random.default_rng(6)

    def numpy_accepts(pose):
        R = pose[:3, :3]
        return not (
            np.abs(R.T @ R - np.eye(3)).max() > 1e-9 or np.linalg.det(R) < 0 or np.abs(pose[3] - [0, 0, 0, 1]).max() > 0
        )

    for k in range(300):
        pose = np.eye(4)
        pose[:3, :3] = scipy.linalg.expm(np.cross(np.eye(3), rng.standard_normal(3)))
        pose[:3, 3] = rng.standard_normal(3)
        kind = k % 5
        if kind == 1:
            pose[:3, :3] += 10.0 ** rng.uniform(-11, -7) * rng.standard_normal((3, 3))
        elif kind == 2:
            pose[:3, 0] *= -1.0  # a reflection
        elif kind == 3:
            pose[3, rng.integers(4)] += 1e-300 if rng.random() < 0.5 else 0.5
        elif kind == 4:
            pose[:3, :3] *= 1.0 + 10.0 ** rng.uniform(-11, -8)
        try:
            _rigid_transform("pose", pose, error=coopdyn.StateError)
            accepted = True
        except coopdyn.StateError:
            accepted = False
        assert accepted == numpy_accepts(pose), (k, pose)
    with pytest.raises(coopdyn.StateError, match="finite"):
        _rigid_transform("pose", np.full((4, 4), np.nan), error=coopdyn.StateError)


@pytest.mark.parametrize("case", ["flexible", "spatial_ur5_beam"])
def test_closed_equation_equals_state_from_object_then_equation(systems, case):
    system = systems[case]
    state = moving_state(system, np.random.default_rng(7))
    closed, equation, residual = system._closed_equation(state.pose, state.twist, state.qe, state.dqe, state.q)
    # the IK's last error is the closure check's (computed in the root's axes there: equal to rounding of the pose)
    assert abs(residual - system.closure_residual(closed)) <= 1e-15
    again = system.state_from_object(state.pose, state.twist, state.qe, state.dqe, q_guess=state.q)
    np.testing.assert_array_equal(closed.q, again.q)
    np.testing.assert_array_equal(closed.dq, again.dq)
    reference = system.equation(again)
    for name in ("mass", "bias", "Ws", "grasp_jacobian", "joint_map"):
        np.testing.assert_array_equal(getattr(equation, name), getattr(reference, name))


def test_warm_started_inverse_kinematics_reaches_the_same_state(systems):
    """A seed one step ahead (q + q̇ Δt, as the simulation predicts) and the exact solution give the same state."""
    system = systems["flexible"]
    state = moving_state(system, np.random.default_rng(8))
    cold = system.state_from_object(state.pose, state.twist, state.qe, state.dqe)  # the file's seeds
    warm = system.state_from_object(state.pose, state.twist, state.qe, state.dqe, q_guess=state.q + 1e-4 * state.dq)
    np.testing.assert_allclose(warm.q, cold.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(warm.dq, cold.dq, rtol=1e-12, atol=1e-13)
    # the Jacobian the IK returns is the one the arm's terms give at the solution
    arm, selection = system.arms[0], system.selections[0]
    q, jacobian, _ = arm._inverse_kinematics(system.grasp_target(0, state.pose, state.qe), state.q[:3], selection)
    np.testing.assert_array_equal(jacobian, arm.terms(q, np.zeros(3)).J)


def test_inverse_solution_joint_accelerations_from_the_equation(systems):
    """ddq = K ν̇ + d equals the straightforward per-arm solve of eq. (15), J_Li q̈_i = L_iᵀ (G_i ν̇ + h_i − J̇_i q̇_i)."""
    system = systems["articulated"]
    state = moving_state(system, np.random.default_rng(9))
    solution = system.inverse_solution(state, np.array([0.1, -0.2, 0.3]))
    rotation, omega = state.pose[:3, :3], (system.basis @ state.twist)[3:]
    kin = system._grasp_kinematics(rotation, omega, state.qe, state.dqe)
    dnu = np.concatenate((solution.dtwist, solution.ddqe))
    parts = []
    for i, (arm, q, dq) in enumerate(
        zip(system.arms, system.split_joints(state.q), system.split_joints(state.dq), strict=True)
    ):
        terms, L = arm.terms(q, dq), system.selections[i]
        acceleration = L.T @ (kin.grasp_maps[i] @ dnu + kin.drifts[i] - terms.drift)
        parts.append(np.linalg.solve(L.T @ terms.J, acceleration))
    np.testing.assert_allclose(solution.ddq, np.concatenate(parts), rtol=1e-12, atol=1e-12)


def test_simulation_reuses_the_equation_of_the_last_right_hand_side(systems):
    system = systems["flexible"]
    coordinates = _ObjectCoordinates(system)
    state = system.initial_state()
    coordinates.q_guess = state.q
    y = coordinates.pack(state)
    _, equation = coordinates.closed(0.0, y)
    assert coordinates.closed_at(0.0, y.copy())[1] is equation
    moved = y.copy()
    moved[0] += 1e-6
    fresh = coordinates.closed_at(0.0, moved)[1]
    assert fresh is not equation
    pose_coordinates, twist, qe, dqe = coordinates.split(moved)
    closed = system.state_from_object(coordinates.pose(pose_coordinates), twist, qe, dqe, q_guess=state.q)
    expected = system.equation(closed, check=False)
    np.testing.assert_allclose(fresh.mass, expected.mass, rtol=1e-12)
    with pytest.raises(coopdyn.SimulationError, match="non-finite"):
        coordinates.closed(0.0, np.full_like(y, np.nan))


# ---------------------------------------------------------------------------------- the compiled hot path (numba)


def test_compiled_exp3_and_small_rotation_log_match_pinocchio():
    rng = np.random.default_rng(3)
    for scale in (0.0, 1e-12, 1e-6, 1e-4, 1e-2, 1.0, 3.0):
        phi = scale * rng.standard_normal(3)
        np.testing.assert_allclose(_compiled.exp3(phi), pin.exp3(phi), rtol=0, atol=1e-15)  # measured <= 2.3e-16
    for angle in (0.0, 1e-9, 1e-6, 9e-4):  # below 1e-3 rad the cheap log3 is exact to rounding
        phi = angle * rng.standard_normal(3) / np.sqrt(3)
        np.testing.assert_allclose(_compiled.small_rotation_log(pin.exp3(phi)), pin.log3(pin.exp3(phi)), atol=1e-18)
    assert np.isinf(_compiled.small_rotation_log(pin.exp3(np.array([0.0, 0.0, 2e-3])))).all()  # defers to log3
    assert np.isinf(_compiled.small_rotation_log(pin.exp3(np.array([0.0, 0.0, 3.1])))).all()


@pytest.mark.parametrize("case", ["flexible", "spatial_ur5_beam"])
def test_compiled_closure_estimate_equals_the_exact_residual(systems, case):
    """equation_arrays' per-arm pose error against closure_residual (Pinocchio's log3) for a state whose object is
    moved off the arms by a small rigid motion, and the refusal that follows."""
    system = systems[case]
    state = moving_state(system, np.random.default_rng(8))
    assert system.closure_residual(state) < 1e-10
    for offset in (1e-9, 1e-5):
        shift = system.basis @ np.full(system.dim, offset)
        moved = replace(state, pose=state.pose @ pin.exp6(shift).homogeneous)
        _, checks, _ = coupling.equation_arrays(*system._compiled_arguments(moved, True))
        exact = system.closure_residual(moved)
        assert abs(checks[0].max() - exact) <= 1e-12 * max(exact, 1e-9)
    with pytest.raises(coopdyn.StateError, match="not closed"):
        system.direct_dynamics(moved, np.zeros(system.n_actuated))


@pytest.mark.parametrize("case", ["rigid", "flexible", "articulated", "spatial_ur5_beam"])
def test_direct_fast_path_equals_equation_then_solve(systems, case):
    system = systems[case]
    state = moving_state(system, np.random.default_rng(9))
    tau = np.random.default_rng(10).standard_normal(system.n_actuated)
    dtwist, ddqe = system.direct_dynamics(state, tau)
    dnu = coupling.solve_direct(system.equation(state), tau)
    # The same solve; only W_s τ − bias is summed in another order (numpy's BLAS): measured 5e-14 apart.
    assert np.max(np.abs(np.r_[dtwist, ddqe] - dnu)) <= 1e-12 * np.max(np.abs(dnu))


def test_state_checks_accept_any_layout_and_name_the_culprit(systems):
    """The one-pass compiled check and the precise one agree: a strided, read-only or Fortran-ordered array in a
    valid state, or strided torques, give the same accelerations; NaN and a non-rigid pose are refused by name."""
    system = systems["flexible"]
    state = moving_state(system, np.random.default_rng(11))
    tau = np.linspace(-1.0, 1.0, system.n_actuated)
    expected = np.concatenate(system.direct_dynamics(state, tau))
    strided = np.zeros((system.n_modes, 2))
    strided[:, 0] = state.qe
    frozen = state.dq.copy()
    frozen.setflags(write=False)
    wide_tau = np.zeros((system.n_actuated, 2))
    wide_tau[:, 1] = tau
    variants = (
        (replace(state, qe=strided[:, 0]), tau),
        (replace(state, dq=frozen), tau),
        (replace(state, pose=np.asfortranarray(state.pose)), tau),
        (state, wide_tau[:, 1]),
    )
    for variant, torques in variants:
        np.testing.assert_array_equal(np.concatenate(system.direct_dynamics(variant, torques)), expected)
    bad = state.qe.copy()
    bad[3] = np.nan
    with pytest.raises(coopdyn.StateError, match="qe"):
        system.direct_dynamics(replace(state, qe=bad), tau)
    sheared = state.pose.copy()
    sheared[0, 1] += 1e-6
    with pytest.raises(coopdyn.StateError, match="rigid transform"):
        system.direct_dynamics(replace(state, pose=sheared), tau)
    with pytest.raises(coopdyn.StateError, match="tau"):
        system.direct_dynamics(state, np.full(system.n_actuated, np.inf))


def test_system_equation_from_the_stacked_terms_equals_the_compiled_pass(systems):
    """coupling.system_equation, the documented pure function, rebuilds eq. (24) from SystemEquation's own inputs."""
    system = systems["spatial_ur5_beam"]
    equation = system.equation(moving_state(system, np.random.default_rng(12)))
    K, d = equation.joint_map, equation.joint_offset
    object_bias = equation.bias - K.T @ (equation.arm_inertia @ d + equation.arm_bias)  # c_obj, eq. (24)
    rebuilt = coupling.system_equation(
        equation.object_mass,
        object_bias,
        equation.grasp_map,
        equation.grasp_drift,
        equation.arm_inertia,
        equation.arm_bias,
        equation.grasp_jacobian,
        equation.grasp_jacobian_inverse,
        equation.joint_drift,
        equation.actuated,
        equation.dim,
    )
    for name in ("mass", "Ws", "joint_map", "joint_offset"):
        np.testing.assert_array_equal(getattr(rebuilt, name), getattr(equation, name))
    np.testing.assert_allclose(rebuilt.bias, equation.bias, rtol=0, atol=1e-12 * np.abs(equation.bias).max())
