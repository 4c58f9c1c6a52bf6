"""The coupling layer: grasp matrix W, selection L, drift h, W_s and the system equation (paper eqs. (14)–(31)).

Pure functions of arrays. Everything is computed in 6-D world coordinates and projected onto the system's motion
subspace with the motion basis ``B`` (6 × dim): the identity for spatial systems, the columns ``e1, e2, e6``
(vx, vy, ωz) for planar ones. The object's generalized velocity is ``ν = [V_p; q̇_e]`` with ``V_p = Bᵀ [v_p; ω_p]``
(dim + N components); the full 6-D object velocity is ``T ν`` with ``T = blockdiag(B, I_N)``.

Notation (paper → code):

========================  ====================================================
``ⁱS_p`` (6×6)            :func:`screw_transform` of the grasp point's lever arm
``Φ(i)`` (6×N)            ``modes`` (object frame p), rotated to world axes
``W_i`` (eq. (17))        ``GraspKinematics.grasp_map.T`` — ``G_i = W_iᵀ``
``h`` (eq. (15))          ``GraspKinematics.drift``
``W_pL, W_eL``            rows ``[:dim]`` and ``[dim:]`` of ``SystemEquation.grasp_wrench_maps[i]``
``J_p^{-T}, J_e^{-T}``    rows of ``SystemEquation.Ws`` (eqs. (19)–(20))
eq. (24)                  ``SystemEquation.mass``, ``.bias``, ``.Ws``
eqs. (27)–(31)            :func:`reduced_rigid_model`
========================  ====================================================
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import scipy.linalg

from coopdyn.errors import DynamicsError
from coopdyn.objects import PLANAR_AXES

_POTRF, _POTRS = scipy.linalg.lapack.get_lapack_funcs(("potrf", "potrs"), (np.empty((1, 1)),))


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


@dataclass(frozen=True)
class GraspKinematics:
    """Kinematics of the object's material point at grasp i, world axes.

    Attributes:
        lever: (3,) vector r_i from p's origin to the (deformed) grasp point.
        grasp_map: (6, dim + N) ``G_i`` with ``V_i = G_i ν`` (eq. (14)); the grasp matrix block is ``W_i = G_iᵀ``.
        drift: (6,) ``h_i`` with ``V̇_i = G_i ν̇ + h_i`` (eq. (15)).
    """

    lever: np.ndarray
    grasp_map: np.ndarray
    drift: np.ndarray


def grasp_kinematics(
    rotation: np.ndarray,
    omega: np.ndarray,
    point: np.ndarray,
    modes: np.ndarray,
    qe: np.ndarray,
    dqe: np.ndarray,
    basis: np.ndarray,
) -> GraspKinematics:
    """Twist map and acceleration drift of the material point ``point`` of the object.

    Args:
        rotation: (3, 3) orientation R of frame p in the world.
        omega: (3,) angular velocity ω_p of frame p, world axes.
        point: (3,) undeformed position u_i of the grasp point in frame p.
        modes: (6, N) ``Φ(i) = [Φ_d; Φ_r]`` at that point, frame-p axes.
        qe: (N,) elastic coordinates.
        dqe: (N,) their rates.
        basis: (6, dim) motion basis B.

    The point's world position relative to p is ``r = R (u + Φ_d q_e)``; its twist is
    ``[v_p + ω × r + R Φ_d q̇_e; ω + R Φ_r q̇_e]`` (eq. (4)). Differentiating (eq. (15)) gives the drift in full:
    ``h = [ω × (ω × r) + 2 ω × (R Φ_d q̇_e); ω × (R Φ_r q̇_e)]`` — the centripetal term, the Coriolis term of the
    elastic velocity (one ω × from ṙ, one from the rotating Φ_d), and the rotation of Φ_r with the object.
    """
    dim, n_modes = basis.shape[1], modes.shape[1]
    world_modes = np.empty((6, n_modes))
    world_modes[:3] = rotation @ modes[:3]
    world_modes[3:] = rotation @ modes[3:]
    lever = rotation @ (point + modes[:3] @ qe)
    elastic_velocity = world_modes @ dqe
    omega_hat = pin.skew(omega)
    drift = np.empty(6)
    drift[:3] = omega_hat @ (omega_hat @ lever + 2.0 * elastic_velocity[:3])
    drift[3:] = omega_hat @ elastic_velocity[3:]
    grasp_map = np.empty((6, dim + n_modes))
    # ⁱS_p B = [[B_v − r̂ B_ω], [B_ω]] (screw_transform(lever) @ basis without forming the 6 × 6 transform).
    grasp_map[:3, :dim] = basis[:3] - pin.skew(lever) @ basis[3:]
    grasp_map[3:, :dim] = basis[3:]
    grasp_map[:, dim:] = world_modes
    return GraspKinematics(lever=lever, grasp_map=grasp_map, drift=drift)


@dataclass(frozen=True)
class SystemEquation:
    """Eq. (24): ``Ws τ = mass ν̇ + bias``, with ``ν̇ = [V̇_p; q̈_e]`` (dim + N).

    Attributes:
        mass: (dim + N, dim + N) total inertia of object and arms in the object's coordinates.
        bias: (dim + N,) velocity, gravity and elastic terms of object and arms.
        Ws: (dim + N, a) system Jacobian ``[J_p^{-T}; J_e^{-T}]`` (eqs. (19)–(20)).
        grasp_wrench_maps: per grasp, ``W_i L_i`` (dim + N, c_i): grasp wrench components → object forces (eq. (16)).
        actuated_maps: per grasp, ``J̄ᵀ_ai`` (c_i, a_i) of eq. (13).
        operational_inertias: per grasp, ``A_xi`` (c_i, c_i).
        operational_biases: per grasp, ``c_xi`` (c_i,).
        selected_drifts: per grasp, ``L_iᵀ h_i`` (c_i,).
        dim: rigid-body dimension of the object's motion.
        grasp_jacobians: per grasp, the arm's ``J_Li = L_iᵀ J_i`` (c_i, m_i), world axes.
        joint_drifts: per grasp, the arm's ``L_iᵀ J̇_i q̇_i`` (c_i,), world axes.
    """

    mass: np.ndarray
    bias: np.ndarray
    Ws: np.ndarray
    grasp_wrench_maps: tuple[np.ndarray, ...]
    actuated_maps: tuple[np.ndarray, ...]
    operational_inertias: tuple[np.ndarray, ...]
    operational_biases: tuple[np.ndarray, ...]
    selected_drifts: tuple[np.ndarray, ...]
    dim: int
    grasp_jacobians: tuple[np.ndarray, ...] = ()
    joint_drifts: tuple[np.ndarray, ...] = ()


def system_equation(
    object_mass: np.ndarray,
    object_bias: np.ndarray,
    basis: np.ndarray,
    grasps: list[GraspKinematics],
    selections: list[np.ndarray],
    operational: list,
) -> SystemEquation:
    """Assemble eq. (24) from the object's eq. (8) and each arm's eq. (13).

    Args:
        object_mass: (6 + N, 6 + N) object inertia of eq. (8), world axes at p, generalized velocity [v; ω; q̇_e].
        object_bias: (6 + N,) its velocity, gravity and elastic terms (``M ν̇ + bias = Σ W_i F_i``).
        basis: (6, dim) motion basis B.
        grasps: per grasp, its :class:`GraspKinematics`.
        selections: per grasp, L_i (6, c_i), world axes.
        operational: per grasp, the arm's :class:`coopdyn.arm.OperationalTerms` for L_i.
    """
    dim = basis.shape[1]
    n_modes = object_mass.shape[0] - 6
    # T = blockdiag(B, I_N): object eq. (8) projected on the system's motion subspace.
    rigid = slice(0, dim)
    mass = np.empty((dim + n_modes, dim + n_modes))
    mass[rigid, rigid] = basis.T @ object_mass[:6, :6] @ basis
    mass[rigid, dim:] = basis.T @ object_mass[:6, 6:]
    mass[dim:, rigid] = mass[rigid, dim:].T
    mass[dim:, dim:] = object_mass[6:, 6:]
    bias = np.concatenate((basis.T @ object_bias[:6], object_bias[6:]))
    wrench_maps, actuated_maps, inertias, biases, drifts, ws_blocks = [], [], [], [], [], []
    for grasp, selection, terms in zip(grasps, selections, operational, strict=True):
        wrench_map = grasp.grasp_map.T @ selection  # W_i L_i, eq. (16)
        selected_drift = selection.T @ grasp.drift  # L_iᵀ h_i
        mass += wrench_map @ terms.A_x @ wrench_map.T  # W_L A_x W_Lᵀ, eq. (24)
        bias += wrench_map @ (terms.A_x @ selected_drift + terms.c_x)  # W_L (A_x h_L + c_x)
        ws_blocks.append(wrench_map @ terms.J_a_inv_T)  # W_i L_i J_ai^{-T}, eq. (19)
        wrench_maps.append(wrench_map)
        actuated_maps.append(terms.J_a_inv_T)
        inertias.append(terms.A_x)
        biases.append(terms.c_x)
        drifts.append(selected_drift)
    return SystemEquation(
        mass=0.5 * (mass + mass.T),
        bias=bias,
        Ws=np.hstack(ws_blocks),
        grasp_wrench_maps=tuple(wrench_maps),
        actuated_maps=tuple(actuated_maps),
        operational_inertias=tuple(inertias),
        operational_biases=tuple(biases),
        selected_drifts=tuple(drifts),
        dim=dim,
        grasp_jacobians=tuple(terms.J_L for terms in operational),
        joint_drifts=tuple(terms.drift_L for terms in operational),
    )


def solve_direct(equation: SystemEquation, tau: np.ndarray) -> np.ndarray:
    """Direct model: ``ν̇`` (dim + N,) from eq. (24), by a Cholesky factorisation of the (SPD) total inertia."""
    return _spd_solve(equation.mass, equation.Ws @ tau - equation.bias)


def _spd_solve(matrix: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """``matrix⁻¹ rhs`` for a symmetric positive definite ``matrix`` (n, n); ``rhs`` (n,) or (n, k)."""
    return _spd_factor(matrix).solve(rhs)


@dataclass(frozen=True)
class _SPDFactor:
    """Cholesky factor (LAPACK ``potrf``, upper) of ``D A D`` with the Jacobi scaling ``D = diag(|A_ii|^-1/2)``."""

    factor: np.ndarray
    scale: np.ndarray

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        """``A⁻¹ rhs`` (n,) or (n, k) (``potrs`` on the scaled system)."""
        weights = self.scale if rhs.ndim == 1 else self.scale[:, None]
        solution, _ = _POTRS(self.factor, weights * rhs, lower=False)
        return weights * solution


def _spd_factor(matrix: np.ndarray) -> _SPDFactor:
    # Jacobi scaling keeps the mixed-unit (m, rad, modal) system well-equilibrated before the Cholesky. LAPACK is
    # called directly: scipy.linalg.cho_factor / cho_solve are these same two calls behind ~10 µs of checks.
    scale = 1.0 / np.sqrt(np.abs(np.diag(matrix)))
    factor, info = _POTRF(matrix * scale[:, None] * scale[None, :], lower=False, clean=False)
    if info != 0:
        raise DynamicsError("the total inertia of eq. (24) is not positive definite (a singular configuration?)")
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


def grasp_wrenches(equation: SystemEquation, taus: list[np.ndarray], dnu: np.ndarray) -> list[np.ndarray]:
    """Eq. (13) for every arm: ``F_i = J̄ᵀ_ai τ_i − A_xi (W_iL_iᵀ ν̇ + L_iᵀ h_i) − c_xi`` (c_i,), world axes."""
    return [
        actuated @ tau - inertia @ (wrench_map.T @ dnu + drift) - bias
        for actuated, tau, inertia, wrench_map, drift, bias in zip(
            equation.actuated_maps,
            taus,
            equation.operational_inertias,
            equation.grasp_wrench_maps,
            equation.selected_drifts,
            equation.operational_biases,
            strict=True,
        )
    ]


def null_space(matrix: np.ndarray, rtol: float) -> tuple[np.ndarray, int]:
    """Orthonormal basis (cols, cols − rank) of the null space of ``matrix`` and its rank, by SVD.

    The rank counts singular values above ``rtol`` times the largest one.
    """
    _, singular, vt = np.linalg.svd(matrix)
    rank = int(np.sum(singular > rtol * singular[0])) if singular.size and singular[0] > 0 else 0
    return vt[rank:].T.copy(), rank
