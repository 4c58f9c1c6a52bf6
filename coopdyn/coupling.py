"""The coupling layer: grasp matrix W, selection L, drift h, W_s and the system equation (paper eqs. (14)–(31)).

Pure functions of arrays. Everything is computed in 6-D world coordinates and projected onto the system's motion
subspace with the motion basis ``B`` (6 × dim): the identity for spatial systems, the columns ``e1, e2, e6``
(vx, vy, ωz) for planar ones. The object's generalized velocity is ``ν = [V_p; q̇_e]`` with ``V_p = Bᵀ [v_p; ω_p]``
(n = dim + N components); the full 6-D object velocity is ``T ν`` with ``T = blockdiag(B, I_N)``.

The grasps are handled stacked: with ``L = blockdiag(L_1, …, L_n)`` (6n × c, c = Σ c_i) and
``G = [G_1; …; G_n]`` (6n × n), the selected grasp map is ``G_L = Lᵀ G`` (c × n) — its row block i is
``(W_i L_i)ᵀ`` — and the arms' grasp Jacobians form ``J_L = blockdiag(L_iᵀ J_i)`` (c × nq, square: non-redundant
arms). Eq. (14) then reads ``J_L q̇ = G_L ν``, so the arms' joint velocities are ``q̇ = K ν`` with the joint map
``K = J_L⁻¹ G_L`` (nq × n), and eq. (15) gives ``q̈ = K ν̇ + d`` with ``d = J_L⁻¹ (Lᵀ h − Lᵀ J̇ q̇)``. Eq. (24) is
the arms' joint-space equations ``A q̈ + c = τ − J_Lᵀ F`` carried to the object by ``K``:

* ``W_iL A_xi W_iLᵀ`` summed over the arms is ``Kᵀ A K`` (``A_x = J_L⁻ᵀ A J_L⁻¹``, eq. (11));
* ``W_iL (A_xi L_iᵀ h_i + c_xi)`` summed is ``Kᵀ (A d + c)``;
* ``W_s = [W_iL J̄ᵀ_ai]`` (eqs. (19)–(20)) is ``(S K)ᵀ`` with S the rows of the actuated joints.

Notation (paper → code):

========================  ====================================================
``ⁱS_p`` (6×6)            :func:`screw_transform` of the grasp point's lever arm
``Φ(i)`` (6×N)            ``modes[i]`` (object frame p), rotated to world axes
``W_i`` (eq. (17))        ``GraspKinematics.grasp_maps[i].T`` — ``G_i = W_iᵀ``
``h`` (eq. (15))          ``GraspKinematics.drifts``
``W_pL, W_eL``            columns ``[:dim]`` and ``[dim:]`` of ``SystemEquation.grasp_map`` (transposed)
``A_x``, ``J̄ᵀ_a``         :meth:`SystemEquation.operational_inertia`, :attr:`SystemEquation.actuated_map`
``J_p^{-T}, J_e^{-T}``    rows of ``SystemEquation.Ws`` (eqs. (19)–(20))
eq. (24)                  ``SystemEquation.mass``, ``.bias``, ``.Ws``
eqs. (27)–(31)            :func:`reduced_rigid_model`
========================  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numba
import numpy as np
import pinocchio as pin
import scipy.linalg

from coopdyn._compiled import (
    as_compiled,
    cholesky,
    cholesky_solve,
    cross,
    exp3,
    matmul,
    matvec,
    rotate6,
    small_rotation_log,
)
from coopdyn.errors import DynamicsError
from coopdyn.objects import PLANAR_AXES, _floating_frame


def motion_basis(motion: str) -> np.ndarray:
    """Basis ``B`` (6 × dim) of the rigid-body motions of a ``"planar"`` (dim 3) or ``"spatial"`` (dim 6) system."""
    if motion == "spatial":
        return np.eye(6)
    if motion == "planar":
        return np.eye(6)[:, PLANAR_AXES]
    raise ValueError(f"motion must be 'planar' or 'spatial', got {motion!r}")


def screw_transform(lever: np.ndarray) -> np.ndarray:
    """``ⁱS_p`` (6 × 6): twist of p's origin → twist of the point at ``lever`` (3,) from it, world axes (eq. (4))."""
    transform = np.eye(6)
    transform[:3, 3:] = -pin.skew(lever)
    return transform


def block_diagonal_selection(selections: list[np.ndarray]) -> np.ndarray:
    """``L = blockdiag(L_1, …, L_n)`` (6n × c) from the grasps' selections ``L_i`` (6 × c_i)."""
    return scipy.linalg.block_diag(*selections)


@dataclass(frozen=True, slots=True)
class GraspKinematics:
    """Kinematics of the object's material points at the n grasps, world axes, stacked over the grasps.

    Attributes:
        levers: (n, 3) vectors r_i from p's origin to the (deformed) grasp points.
        grasp_maps: (n, 6, dim + N) ``G_i`` with ``V_i = G_i ν`` (eq. (14)); the grasp matrix block is ``W_i = G_iᵀ``.
        drifts: (n, 6) ``h_i`` with ``V̇_i = G_i ν̇ + h_i`` (eq. (15)).
    """

    levers: np.ndarray
    grasp_maps: np.ndarray
    drifts: np.ndarray


def grasp_kinematics(
    rotation: np.ndarray,
    omega: np.ndarray,
    points: np.ndarray,
    modes: np.ndarray,
    qe: np.ndarray,
    dqe: np.ndarray,
    basis: np.ndarray,
) -> GraspKinematics:
    """Twist maps and acceleration drifts of the material points ``points`` of the object.

    Args:
        rotation: (3, 3) orientation R of frame p in the world.
        omega: (3,) angular velocity ω_p of frame p, world axes.
        points: (n, 3) undeformed positions u_i of the grasp points in frame p.
        modes: (n, 6, N) ``Φ(i) = [Φ_d; Φ_r]`` at those points, frame-p axes.
        qe: (N,) elastic coordinates.
        dqe: (N,) their rates.
        basis: (6, dim) motion basis B.

    The point's world position relative to p is ``r = R (u + Φ_d q_e)``; its twist is
    ``[v_p + ω × r + R Φ_d q̇_e; ω + R Φ_r q̇_e]`` (eq. (4)). Differentiating (eq. (15)) gives the drift in full:
    ``h = [ω × (ω × r) + 2 ω × (R Φ_d q̇_e); ω × (R Φ_r q̇_e)]`` — the centripetal term, the Coriolis term of the
    elastic velocity (one ω × from ṙ, one from the rotating Φ_d), and the rotation of Φ_r with the object.
    Compiled (:func:`_grasp_kinematics`).
    """
    levers, grasp_maps, drifts = _grasp_kinematics(
        *(as_compiled(a) for a in (rotation, omega, points, modes, qe, dqe, basis))
    )
    return GraspKinematics(levers=levers, grasp_maps=grasp_maps, drifts=drifts)


@numba.njit(cache=True)
def _grasp_kinematics(rotation, omega, points, modes, qe, dqe, basis):
    """:func:`grasp_kinematics` for C-contiguous float64 arrays: ``(levers, grasp_maps, drifts)``."""
    n_grasps, _, n_modes = modes.shape
    dim = basis.shape[1]
    levers = np.empty((n_grasps, 3))
    grasp_maps = np.empty((n_grasps, 6, dim + n_modes))
    drifts = np.empty((n_grasps, 6))
    world_modes = np.empty((6, n_modes))  # R Φ(i)
    for i in range(n_grasps):
        world_modes[:3] = matmul(rotation, modes[i, :3])
        world_modes[3:] = matmul(rotation, modes[i, 3:])
        lever = matvec(rotation, points[i] + matvec(modes[i, :3], qe))  # r = R (u + Φ_d q_e)
        elastic_velocity = matvec(world_modes, dqe)  # [R Φ_d q̇_e; R Φ_r q̇_e]
        levers[i] = lever
        drifts[i, :3] = cross(omega, cross(omega, lever) + 2.0 * elastic_velocity[:3])
        drifts[i, 3:] = cross(omega, elastic_velocity[3:])
        for k in range(dim):  # ⁱS_p B = [[B_v − r̂ B_ω], [B_ω]]
            grasp_maps[i, :3, k] = basis[:3, k] - cross(lever, basis[3:, k])
            grasp_maps[i, 3:, k] = basis[3:, k]
        grasp_maps[i, :, dim:] = world_modes
    return levers, grasp_maps, drifts


@dataclass(frozen=True, slots=True)
class SystemEquation:
    """Eq. (24): ``Ws τ = mass ν̇ + bias``, with ``ν̇ = [V̇_p; q̈_e]`` (n = dim + N), and the joint-space terms it is
    built from (stacked over the arms in arm order; c = Σ c_i = nq, world axes).

    Attributes:
        mass: (n, n) total inertia of object and arms in the object's coordinates (symmetric positive definite).
        bias: (n,) velocity, gravity and elastic terms of object and arms.
        Ws: (n, a) system Jacobian ``[J_p^{-T}; J_e^{-T}]`` (eqs. (19)–(20)).
        object_mass: (n, n) the object's own inertia of eq. (8) on the motion basis, ``Tᵀ M T``.
        grasp_map: (c, n) ``G_L = Lᵀ G``, the selected grasp twists ``L_iᵀ V_i = G_L ν``; row block i is
            ``(W_i L_i)ᵀ`` (eqs. (14), (16)).
        grasp_drift: (c,) ``L_iᵀ h_i`` stacked.
        joint_map: (nq, n) ``K = J_L⁻¹ G_L``: the arms' joint velocities ``q̇ = K ν``.
        joint_offset: (nq,) ``d = J_L⁻¹ (Lᵀ h − Lᵀ J̇ q̇)``: the arms' joint accelerations ``q̈ = K ν̇ + d``.
        grasp_jacobian: (c, nq) ``J_L = blockdiag(L_iᵀ J_i)``. grasp_jacobian_inverse: (nq, c) its inverse.
        joint_drift: (c,) ``L_iᵀ J̇_i q̇_i`` stacked.
        arm_inertia: (nq, nq) ``blockdiag(A_i)``. arm_bias: (nq,) the arms' ``c_i`` (Coriolis, gravity).
        actuated: (a,) indices into nq of the actuated joints, in the order of τ.
        dim: rigid-body dimension of the object's motion.
    """

    mass: np.ndarray
    bias: np.ndarray
    Ws: np.ndarray
    object_mass: np.ndarray
    grasp_map: np.ndarray
    grasp_drift: np.ndarray
    joint_map: np.ndarray
    joint_offset: np.ndarray
    grasp_jacobian: np.ndarray
    grasp_jacobian_inverse: np.ndarray
    joint_drift: np.ndarray
    arm_inertia: np.ndarray
    arm_bias: np.ndarray
    actuated: np.ndarray
    dim: int

    @property
    def actuated_map(self) -> np.ndarray:
        """``J̄ᵀ_a = J_L⁻ᵀ S_aᵀ`` (c, a), block-diagonal over the arms: actuated torques → grasp wrenches (eq. (13))."""
        return self.grasp_jacobian_inverse.T[:, self.actuated]

    def operational_inertia(self) -> np.ndarray:
        """``A_x = J_L⁻ᵀ A J_L⁻¹`` (c, c), block-diagonal over the arms: the grasp-space inertias of eq. (11)."""
        inverse = self.grasp_jacobian_inverse
        inertia = inverse.T @ self.arm_inertia @ inverse
        return 0.5 * (inertia + inertia.T)

    def joint_accelerations(self, dnu: np.ndarray) -> np.ndarray:
        """Eq. (15) solved for the arms: ``q̈ = K ν̇ + d`` (nq,) for ``dnu`` = ν̇ (n,)."""
        return self.joint_map @ dnu + self.joint_offset

    def grasp_wrenches(self, tau: np.ndarray, dnu: np.ndarray) -> np.ndarray:
        """Eq. (13) for every arm, stacked (c,): the wrench ``F = J_L⁻ᵀ (S_aᵀ τ − A q̈ − c)`` each arm applies on the
        object along its selected directions (world axes at its grasp point), for actuated torques ``tau`` (a,) and
        ``dnu`` = ν̇ (n,)."""
        joint_torques = -(self.arm_inertia @ self.joint_accelerations(dnu) + self.arm_bias)
        joint_torques[self.actuated] += tau
        return self.grasp_jacobian_inverse.T @ joint_torques


def system_equation(
    object_mass: np.ndarray,
    object_bias: np.ndarray,
    grasp_map: np.ndarray,
    grasp_drift: np.ndarray,
    arm_inertia: np.ndarray,
    arm_bias: np.ndarray,
    grasp_jacobian: np.ndarray,
    grasp_jacobian_inverse: np.ndarray,
    joint_drift: np.ndarray,
    actuated: np.ndarray,
    dim: int,
) -> SystemEquation:
    """Assemble eq. (24) from the object's eq. (8) and the arms' joint-space equations (eqs. (10)–(13)).

    Args:
        object_mass: (n, n) object inertia of eq. (8) on the motion basis, ``Tᵀ M T`` (n = dim + N).
        object_bias: (n,) its velocity, gravity and elastic terms ``Tᵀ c`` (``M ν̇ + bias = Σ W_i L_i F_i``).
        grasp_map: (c, n) ``G_L = Lᵀ G``: the grasps' maps (:class:`GraspKinematics`) stacked and selected with
            ``L = blockdiag(L_i)`` (:func:`block_diagonal_selection`); grasp_drift: (c,) ``Lᵀ h`` likewise.
        arm_inertia: (nq, nq) ``blockdiag(A_i)``; arm_bias: (nq,) the arms' ``c_i``.
        grasp_jacobian: (c, nq) ``J_L = blockdiag(L_iᵀ J_i)``, square; grasp_jacobian_inverse: (nq, c) its inverse.
        joint_drift: (c,) ``L_iᵀ J̇_i q̇_i``.
        actuated: (a,) indices into nq of the actuated joints.
        dim: rigid-body dimension of the object's motion.

    Compiled (:func:`_assemble`, which :meth:`coopdyn.CooperativeSystem.equation` runs inside one compiled pass).
    """
    object_mass, object_bias, grasp_map, grasp_drift, arm_inertia, arm_bias, inverse, joint_drift = (
        as_compiled(a)
        for a in (
            object_mass,
            object_bias,
            grasp_map,
            grasp_drift,
            arm_inertia,
            arm_bias,
            grasp_jacobian_inverse,
            joint_drift,
        )
    )
    actuated = as_compiled(actuated, np.dtype(np.int64))
    joint_map, joint_offset, mass, bias, ws = _assemble(
        object_mass, object_bias, grasp_map, grasp_drift, arm_inertia, arm_bias, inverse, joint_drift, actuated
    )
    grasp_jacobian = np.asarray(grasp_jacobian, dtype=float)
    terms = (mass, bias, ws, object_mass, grasp_map, grasp_drift, joint_map, joint_offset)
    return SystemEquation(*terms, grasp_jacobian, inverse, joint_drift, arm_inertia, arm_bias, actuated, dim)


@numba.njit(cache=True)
def _assemble(object_mass, object_bias, grasp_map, grasp_drift, arm_inertia, arm_bias, inverse, joint_drift, actuated):
    """:func:`system_equation`'s products: ``(K, d, mass, bias, W_s)``."""
    joint_map = matmul(inverse, grasp_map)  # K = J_L⁻¹ G_L: q̇ = K ν
    joint_offset = matvec(inverse, grasp_drift - joint_drift)  # d: q̈ = K ν̇ + d
    mass = object_mass + matmul(joint_map.T, matmul(arm_inertia, joint_map))  # Σ W_iL A_xi W_iLᵀ = Kᵀ A K
    mass = 0.5 * (mass + mass.T)
    # Σ W_iL (A_xi L_iᵀ h_i + c_xi)
    bias = object_bias + matvec(joint_map.T, matvec(arm_inertia, joint_offset) + arm_bias)
    ws = np.ascontiguousarray(joint_map[actuated].T)  # [W_iL J̄ᵀ_ai], eqs. (19)–(20)
    return joint_map, joint_offset, mass, bias, ws


@numba.njit(cache=True)
def equation_arrays(
    invariants,
    stiffness,
    damping,
    gravity,
    object_rows,
    points,
    modes,
    basis,
    selection,
    offsets,
    actuated,
    grasp_frames,
    pose,
    twist,
    qe,
    dqe,
    dq,
    arm_inertias,
    arm_biases,
    arm_drifts,
    arm_jacobians,
    arm_poses,
    bases,
    check,
):
    """Eq. (24) in one compiled pass, from the arms' Pinocchio terms in their roots' axes.

    Args (C-contiguous, writable; float64 unless said):
        invariants: :attr:`coopdyn.objects.FloatingFrameInvariants.kernel_arrays`; stiffness, damping (N, N);
            gravity (3,) world; object_rows: (n,) int64, the rows of eq. (8) on the motion basis (n = dim + N).
        points, modes: the grasps' (n_arms, 3) points and (n_arms, 6, N) modes (:func:`grasp_kinematics`);
            basis: (6, dim); selection: (6 n_arms, c) ``blockdiag(L_i)``; offsets: (n_arms + 1,) int64, of each
            arm's joints in nq (and rows in c: non-redundant arms); actuated: (a,) int64 indices into nq;
            grasp_frames: (n_arms, 4, 4) grasp frames in p.
        pose: (4, 4) world pose of p; twist: (dim,); qe, dqe: (N,); dq: (nq,) the arms' joint velocities.
        arm_inertias, arm_biases, arm_drifts, arm_jacobians, arm_poses, bases: tuples over the arms, C-contiguous
            (Pinocchio's own arrays): ``A_i`` (m_i, m_i) (symmetric: its transpose will do), ``c_i`` (m_i,),
            ``J̇_i q̇_i`` (6,), ``J_i`` (6, m_i), the grasp frame's pose (4, 4) — all in the arm's root axes
            (LOCAL_WORLD_ALIGNED) — and the root's world pose (4, 4).
        check: also return the closure residuals (else zeros).

    Returns ``(terms, checks, bound)``: ``terms`` the fields of :class:`SystemEquation` in its order up to
    ``arm_bias`` (``SystemEquation(*terms, actuated, dim)``); ``checks`` (3, n_arms): per arm the selected pose error
    (``inf`` where it is too large to be estimated here: see :func:`coopdyn._compiled.small_rotation_log`),
    ``max |L_iᵀ J_i q̇_i − L_iᵀ G_i ν|`` and ``max |L_iᵀ G_i ν|`` (eq. (14)), zeros without ``check``; ``bound`` =
    ``‖J_L‖_F ‖J_L⁻¹‖_F``, an upper bound of every arm's κ₂. Raises ``np.linalg.LinAlgError`` when J_L is singular.
    """
    rotation = np.ascontiguousarray(pose[:3, :3])
    omega = matvec(basis, twist)[3:]
    full_mass, full_bias = _floating_frame(*invariants, rotation, omega, qe, dqe, gravity, stiffness, damping)
    n = object_rows.size
    object_mass = np.empty((n, n))
    object_bias = np.empty(n)
    for a in range(n):  # Tᵀ M T, Tᵀ c: B's columns are unit vectors
        object_bias[a] = full_bias[object_rows[a]]
        for b in range(n):
            object_mass[a, b] = full_mass[object_rows[a], object_rows[b]]
    levers, grasp_maps, drifts = _grasp_kinematics(rotation, omega, points, modes, qe, dqe, basis)
    grasp_map = matmul(selection.T, grasp_maps.reshape(-1, n))  # G_L = Lᵀ G
    grasp_drift = matvec(selection.T, drifts.reshape(-1))  # Lᵀ h

    n_arms = offsets.size - 1
    nq = offsets[n_arms]
    arm_inertia = np.zeros((nq, nq))  # blockdiag(A_i)
    arm_bias = np.empty(nq)
    grasp_jacobian = np.zeros((nq, nq))  # J_L = blockdiag(L_iᵀ J_i), world axes
    joint_drift = np.empty(nq)  # L_iᵀ J̇_i q̇_i
    checks = np.zeros((3, n_arms))  # per arm: closure, velocity mismatch, velocity scale
    for i in range(n_arms):
        lo, hi = offsets[i], offsets[i + 1]
        arm_inertia[lo:hi, lo:hi] = arm_inertias[i]
        arm_bias[lo:hi] = arm_biases[i]
        base = bases[i][:3, :3]
        selection_t = selection[6 * i : 6 * i + 6, lo:hi].T
        grasp_jacobian[lo:hi, lo:hi] = matmul(selection_t, rotate6(base, arm_jacobians[i]))
        joint_drift[lo:hi] = matvec(selection_t, rotate6(base, arm_drifts[i].reshape(6, 1))[:, 0])
        if check:  # L_iᵀ [p* − p; log3(R* Rᵀ)] against the deformed grasp frame R exp3(Φ_r q_e) R_Gi at p + r_i
            arm_pose = arm_poses[i]
            arm_rotation = matmul(base, arm_pose[:3, :3])
            elastic = exp3(matvec(modes[i, 3:], qe))  # the grasp frame's elastic rotation
            target = matmul(matmul(rotation, elastic), grasp_frames[i, :3, :3])
            error = np.empty(6)
            error[:3] = pose[:3, 3] + levers[i] - (matvec(base, arm_pose[:3, 3]) + bases[i][:3, 3])
            error[3:] = small_rotation_log(matmul(target, arm_rotation.T))
            checks[0, i] = np.abs(matvec(selection_t, error)).max() if np.isfinite(error[3:]).all() else np.inf
    inverse = np.linalg.inv(grasp_jacobian)
    bound = np.sqrt(np.sum(grasp_jacobian**2) * np.sum(inverse**2))
    joint_map, joint_offset, mass, bias, ws = _assemble(
        object_mass, object_bias, grasp_map, grasp_drift, arm_inertia, arm_bias, inverse, joint_drift, actuated
    )
    if check:
        nu = np.concatenate((twist, dqe))
        object_twists = matvec(grasp_map, nu)
        mismatch = np.abs(matvec(grasp_jacobian, dq) - object_twists)
        for i in range(n_arms):
            checks[1, i] = mismatch[offsets[i] : offsets[i + 1]].max()
            checks[2, i] = np.abs(object_twists[offsets[i] : offsets[i + 1]]).max()
    terms = (mass, bias, ws, object_mass, grasp_map, grasp_drift, joint_map, joint_offset)
    return (*terms, grasp_jacobian, inverse, joint_drift, arm_inertia, arm_bias), checks, bound


@numba.njit(cache=True)
def direct_arrays(tau, closure_tol, *arguments):
    """The direct model in the same pass: ``(dnu, closed, bound, status)`` for actuated torques ``tau`` (a,) and
    :func:`equation_arrays`' ``arguments``. ``dnu`` ν̇ (n,), by a Cholesky solve of eq. (24); ``closed`` whether
    every closure estimate is within ``closure_tol`` (the pose; the velocity relative to ``1 + max |L_iᵀ G_i ν|``);
    ``status`` 0, or 1 when the total inertia is not positive definite, 2 when ν̇ is not finite. Only ν̇ crosses
    back into Python (each returned array costs ~1 µs to hand over)."""
    terms, checks, bound = equation_arrays(*arguments)
    mass, bias, ws = terms[0], terms[1], terms[2]
    closed = True
    for i in range(checks.shape[1]):
        if not (checks[0, i] <= closure_tol and checks[1, i] <= closure_tol * (1.0 + checks[2, i])):
            closed = False
    factor, scaling, positive = cholesky(mass)
    if not positive:
        return np.empty(0), closed, bound, 1
    dnu = cholesky_solve(factor, scaling, (matvec(ws, tau) - bias).reshape(-1, 1)).reshape(-1)
    return dnu, closed, bound, 0 if np.isfinite(dnu).all() else 2


def solve_direct(equation: SystemEquation, tau: np.ndarray) -> np.ndarray:
    """Direct model: ``ν̇`` (dim + N,) from eq. (24), by a Cholesky factorisation of the (SPD) total inertia."""
    return _spd_solve(equation.mass, equation.Ws @ tau - equation.bias)


def _spd_solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``matrix⁻¹ rhs`` for a symmetric positive definite ``matrix`` (n, n); ``rhs`` (n,) or (n, k)."""
    return _spd_factor(matrix).solve(rhs)


_NOT_POSITIVE = "the total inertia of eq. (24) is not positive definite (a singular configuration?)"


@dataclass(frozen=True)
class _SPDFactor:
    """Cholesky factor ``L`` (lower) of ``D A D`` with the Jacobi scaling ``D = diag(|A_ii|^-1/2)``
    (:func:`coopdyn._compiled.cholesky`)."""

    factor: np.ndarray
    scale: np.ndarray

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A⁻¹ rhs`` (n,) or (n, k)."""
        columns = as_compiled(rhs).reshape(rhs.shape[0], -1)
        return cholesky_solve(self.factor, self.scale, columns).reshape(rhs.shape)


def _spd_factor(matrix: np.ndarray) -> _SPDFactor:
    factor, scale, positive = cholesky(as_compiled(matrix))
    if not positive:
        raise DynamicsError(_NOT_POSITIVE)
    return _SPDFactor(factor, scale)


@dataclass(frozen=True)
class ReducedRigidModel:
    """The paper's two-step form (eqs. (27)–(31)): ``A V̇_p + c = J_sys^{-T} τ``, then q̈_e from eq. (27).

    Attributes:
        A: (dim, dim) equivalent total inertia (eq. (29)).
        J_sys_inv_T: (dim, a) system Jacobian (eq. (30)).
        c: (dim,) total Coriolis, centrifugal, gravity and elastic terms (eq. (31)).
        elastic_inertia: (N, N) ``A_ee = m_ee + W_eL A_x W_eLᵀ``.
        coupling: (N, dim) ``A_reᵀ + W_eL A_x W_pLᵀ``.
        Je_inv_T: (N, a) ``J_e^{-T}``.
        elastic_bias: (N,) ``c_e + W_eL (A_x h_L + c_x)``.
    """

    A: np.ndarray
    J_sys_inv_T: np.ndarray
    c: np.ndarray
    elastic_inertia: np.ndarray
    coupling: np.ndarray
    Je_inv_T: np.ndarray
    elastic_bias: np.ndarray
    _elastic_factor: _SPDFactor | None = field(default=None, repr=False, compare=False)

    def elastic_accelerations(self, tau: np.ndarray, dtwist: np.ndarray) -> np.ndarray:
        """Eq. (27): q̈_e (N,) for torques ``tau`` (a,) and object acceleration ``dtwist`` (dim,)."""
        rhs = self.Je_inv_T @ tau - self.coupling @ dtwist - self.elastic_bias
        factor = self._elastic_factor if self._elastic_factor is not None else _spd_factor(self.elastic_inertia)
        return factor.solve(rhs)


def reduced_rigid_model(equation: SystemEquation) -> ReducedRigidModel:
    """Eliminate q̈_e from eq. (24) by its second block row (eqs. (27)–(31), with design.md's slips fixed)."""
    dim = equation.dim
    mass, bias, ws = equation.mass, equation.bias, equation.Ws
    rigid_inertia, rigid_elastic = mass[:dim, :dim], mass[:dim, dim:]
    elastic_inertia = mass[dim:, dim:]
    # A_ee^{-1} applied to [coupling | J_e^{-T} | c_e] at once.
    factor = _spd_factor(elastic_inertia)
    solved = factor.solve(np.column_stack((mass[dim:, :dim], ws[dim:], bias[dim:])))
    a = ws.shape[1]
    to_rigid, to_tau, to_bias = solved[:, :dim], solved[:, dim : dim + a], solved[:, dim + a]
    return ReducedRigidModel(
        A=rigid_inertia - rigid_elastic @ to_rigid,  # eq. (29)
        J_sys_inv_T=ws[:dim] - rigid_elastic @ to_tau,  # eq. (30)
        c=bias[:dim] - rigid_elastic @ to_bias,  # eq. (31)
        elastic_inertia=elastic_inertia,
        coupling=mass[dim:, :dim],
        Je_inv_T=ws[dim:],
        elastic_bias=bias[dim:],
        _elastic_factor=factor,
    )


@dataclass(frozen=True, slots=True)
class RankRevealing:
    """The SVD ``U Σ Vᵀ`` of a (rows, cols) matrix and its numerical rank: what the inverse models need of W_s or
    J_sys^{-T} — rank, least-squares solutions and the null space — from one factorisation."""

    u: np.ndarray
    singular: np.ndarray
    vt: np.ndarray
    rank: int

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """Minimum-norm least-squares solution (cols,) of ``matrix x = rhs`` (rows,), on the first ``rank``
        singular directions (``np.linalg.lstsq`` when the rank is full)."""
        r = self.rank
        return self.vt[:r].T @ ((self.u[:, :r].T @ rhs) / self.singular[:r])

    def null_space(self) -> np.ndarray:
        """Orthonormal basis (cols, cols − rank) of the null space."""
        return self.vt[self.rank :].T.copy()


def rank_revealing(matrix: np.ndarray, rtol: float) -> RankRevealing:
    """:class:`RankRevealing` of ``matrix``; the rank counts singular values above ``rtol`` times the largest."""
    u, singular, vt = np.linalg.svd(matrix)
    rank = int(np.count_nonzero(singular > rtol * singular[0])) if singular.size and singular[0] > 0 else 0
    return RankRevealing(u, singular, vt, rank)
