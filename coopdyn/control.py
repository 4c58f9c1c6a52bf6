"""Reference motions and torque laws built on the models: static equilibrium, smooth lifts, computed torque.

These are what ``coopdyn reproduce`` and the tutorials drive the paper's cases with. Every law is a
``tau_fn(t, state) -> (a,)`` for :func:`coopdyn.simulate`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from coopdyn import coupling
from coopdyn.errors import DynamicsError
from coopdyn.system import RANK_RTOL, CooperativeSystem, State


def static_equilibrium(
    system: CooperativeSystem,
    pose: np.ndarray,
    q_guess=None,
    internal: np.ndarray | None = None,
    tol: float = 1e-10,
    max_iter: int = 30,
    hold_undeformed: bool = True,
) -> tuple[State, np.ndarray]:
    """The state at rest at object pose ``pose`` and the torques (a,) that hold it there.

    Rigid and articulated objects (rank W_s = dim + N) are held undeformed (q_e = 0) by
    ``τ = W_s⁺ bias + Λ F_int`` unless ``hold_undeformed`` is False. Flexible objects cannot be held undeformed:
    the object sags until ``W_s τ = bias(q_e)`` (gravity and ``K q_e``), solved for the least-norm (τ, q_e) by
    Newton's method on the elastic coordinates (``∂bias/∂q_e ≈ [0; K]``).

    Raises:
        DynamicsError: no equilibrium was found (the residual reached is reported).
    """
    state = system.state_from_object(pose, q_guess=q_guess)
    equation = system.equation(state)
    rows = system.dim + system.n_modes
    rank = coupling.rank_revealing(equation.Ws, RANK_RTOL).rank
    if rank == rows and (hold_undeformed or system.n_modes == 0):
        return state, system.inverse_dynamics(state, np.zeros(system.dim), internal=internal)
    stiffness = np.zeros((rows, system.n_modes))
    stiffness[system.dim :] = system.object.stiffness
    qe = np.zeros(system.n_modes)
    residual = np.inf
    for _ in range(max_iter):
        # bias(q_e) ≈ bias_0 + [0; K] Δq_e: solve W_s τ − [0; K] q_e_new = bias − [0; K] q_e.
        matrix = np.hstack((equation.Ws, -stiffness))
        column_scale = 1.0 / np.linalg.norm(matrix, axis=0)
        scaled, *_ = np.linalg.lstsq(matrix * column_scale, equation.bias - stiffness @ qe, rcond=None)
        unknowns = scaled * column_scale
        tau, qe = unknowns[: system.n_actuated], unknowns[system.n_actuated :]
        state = system.state_from_object(pose, qe=qe, q_guess=state.q)
        equation = system.equation(state)
        residual = np.linalg.norm(equation.Ws @ tau - equation.bias) / max(np.linalg.norm(equation.bias), 1.0)
        if residual < tol:
            if internal is not None:
                tau = tau + system.internal_wrench_basis(state) @ internal
            return state, tau
    raise DynamicsError(f"{system.name}: no static equilibrium found at this pose (relative residual {residual:.3g})")


@dataclass(frozen=True)
class ObjectReference:
    """A desired object motion: ``pose(t)`` (4, 4), ``twist(t)`` and ``acceleration(t)`` (dim,)."""

    pose: Callable[[float], np.ndarray]
    twist: Callable[[float], np.ndarray]
    acceleration: Callable[[float], np.ndarray]


def smooth_step(t: float, duration: float) -> tuple[float, float, float]:
    """Quintic rest-to-rest profile s(t) on [0, duration] and its first two derivatives (s = 0 → 1)."""
    tau = min(max(t / duration, 0.0), 1.0)
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / duration
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration**2
    return s, ds, dds


def translation_reference(
    system: CooperativeSystem, start: np.ndarray, displacement: np.ndarray, duration: float
) -> ObjectReference:
    """Rest-to-rest translation of the object by ``displacement`` (3,) world, over ``duration`` seconds."""
    displacement = np.asarray(displacement, float)
    basis = system.basis

    def pose(t):
        result = start.copy()
        result[:3, 3] += smooth_step(t, duration)[0] * displacement
        return result

    def twist(t):
        return basis.T @ np.concatenate((smooth_step(t, duration)[1] * displacement, np.zeros(3)))

    def acceleration(t):
        return basis.T @ np.concatenate((smooth_step(t, duration)[2] * displacement, np.zeros(3)))

    return ObjectReference(pose, twist, acceleration)


def pose_error(system: CooperativeSystem, desired: np.ndarray, actual: np.ndarray) -> np.ndarray:
    """Object pose error (dim,): ``[p_d − p; log3(R_d Rᵀ)]`` on the motion basis (world axes)."""
    error = np.concatenate((desired[:3, 3] - actual[:3, 3], pin.log3(desired[:3, :3] @ actual[:3, :3].T)))
    return system.basis.T @ error


def computed_torque(
    system: CooperativeSystem,
    reference: ObjectReference,
    stiffness: float,
    damping: float,
    internal: np.ndarray | None = None,
    elastic_stiffness: float | None = None,
    elastic_damping: float | None = None,
) -> Callable[[float, State], np.ndarray]:
    """Computed-torque law through the inverse model.

    ``V̇_cmd = V̇_d + k_d (V_d − V) + k_p e``; rigid and articulated objects also get
    ``q̈_e,cmd = −k_pe q_e − k_de q̇_e`` (vibration suppression, articulated only). ``internal`` is F_int.
    """

    def tau_fn(t: float, state: State) -> np.ndarray:
        command = (
            reference.acceleration(t)
            + damping * (reference.twist(t) - state.twist)
            + stiffness * pose_error(system, reference.pose(t), state.pose)
        )
        ddqe = None
        if elastic_stiffness is not None:
            ddqe = -elastic_stiffness * state.qe - (elastic_damping or 0.0) * state.dqe
        return system.inverse_dynamics(state, command, ddqe, internal=internal)

    return tau_fn


def joint_tracking(
    system: CooperativeSystem,
    reference: ObjectReference,
    feedforward: np.ndarray,
    stiffness: np.ndarray | float,
    damping: np.ndarray | float,
    deflection: np.ndarray | None = None,
) -> Callable[[float, State], np.ndarray]:
    """PD on the actuated joints toward the arms' configuration for the desired object pose, plus constant torques.

    ``τ = τ_ff + K_p (q_d − q)_a + K_d (q̇_d − q̇)_a`` with q_d, q̇_d from closing the loops on the reference
    (object deformed by ``deflection`` q_e, e.g. its static sag). Used for the flexible case, whose elastic state
    the actuators cannot control.
    """
    dofs = system.actuated_dofs
    cache: dict[float, State] = {}

    def tau_fn(t: float, state: State) -> np.ndarray:
        key = round(t, 12)
        if key not in cache:
            if len(cache) > 4096:
                cache.clear()
            cache[key] = system.state_from_object(reference.pose(t), reference.twist(t), qe=deflection, q_guess=state.q)
        desired = cache[key]
        return feedforward + stiffness * (desired.q - state.q)[dofs] + damping * (desired.dq - state.dq)[dofs]

    return tau_fn
