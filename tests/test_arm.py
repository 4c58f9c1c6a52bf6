"""Tests of coopdyn.arm: one serial arm (paper §III.A, eqs. (10)–(13)).

Every quantity is checked against an independent computation: a model of the paper's arm built from its DH table
without URDF, the closed-form inertia matrix of a planar 3R arm, finite differences on the Lie group, Pinocchio's
RNEA, and the joint-space equation (12) for eq. (13).
"""

from __future__ import annotations

import pathlib
import re

import numpy as np
import pinocchio as pin
import pytest

from coopdyn.arm import Arm, ArmTerms, operational_terms, selection_matrix
from coopdyn.errors import ConfigError, CoopdynError, KinematicsError, ModelError, StateError
from coopdyn.robots import robot_urdf

PLANAR_URDF = pathlib.Path(__file__).resolve().parents[1] / "models" / "planar_3r" / "planar_3r.urdf"
G_PLANAR = np.array([0.0, -9.81, 0.0])  # the design's vertical x–y plane

# Paper, Table I and the base inertial parameters.
D = (0.0, 0.5, 0.5)
MASS = (10.0, 5.0, 5.0)
ZZ = (5.0, 5.0, 4.0)
TOOL = 0.2

N_STATES = 8  # random states per check


def random_state(arm: Arm, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    return rng.uniform(-np.pi, np.pi, arm.nv), rng.uniform(-1.5, 1.5, arm.nv)


def random_pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = pin.exp3(rng.normal(size=3))
    T[:3, 3] = rng.normal(size=3)
    return T


@pytest.fixture(scope="module")
def planar() -> Arm:
    return Arm(PLANAR_URDF, "tool", gravity=G_PLANAR)


@pytest.fixture(scope="module")
def real_arms() -> dict[str, Arm]:
    baxter = robot_urdf("baxter")
    return {
        "ur5": Arm(robot_urdf("ur5"), "tool0"),
        "panda": Arm(robot_urdf("panda"), "panda_hand_tcp"),
        "baxter_left": Arm(baxter, "left_gripper"),
        "baxter_right": Arm(baxter, "right_gripper"),
    }


REAL = ["ur5", "panda", "baxter_left", "baxter_right"]


# --------------------------------------------------------------------------------------------------------------
# The paper's planar 3R arm
# --------------------------------------------------------------------------------------------------------------


def dh_planar_3r() -> tuple[pin.Model, int]:
    """The arm of Table I, built from its modified DH parameters with Pinocchio directly (no URDF)."""
    model = pin.Model()
    joint = 0
    for j, (d, m, zz) in enumerate(zip(D, MASS, ZZ, strict=True), start=1):
        # frame j = frame j-1 translated by d_j along x_{j-1}, then rotated by q_j about z.
        joint = model.addJoint(joint, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([d, 0.0, 0.0])), f"j{j}")
        # centre of mass on the joint axis; ZZ_j about it.
        model.appendBodyToJoint(joint, pin.Inertia(m, np.zeros(3), np.diag([zz / 2, zz / 2, zz])), pin.SE3.Identity())
    tool = model.addFrame(
        pin.Frame("tool", joint, pin.SE3(np.eye(3), np.array([TOOL, 0.0, 0.0])), pin.FrameType.OP_FRAME)
    )
    model.gravity.linear = G_PLANAR
    return model, tool


def planar_mass_matrix(q: np.ndarray) -> np.ndarray:
    """Closed-form inertia of a planar 3R arm whose link masses sit on their joint axes."""
    (m1, m2, m3), (z1, z2, z3), (l1, l2) = MASS, ZZ, D[1:]
    del m1  # link 1's mass sits on the fixed axis 1
    c2 = np.cos(q[1])
    M11 = z1 + z2 + z3 + m2 * l1**2 + m3 * (l1**2 + l2**2 + 2 * l1 * l2 * c2)
    M12 = z2 + z3 + m3 * (l2**2 + l1 * l2 * c2)
    M22 = z2 + z3 + m3 * l2**2
    return np.array([[M11, M12, z3], [M12, M22, z3], [z3, z3, z3]])


def planar_gravity_torque(q: np.ndarray) -> np.ndarray:
    """Closed-form gravity torques for g = (0, -g0, 0): V = g0 (M2 y2 + M3 y3)."""
    g0 = -G_PLANAR[1]
    (_, m2, m3), (l1, l2) = MASS, D[1:]
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return g0 * np.array([(m2 + m3) * l1 * c1 + m3 * l2 * c12, m3 * l2 * c12, 0.0])


def test_planar_urdf_matches_dh_model(planar: Arm) -> None:
    model, tool = dh_planar_3r()
    data = model.createData()
    rng = np.random.default_rng(1)
    for _ in range(N_STATES):
        q, dq = random_state(planar, rng)
        t = planar.terms(q, dq)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(t.A, M, rtol=0, atol=1e-10)
        np.testing.assert_allclose(t.c, pin.nonLinearEffects(model, data, q, dq), rtol=0, atol=1e-10)
        J = pin.computeFrameJacobian(model, data, q, tool, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(t.J, J, rtol=0, atol=1e-10)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(t.pose, data.oMf[tool].homogeneous, rtol=0, atol=1e-10)


def test_planar_closed_forms(planar: Arm) -> None:
    rng = np.random.default_rng(2)
    for _ in range(N_STATES):
        q, _ = random_state(planar, rng)
        t = planar.terms(q, np.zeros(3))
        np.testing.assert_allclose(t.A, planar_mass_matrix(q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(t.c, planar_gravity_torque(q), rtol=0, atol=1e-10)
        # tool position: DH chain of Table I
        s = np.cumsum(q)
        x = 0.5 * np.cos(s[0]) + 0.5 * np.cos(s[1]) + TOOL * np.cos(s[2])
        y = 0.5 * np.sin(s[0]) + 0.5 * np.sin(s[1]) + TOOL * np.sin(s[2])
        np.testing.assert_allclose(t.pose[:3, 3], [x, y, 0.0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(t.pose[:3, :3], pin.exp3(np.array([0.0, 0.0, s[2]])), rtol=0, atol=1e-12)


def test_planar_urdf_layout(planar: Arm) -> None:
    assert planar.joint_names == ["joint1", "joint2", "joint3"]
    assert planar.nq == planar.nv == 3
    names = {f.name for f in planar.model.frames}
    assert {"base_link", "link1", "link2", "link3", "tool"} <= names


# --------------------------------------------------------------------------------------------------------------
# Real arms: UR5, Panda, Baxter left and right
# --------------------------------------------------------------------------------------------------------------


def fd_jacobian(arm: Arm, q: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """Central differences of the world grasp pose on the Lie group: [Δp; log3(R₊ R₋ᵀ)] / 2h."""
    J = np.empty((6, arm.nv))
    for k in range(arm.nv):
        e = np.zeros(arm.nv)
        e[k] = h
        Tp = arm.forward_kinematics(pin.integrate(arm.model, q, e))
        Tm = arm.forward_kinematics(pin.integrate(arm.model, q, -e))
        J[:3, k] = (Tp[:3, 3] - Tm[:3, 3]) / (2 * h)
        J[3:, k] = pin.log3(Tp[:3, :3] @ Tm[:3, :3].T) / (2 * h)
    return J


def fd_drift(arm: Arm, q: np.ndarray, dq: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """d/dt (J q̇) along q(t) = q ⊕ t q̇ (q̈ = 0), central differences."""
    Jp = arm.terms(pin.integrate(arm.model, q, h * dq), dq).J
    Jm = arm.terms(pin.integrate(arm.model, q, -h * dq), dq).J
    return (Jp - Jm) @ dq / (2 * h)


def test_reduction_of_real_arms(real_arms: dict[str, Arm]) -> None:
    assert real_arms["ur5"].nv == 6
    assert real_arms["panda"].joint_names == [f"panda_joint{k}" for k in range(1, 8)]  # fingers locked
    for side in ("left", "right"):
        arm = real_arms[f"baxter_{side}"]
        assert arm.joint_names == [f"{side}_{j}" for j in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
        assert arm.nq == arm.nv == 7


@pytest.mark.parametrize("key", REAL)
def test_inertia_symmetric_positive_definite(real_arms: dict[str, Arm], key: str) -> None:
    arm = real_arms[key]
    rng = np.random.default_rng(3)
    for _ in range(N_STATES):
        A = arm.terms(*random_state(arm, rng)).A
        assert np.array_equal(A, A.T)
        assert np.linalg.eigvalsh(A).min() > 1e-4


@pytest.mark.parametrize("key", REAL)
def test_jacobian_and_drift_against_finite_differences(real_arms: dict[str, Arm], key: str) -> None:
    arm = real_arms[key]
    rng = np.random.default_rng(4)
    for _ in range(N_STATES):
        q, dq = random_state(arm, rng)
        t = arm.terms(q, dq)
        np.testing.assert_allclose(t.J, fd_jacobian(arm, q), rtol=0, atol=1e-8)
        np.testing.assert_allclose(t.drift, fd_drift(arm, q, dq), rtol=0, atol=1e-6)
        np.testing.assert_allclose(t.pose, arm.forward_kinematics(q), rtol=0, atol=1e-14)


@pytest.mark.parametrize("key", REAL)
def test_bias_is_rnea_at_zero_acceleration(real_arms: dict[str, Arm], key: str) -> None:
    arm = real_arms[key]
    data = arm.model.createData()
    rng = np.random.default_rng(5)
    for _ in range(N_STATES):
        q, dq = random_state(arm, rng)
        np.testing.assert_allclose(
            arm.terms(q, dq).c, pin.rnea(arm.model, data, q, dq, np.zeros(arm.nv)), rtol=0, atol=1e-12
        )


def check_eq13(arm: Arm, selection: np.ndarray, passive: list[str], seed: int) -> None:
    """Eq. (13) rebuilt from eq. (12): F == J̄ᵀ_a τ − A_x V̇ − c_x, q̈ from A q̈ + c = S τ − J_Lᵀ F.

    The three terms of (13) grow like cond(J_L)² near a singularity while F stays O(20), so the absolute error is
    asserted (1e-8) at well-conditioned states (cond(J_L) <= 1e3) and the error relative to the largest term
    (1e-11) at every state.
    """
    arm = Arm(arm.urdf_path, arm.ee_frame, passive=passive, gravity=arm.gravity)
    rng = np.random.default_rng(seed)
    well_conditioned = 0
    for _ in range(2 * N_STATES):
        q, dq = random_state(arm, rng)
        t = arm.terms(q, dq)
        op = arm.operational_terms(t, selection)
        tau = rng.normal(scale=20.0, size=arm.actuated.size)
        F = rng.normal(scale=20.0, size=selection.shape[1])
        Gamma = np.zeros(arm.nv)
        Gamma[arm.actuated] = tau  # passive joints: zero torque
        ddq = np.linalg.solve(t.A, Gamma - op.J_L.T @ F - t.c)  # eq. (12)
        dV = op.J_L @ ddq + op.drift_L  # eq. (10)
        terms = (op.J_a_inv_T @ tau, op.A_x @ dV, op.c_x)
        error = np.abs(terms[0] - terms[1] - terms[2] - F).max()  # eq. (13)
        assert error <= 1e-11 * max(np.abs(x).max() for x in terms)
        if np.linalg.cond(op.J_L) <= 1e3:
            well_conditioned += 1
            assert error <= 1e-8
    assert well_conditioned >= N_STATES // 2


def test_eq13_square_ur5_with_passive_wrist(real_arms: dict[str, Arm]) -> None:
    check_eq13(real_arms["ur5"], selection_matrix("weld"), ["wrist_3_joint"], seed=6)


def test_eq13_wide_panda_weld_with_passive_joint(real_arms: dict[str, Arm]) -> None:
    check_eq13(real_arms["panda"], selection_matrix("weld"), ["panda_joint3"], seed=7)


def test_eq13_wide_baxter_hinge(real_arms: dict[str, Arm]) -> None:
    check_eq13(real_arms["baxter_right"], selection_matrix("hinge", axis=(0.0, 0.6, 0.8)), ["right_w2"], seed=8)


def test_eq13_planar_arm_square(planar: Arm) -> None:
    check_eq13(planar, selection_matrix("planar"), ["joint2"], seed=9)


def test_square_and_dynamically_consistent_forms_agree(real_arms: dict[str, Arm]) -> None:
    ur5, panda = real_arms["ur5"], real_arms["panda"]
    rng = np.random.default_rng(10)
    q, dq = random_state(ur5, rng)
    t = ur5.terms(q, dq)
    op = ur5.operational_terms(t, "weld")
    A_inv = np.linalg.inv(t.A)
    A_x = np.linalg.inv(t.J @ A_inv @ t.J.T)
    np.testing.assert_allclose(op.A_x, A_x, rtol=1e-8, atol=0)
    np.testing.assert_allclose(op.J_inv_T, A_x @ t.J @ A_inv, rtol=0, atol=1e-8 * np.abs(op.J_inv_T).max())
    # wide: J̄ᵀ is a generalised inverse transpose of J_L, and consistent with A
    q, dq = random_state(panda, rng)
    t = panda.terms(q, dq)
    op = panda.operational_terms(t, "weld")
    np.testing.assert_allclose(op.J_inv_T @ op.J_L.T, np.eye(6), rtol=0, atol=1e-9)
    np.testing.assert_allclose(op.J_inv_T @ t.A, op.A_x @ op.J_L, rtol=0, atol=1e-9 * np.abs(op.A_x).max())
    np.testing.assert_allclose(op.A_x, op.A_x.T, rtol=0, atol=0)
    assert op.J_a_inv_T.shape == (6, 7)


# --------------------------------------------------------------------------------------------------------------
# Base pose and gravity
# --------------------------------------------------------------------------------------------------------------


def test_non_identity_base_rotates_jacobian_drift_and_gravity(real_arms: dict[str, Arm]) -> None:
    rng = np.random.default_rng(11)
    ur5 = real_arms["ur5"]
    base = random_pose(rng)
    g = np.array([0.3, -9.7, 1.1])
    arm = Arm(ur5.urdf_path, "tool0", base=base, gravity=g)
    data = arm.model.createData()
    total_mass = pin.computeTotalMass(arm.model)
    for _ in range(N_STATES):
        q, dq = random_state(arm, rng)
        t = arm.terms(q, dq)
        np.testing.assert_allclose(t.pose, base @ ur5.forward_kinematics(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(t.J, fd_jacobian(arm, q), rtol=0, atol=1e-8)
        np.testing.assert_allclose(t.drift, fd_drift(arm, q, dq), rtol=0, atol=1e-6)
        # gravity torques = ∂V/∂q, V = −M gᵀ (R_b c(q) + t_b), c = centre of mass in the root frame
        J_com = pin.jacobianCenterOfMass(arm.model, data, q)
        tau_g = -total_mass * J_com.T @ base[:3, :3].T @ g
        np.testing.assert_allclose(arm.terms(q, np.zeros(6)).c, tau_g, rtol=0, atol=1e-10)
    # and the same against a plain model whose gravity is rotated by hand
    model = pin.buildModelFromUrdf(str(ur5.urdf_path))
    model.gravity.linear = base[:3, :3].T @ g
    q = rng.uniform(-np.pi, np.pi, 6)
    np.testing.assert_allclose(
        arm.terms(q, np.zeros(6)).c, pin.computeGeneralizedGravity(model, model.createData(), q), atol=1e-12
    )


def test_setting_base_rerotates_gravity(planar: Arm) -> None:
    arm = Arm(PLANAR_URDF, "tool", gravity=G_PLANAR)
    q = np.array([0.4, -0.3, 0.2])
    c0 = arm.terms(q, np.zeros(3)).c
    base = np.eye(4)
    base[:3, :3] = pin.exp3(np.array([0.0, 0.0, 0.5]))
    arm.base = base  # root turned by 0.5 about z: same as the arm at q1 + 0.5 in the old root
    np.testing.assert_allclose(
        arm.terms(q, np.zeros(3)).c, planar.terms(q + np.array([0.5, 0, 0]), np.zeros(3)).c, atol=1e-12
    )
    assert not np.allclose(arm.terms(q, np.zeros(3)).c, c0)
    np.testing.assert_array_equal(arm.gravity, G_PLANAR)


def test_terms_are_copies_and_read_only(planar: Arm) -> None:
    t1 = planar.terms(np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 0.5]))
    snapshot = {k: np.array(getattr(t1, k)) for k in ("A", "c", "J", "drift", "pose")}
    planar.terms(np.array([-1.0, 2.0, 0.7]), np.array([0.3, 0.1, -2.0]))  # reuses the same pin.Data
    for k, v in snapshot.items():
        np.testing.assert_array_equal(getattr(t1, k), v)
        assert not getattr(t1, k).flags.writeable
    assert isinstance(t1, ArmTerms)


# --------------------------------------------------------------------------------------------------------------
# Selection matrices
# --------------------------------------------------------------------------------------------------------------


def test_selection_matrices() -> None:
    eye = np.eye(6)
    np.testing.assert_array_equal(selection_matrix("weld"), eye)
    np.testing.assert_array_equal(selection_matrix("planar"), eye[:, [0, 1, 5]])  # eq. (18), L^p
    np.testing.assert_array_equal(selection_matrix("point"), eye[:, :3])
    axis = np.array([1.0, 2.0, -2.0])
    L = selection_matrix("hinge", axis=axis)
    assert L.shape == (6, 5)
    np.testing.assert_allclose(L.T @ L, np.eye(5), atol=1e-15)
    np.testing.assert_array_equal(L[:3, :3], np.eye(3))
    np.testing.assert_allclose(L[3:, 3:].T @ axis, 0.0, atol=1e-15)  # rotation about the axis is free
    L_ty = eye[:, [1]]  # eq. (18), L^ty
    np.testing.assert_array_equal(selection_matrix(L_ty), L_ty)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (("plnar",), "did you mean 'planar'"),
        (("hinge",), "needs axis"),
        (("hinge", (0.0, 0.0, 0.0)), "non-zero"),
        (("weld", (0.0, 0.0, 1.0)), "takes no axis"),
        ((np.ones((6, 2)),), "orthonormal"),
        ((np.eye(5),), r"shape \(6, c\)"),
        ((np.zeros((6, 0)),), r"shape \(6, c\)"),
    ],
)
def test_selection_errors(args: tuple, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        selection_matrix(*args)


# --------------------------------------------------------------------------------------------------------------
# Inverse kinematics
# --------------------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("key", "selection"), [("ur5", "weld"), ("panda", "weld"), ("baxter_left", "point")])
def test_inverse_kinematics_real_arms(real_arms: dict[str, Arm], key: str, selection: str) -> None:
    arm = real_arms[key]
    rng = np.random.default_rng(12)
    L = selection_matrix(selection)
    for _ in range(3):
        q_true = rng.uniform(-2.0, 2.0, arm.nv)
        target = arm.forward_kinematics(q_true)
        # Newton-like convergence: <= 9 iterations measured from 0.15 rad away; 15 allowed
        q = arm.inverse_kinematics(target, q_true + rng.normal(scale=0.15, size=arm.nv), L, max_iter=15)
        assert np.linalg.norm(arm.pose_error(q, target, L)) <= 1e-12
        np.testing.assert_allclose(L.T @ _pose6(arm.forward_kinematics(q)), L.T @ _pose6(target), atol=1e-11)


def _pose6(T: np.ndarray) -> np.ndarray:
    return np.concatenate((T[:3, 3], pin.log3(T[:3, :3])))


def test_inverse_kinematics_planar_elbow_branch(planar: Arm) -> None:
    q_true = np.array([1.2, -0.9, 0.4])  # elbow up for arm 1 of the design's scene
    target = planar.forward_kinematics(q_true)
    q = planar.inverse_kinematics(target, q_true + np.array([0.3, -0.3, 0.2]), "planar")
    np.testing.assert_allclose(q, q_true, atol=1e-11)
    np.testing.assert_allclose(planar.pose_error(q, target, "planar"), 0.0, atol=1e-12)


def test_pose_error_components(planar: Arm) -> None:
    q = np.array([0.3, 0.2, -0.1])
    target = planar.forward_kinematics(q)
    target[:3, 3] += [0.01, -0.02, 0.0]
    target[:3, :3] = pin.exp3(np.array([0.0, 0.0, 0.05])) @ target[:3, :3]
    np.testing.assert_allclose(planar.pose_error(q, target, "planar"), [0.01, -0.02, 0.05], atol=1e-15)


def test_unreachable_target_reports_residual(planar: Arm) -> None:
    target = np.eye(4)
    target[:3, 3] = [2.0, 0.0, 0.0]  # reach is 0.5 + 0.5 + 0.2 = 1.2
    with pytest.raises(KinematicsError, match="planar_3r:tool") as info:
        planar.inverse_kinematics(target, np.array([0.1, 0.2, -0.1]), "planar")
    residual = float(re.search(r"residual \|Lᵀ e\| = ([0-9.e+-]+)", str(info.value)).group(1))
    # the tool can get no closer than 2.0 − 1.2 = 0.8; convergence to that singular pose is slow
    assert 0.8 <= residual < 0.81


# --------------------------------------------------------------------------------------------------------------
# Operational-space failures
# --------------------------------------------------------------------------------------------------------------


def test_singular_planar_arm_stretched(planar: Arm) -> None:
    # q2 = q3 = 0: every joint axis and the tool lie on one line, no joint moves the tool along it.
    t = planar.terms(np.array([0.3, 0.0, 0.0]), np.zeros(3))
    with pytest.raises(KinematicsError, match=r"'planar_3r:tool'.*condition number [0-9.]+e\+1[5-9]"):
        operational_terms(t, "planar", [0, 1, 2], arm_name=planar.name)
    operational_terms(planar.terms(np.array([0.3, 0.1, 0.0]), np.zeros(3)), "planar", [0, 1, 2])  # not singular


def test_singular_ur5_wrist(real_arms: dict[str, Arm]) -> None:
    ur5 = real_arms["ur5"]
    q = np.array([0.3, -1.0, 1.2, -0.7, 0.0, 0.4])  # wrist_2 = 0: axes of wrist 1 and wrist 3 aligned
    with pytest.raises(KinematicsError, match=r"'ur5:tool0'.*condition number"):
        ur5.operational_terms(ur5.terms(q, np.zeros(6)), "weld")
    q[4] = 0.5
    assert ur5.operational_terms(ur5.terms(q, np.zeros(6)), "weld").A_x.shape == (6, 6)


def test_over_constrained_grasp(planar: Arm) -> None:
    t = planar.terms(np.array([0.3, 0.5, 0.2]), np.zeros(3))
    with pytest.raises(KinematicsError, match=r"c = 6 .* m = 3"):
        planar.operational_terms(t, "weld")


# --------------------------------------------------------------------------------------------------------------
# Bad input: each error names the file (or arm) and the item
# --------------------------------------------------------------------------------------------------------------


def test_missing_file(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "nope.urdf"
    with pytest.raises(ModelError, match=f"{re.escape(str(path))}: URDF file not found"):
        Arm(path, "tool")


def test_malformed_xml_names_line(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "broken.urdf"
    lines = PLANAR_URDF.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if '<child link="link2"/>' in line)
    lines[k] = '    <child link="link2">'  # unclosed element
    path.write_text("\n".join(lines))
    with pytest.raises(ModelError, match=rf"{re.escape(str(path))}:\d+: malformed XML") as info:
        Arm(path, "tool")
    line = int(re.search(r"broken\.urdf:(\d+):", str(info.value)).group(1))
    assert k + 1 <= line <= k + 10  # lxml reports where it noticed the mismatch


def test_undefined_link_names_joint_and_line(tmp_path: pathlib.Path) -> None:
    path = tmp_path / "dangling.urdf"
    text = PLANAR_URDF.read_text().replace('<parent link="link2"/>', '<parent link="link_2"/>')
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if '<joint name="joint3"' in s)
    with pytest.raises(ModelError, match=rf"dangling\.urdf:{line}: joint 'joint3' .* 'link_2'.*did you mean 'link2'"):
        Arm(path, "tool")


def test_unknown_frame_did_you_mean() -> None:
    with pytest.raises(ModelError, match=r"planar_3r\.urdf: no frame named 'tol' \(did you mean 'tool'"):
        Arm(PLANAR_URDF, "tol")


def test_frame_fixed_to_root() -> None:
    with pytest.raises(ModelError, match="'base_link' is fixed to the root"):
        Arm(PLANAR_URDF, "base_link")


def test_unknown_passive_joint() -> None:
    with pytest.raises(ModelError, match=r"planar_3r\.urdf: passive joint 'joint4' does not exist.*'joint1'"):
        Arm(PLANAR_URDF, "tool", passive=["joint4"])


def test_passive_joint_that_is_locked() -> None:
    with pytest.raises(ModelError, match=r"baxter\.urdf: passive joint 'right_s0' is locked"):
        Arm(robot_urdf("baxter"), "left_gripper", passive=["right_s0"])


def test_all_joints_passive() -> None:
    with pytest.raises(ModelError, match=r"planar_3r\.urdf: arm 'p3': every joint is passive"):
        Arm(PLANAR_URDF, "tool", passive=["joint1", "joint2", "joint3"], name="p3")


def test_explicit_joint_list_and_unknown_joint() -> None:
    arm = Arm(robot_urdf("baxter"), "left_gripper", joints=["left_s1", "left_e1", "left_w1"])
    assert arm.joint_names == ["left_s1", "left_e1", "left_w1"]
    with pytest.raises(ModelError, match=r"no joint named 'left_e2' \(did you mean"):
        Arm(robot_urdf("baxter"), "left_gripper", joints=["left_s1", "left_e2"])


def test_continuous_joints_refused() -> None:
    with pytest.raises(ModelError, match=r"kinova\.urdf: joint 'j2s6s200_joint_1' is a JointModelRUBZ"):
        Arm(robot_urdf("kinova"), "j2s6s200_end_effector")


@pytest.mark.parametrize(
    ("q", "dq", "match"),
    [
        (np.zeros(2), np.zeros(3), r"'planar_3r:tool': q has shape \(2,\), expected \(3,\)"),
        (np.zeros(3), np.zeros((3, 1)), r"'planar_3r:tool': dq has shape \(3, 1\), expected \(3,\)"),
        (np.array([0.0, np.nan, 0.0]), np.zeros(3), r"'planar_3r:tool': q is not finite at joint2"),
        (np.zeros(3), np.array([0.0, 0.0, np.inf]), r"'planar_3r:tool': dq is not finite at joint3"),
        ("abc", np.zeros(3), r"'planar_3r:tool': q must be 3 numbers, got 'abc'"),
    ],
)
def test_bad_state(planar: Arm, q: object, dq: object, match: str) -> None:
    with pytest.raises(StateError, match=match):
        planar.terms(q, dq)


def test_bad_base_and_gravity() -> None:
    bad = np.eye(4)
    bad[0, 0] = 2.0
    with pytest.raises(ConfigError, match="base is not a rigid transform"):
        Arm(PLANAR_URDF, "tool", base=bad)
    with pytest.raises(ConfigError, match="gravity must be a finite 3-vector"):
        Arm(PLANAR_URDF, "tool", gravity=(0.0, 9.81))


def test_errors_are_coopdyn_errors() -> None:
    for exc in (ModelError, StateError, KinematicsError, ConfigError):
        assert issubclass(exc, CoopdynError)
