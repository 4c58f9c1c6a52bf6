"""`CooperativeSystem`: n arms + one object + grasps, with the paper's direct and inverse models.

The system's state is the object's: its pose, twist and elastic coordinates. Each arm is non-redundant for its grasp
(``L_iᵀ J_i`` square), so the arms' joint positions and velocities follow from the object's state by closing the
loops (:meth:`CooperativeSystem.state_from_object`). The models are those of ``coopdyn.coupling`` (eqs. (14)–(31)).

Frames and shapes: twists ``[v_p; ω_p]`` of p's origin in world axes, projected on the system's motion basis
(dim = 3 planar ``[vx, vy, ωz]``, 6 spatial); ``q``, ``dq`` concatenate every arm's joint vector in arm order;
``tau`` concatenates every arm's actuated joint torques in arm order (a,).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from coopdyn import _compiled, coupling
from coopdyn._compiled import as_compiled
from coopdyn.arm import Arm, _check_conditioning, _pose_error, selection_matrix
from coopdyn.errors import DynamicsError, KinematicsError, ModelError, StateError
from coopdyn.objects import PLANAR_AXES, floating_frame_dynamics

#: Relative singular-value tolerance for the rank of W_s (classification, null spaces).
RANK_RTOL = 1e-9
#: Largest closure residual (m and rad) accepted by the dynamic models; velocity closure is held to the same
#: tolerance relative to the state's velocities (m/s, rad/s).
CLOSURE_TOL = 1e-6
#: Largest magnitude accepted in any runtime vector (SI units): beyond it the products of the model overflow.
MAX_MAGNITUDE = 1e12
#: Largest 2-norm condition number of an arm's grasp Jacobian L_iᵀ J_i the models accept.
MAX_JACOBIAN_CONDITION = 1e9
_NO_TORQUES = np.empty(0)  # _check_state without torques (writable: see as_compiled)


@dataclass(frozen=True)
class State:
    """A closed, consistent state of the cooperative system.

    Attributes:
        q, dq: (nq,) all arms' joint positions and velocities, concatenated in arm order.
        pose: (4, 4) world pose of the object frame p.
        twist: (dim,) ``[v_p; ω_p]`` of p's origin, world axes, on the motion basis.
        qe, dqe: (N,) elastic coordinates and their rates.
    """

    q: np.ndarray
    dq: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    qe: np.ndarray
    dqe: np.ndarray


@dataclass(frozen=True)
class InitialSpec:
    """The initial condition a system file describes: object pose (4×4), twist (dim,), qe, dqe (N,), IK seeds."""

    pose: np.ndarray
    twist: np.ndarray | None = None
    qe: np.ndarray | None = None
    dqe: np.ndarray | None = None
    q_guess: Sequence[np.ndarray] | None = None


@dataclass(frozen=True)
class Classification:
    """What :meth:`CooperativeSystem.classification` reports about W_s ((dim + N) × a).

    ``kind`` is ``"rigid"`` (N = 0), ``"flexible"`` (rank < dim + N: some elastic motion cannot be controlled) or
    ``"articulated"`` (full rank: every rigid and elastic acceleration can be imposed). ``redundancy = a − rank``
    is the number of internal-wrench directions.
    """

    kind: str
    rows: int
    cols: int
    rank: int
    redundancy: int
    rtol: float = RANK_RTOL
    singular_values: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __str__(self) -> str:
        return (
            f"{self.kind}: W_s is {self.rows}x{self.cols}, rank {self.rank} (rtol {self.rtol:g}), "
            f"redundancy {self.redundancy}"
        )


@dataclass(frozen=True)
class Solution:
    """Everything one model evaluation gives: accelerations, torques, grasp wrenches and joint accelerations.

    Attributes:
        dtwist: (dim,) object acceleration V̇_p; ddqe: (N,) elastic accelerations.
        tau: (a,) actuated torques.
        wrenches: per arm, the wrench it applies on the object along its selected directions (c_i,), world axes
            at the grasp point (eq. (13)).
        ddq: (nq,) all arms' joint accelerations.
    """

    dtwist: np.ndarray
    ddqe: np.ndarray
    tau: np.ndarray
    wrenches: list[np.ndarray]
    ddq: np.ndarray


class CooperativeSystem:
    """n ≥ 2 serial arms holding one object (rigid, beam or articulated).

    Args:
        arms: the arms (:class:`coopdyn.Arm`), each non-redundant for its grasp selection.
        object (RigidObject | BeamObject | ArticulatedObject): the object held (its frame p).
        grasps: per arm, the 4×4 pose of its grasp frame in p (undeformed object).
        selections: per arm, ``"weld"``, ``"planar"``, ``"point"`` or a 6 × c_i matrix L_i (world axes).
        gravity: (3,) world gravity.
        motion: ``"planar"`` (x–y plane, dim 3) or ``"spatial"`` (dim 6).
        initial: the initial condition (see :meth:`initial_state`).
        name: a label; source: the file it was loaded from, if any.
        grasp_parts: per arm, the part (1 or 2) of an articulated object it holds, or None to find it by containment.
    """

    def __init__(
        self,
        arms: Sequence[Arm],
        object,
        grasps: Sequence[np.ndarray],
        selections: Sequence,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        motion: str = "spatial",
        initial: InitialSpec | None = None,
        name: str | None = None,
        source: Path | None = None,
        grasp_parts: Sequence[int | None] | None = None,
    ) -> None:
        self.name = name or "cooperative system"
        self.source = source
        if len(arms) < 2:
            raise ModelError(f"{self.name}: a cooperative system needs at least 2 arms, got {len(arms)}")
        if not (len(grasps) == len(selections) == len(arms)):
            raise ModelError(f"{self.name}: {len(arms)} arms but {len(grasps)} grasps and {len(selections)} selections")
        if motion not in ("planar", "spatial"):
            raise ModelError(f"{self.name}: motion must be 'planar' or 'spatial', got {motion!r}")
        self.arms = list(arms)
        self.object = object
        self.motion = motion
        self.basis = coupling.motion_basis(motion)
        self.dim = self.basis.shape[1]
        self.gravity = _finite_vector("gravity", gravity, 3)
        for arm in self.arms:
            arm.set_gravity(self.gravity)
        self.grasps = [_rigid_transform(f"grasps[{i}]", g) for i, g in enumerate(grasps)]
        # validated once (orthonormal (6, c_i) columns); the hot path uses them as they are.
        self.selections = [
            selection_matrix(s) if isinstance(s, str) else selection_matrix(np.asarray(s, float)) for s in selections
        ]
        self.n_modes = int(object.n_modes)
        self._grasp_parts = {i: part for i, part in enumerate(grasp_parts or ()) if part is not None}
        self.grasp_modes = [self._modes_at_grasp(i) for i in range(len(self.arms))]
        self._check_non_redundant()
        # Constant grasp data, stacked over the grasps for the hot path (coopdyn.coupling works on stacks).
        self._grasp_points = np.array([grasp[:3, 3] for grasp in self.grasps])
        self._grasp_mode_stack = np.array(self.grasp_modes).reshape(len(self.arms), 6, self.n_modes)
        self._selection = coupling.block_diagonal_selection(self.selections)
        # eq. (8) on the motion basis: B's columns are unit vectors, so Tᵀ M T selects rows and columns exactly.
        rigid_axes = PLANAR_AXES if motion == "planar" else tuple(range(6))
        self._object_rows = np.array([*rigid_axes, *range(6, 6 + self.n_modes)])
        self._grasp_frames = np.array(self.grasps)
        offsets = np.cumsum([0] + [arm.nv for arm in self.arms])
        self._offsets = offsets.astype(np.int64)
        self._joint_slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(offsets)]
        counts = np.cumsum([0] + [len(arm.actuated) for arm in self.arms])
        self._tau_slices = [slice(int(a), int(b)) for a, b in itertools.pairwise(counts)]
        self.n_actuated = int(counts[-1])
        self.nq = int(offsets[-1])
        #: indices into q (nq,) of the actuated joints, in the order of tau.
        self.actuated_dofs = np.concatenate(
            [sl.start + np.asarray(arm.actuated, int) for sl, arm in zip(self._joint_slices, self.arms, strict=True)]
        )
        self.initial = initial
        self._classification: Classification | None = None
        self._state_shapes = ((self.nq,), (self.nq,), (self.dim,), (self.n_modes,), (self.n_modes,), (4, 4))
        # The compiled pass's constant arguments, as_compiled: one numba specialisation serves every system
        # (layout and read-only flags are part of a compiled function's signature).
        obj = self.object
        self._constants = (
            obj.invariants.kernel_arrays,  # already in that form
            *(as_compiled(a) for a in (obj.stiffness, obj.damping, self.gravity)),
            as_compiled(self._object_rows, np.dtype(np.int64)),
            *(as_compiled(a) for a in (self._grasp_points, self._grasp_mode_stack, self.basis, self._selection)),
            *(as_compiled(a, np.dtype(np.int64)) for a in (self._offsets, self.actuated_dofs)),
            as_compiled(self._grasp_frames),
        )

    # ------------------------------------------------------------------ construction checks
    def _modes_at_grasp(self, index: int) -> np.ndarray:
        point = self.grasps[index][:3, 3]
        part = self._grasp_parts.get(index)
        try:
            modes = self.object.modes_at(point) if part is None else self.object.modes_at(point, part=part)
        except ModelError as error:
            raise ModelError(f"{self.name}: grasp of arm {index + 1} ({self.arms[index].name}): {error}") from None
        return np.asarray(modes, float).reshape(6, self.n_modes)

    def _check_non_redundant(self) -> None:
        for arm, selection in zip(self.arms, self.selections, strict=True):
            if selection.shape[1] != arm.nv:
                raise ModelError(
                    f"{self.name}: arm {arm.name!r} ({arm.urdf_path}) has {arm.nv} joints but its grasp constrains "
                    f"{selection.shape[1]} directions; the cooperative model needs non-redundant arms "
                    f"(L_iᵀ J_i square), as in the paper"
                )

    # ------------------------------------------------------------------ states
    def initial_state(self) -> State:
        """The closed, consistent state the system file describes (at rest unless it says otherwise)."""
        if self.initial is None:
            raise StateError(f"{self.name}: no initial condition was given; use state_from_object(pose, ...)")
        spec = self.initial
        return self.state_from_object(spec.pose, spec.twist, spec.qe, spec.dqe, spec.q_guess)

    def state_from_object(
        self,
        pose: np.ndarray,
        twist: np.ndarray | None = None,
        qe: np.ndarray | None = None,
        dqe: np.ndarray | None = None,
        q_guess: np.ndarray | Sequence[np.ndarray] | None = None,
    ) -> State:
        """Close the loops for an object state: inverse kinematics of every arm, joint velocities from eq. (14).

        Args:
            pose: (4, 4) world pose of frame p.
            twist: (dim,) object twist (default zero). qe, dqe: (N,) (default zero).
            q_guess: IK seeds, (nq,) concatenated or one (m_i,) per arm; defaults to the initial spec's seeds.
        Raises:
            KinematicsError: an arm cannot reach its grasp (names the arm and the residual reached).
        """
        pose = self._check_pose("pose", pose)
        twist = self._vector("twist", twist, self.dim)
        qe = self._vector("qe", qe, self.n_modes)
        dqe = self._vector("dqe", dqe, self.n_modes)
        return self._close(pose, twist, qe, dqe, self._seeds(q_guess))[0]

    def _close(
        self, pose: np.ndarray, twist: np.ndarray, qe: np.ndarray, dqe: np.ndarray, seeds: Sequence[np.ndarray]
    ) -> tuple[State, float]:
        """:meth:`state_from_object` for checked inputs; also returns the closure residual the inverse kinematics
        reached (:meth:`closure_residual` at the state). The joint velocities are ``q̇ = J_L⁻¹ G_L ν`` (eq. (14)),
        with J_L from the inverse kinematics."""
        grasps = self._grasp_kinematics(pose[:3, :3], (self.basis @ twist)[3:], qe, dqe)
        grasp_jacobian = np.zeros((self.nq, self.nq))
        q = np.empty(self.nq)
        residual = 0.0
        for i, (arm, sl, selection) in enumerate(zip(self.arms, self._joint_slices, self.selections, strict=True)):
            q[sl], jacobian, arm_residual = arm._inverse_kinematics(self.grasp_target(i, pose, qe), seeds[i], selection)
            grasp_jacobian[sl, sl] = selection.T @ jacobian
            residual = max(residual, arm_residual)
        inverse = self._grasp_jacobian_inverse(grasp_jacobian)
        grasp_map = self._selection.T @ grasps.grasp_maps.reshape(-1, self.dim + self.n_modes)
        dq = inverse @ (grasp_map @ np.concatenate((twist, dqe)))
        return State(q, dq, pose, twist, qe, dqe), residual

    def _grasp_kinematics(
        self, rotation: np.ndarray, omega: np.ndarray, qe: np.ndarray, dqe: np.ndarray
    ) -> coupling.GraspKinematics:
        """:func:`coopdyn.coupling.grasp_kinematics` of all grasps for p's rotation (3, 3) and ω (3,), world."""
        return coupling.grasp_kinematics(
            rotation, omega, self._grasp_points, self._grasp_mode_stack, qe, dqe, self.basis
        )

    def _grasp_jacobian_inverse(self, grasp_jacobian: np.ndarray) -> np.ndarray:
        """``J_L⁻¹`` (nq, nq) of the block-diagonal grasp Jacobian; :class:`KinematicsError` naming the arm when a
        block's 2-norm condition number exceeds ``MAX_JACOBIAN_CONDITION``.

        One LU inverse for all arms (block-diagonal in, block-diagonal out: partial pivoting stays in each block).
        Its conditioning is bounded by the Frobenius norms, ``κ₂(J_Li) <= ‖J_L‖_F ‖J_L⁻¹‖_F`` for every block; only
        when that bound exceeds the limit is each block's exact κ₂ computed (:meth:`_check_grasp_jacobians`), so the
        decision is exact. :func:`coopdyn.coupling.equation_arrays` makes the same decision the same way.
        """
        try:
            inverse = np.linalg.inv(grasp_jacobian)
            bound = math.sqrt(np.vdot(grasp_jacobian, grasp_jacobian) * np.vdot(inverse, inverse))
        except np.linalg.LinAlgError:
            inverse, bound = None, math.inf
        if not bound <= MAX_JACOBIAN_CONDITION:
            self._check_grasp_jacobians(grasp_jacobian)
        if inverse is None:  # pragma: no cover - an exactly singular LU has an infinite condition number
            raise KinematicsError(f"{self.name}: the grasp Jacobians are singular at this configuration")
        return inverse

    def _check_grasp_jacobians(self, grasp_jacobian: np.ndarray) -> None:
        """:class:`KinematicsError` naming the arm (and its URDF) whose block ``L_iᵀ J_i`` of ``grasp_jacobian``
        (nq, nq) has a 2-norm condition number above ``MAX_JACOBIAN_CONDITION``."""
        for arm, sl in zip(self.arms, self._joint_slices, strict=True):
            try:
                _check_conditioning(grasp_jacobian[sl, sl], arm.name, MAX_JACOBIAN_CONDITION)
            except KinematicsError as error:
                raise KinematicsError(f"{self.name}: {error} ({arm.urdf_path})") from None

    def grasp_target(self, index: int, pose: np.ndarray, qe: np.ndarray) -> np.ndarray:
        """World pose (4, 4) the grasp frame of arm ``index`` must reach: the deformed material frame at the grasp.

        Position ``p + R (u_i + Φ_d q_e)``; orientation ``R exp(Φ_r q_e) R_Gi`` (small elastic rotation).
        """
        displacement = self.grasp_modes[index] @ qe
        local = self.grasps[index].copy()
        local[:3, 3] += displacement[:3]
        local[:3, :3] = pin.exp3(displacement[3:]) @ local[:3, :3]
        return pose @ local

    def closure_residual(self, state: State) -> float:
        """Largest loop-closure error over the arms (m and rad, on each grasp's selected directions); 0 when closed."""
        poses = [arm.forward_kinematics(q) for arm, q in zip(self.arms, self.split_joints(state.q), strict=True)]
        return self._closure_residual(state, poses)

    def _closure_residual(self, state: State, poses: Sequence[np.ndarray]) -> float:
        """:meth:`closure_residual` from the arms' grasp-frame world poses (4, 4) at ``state.q``."""
        worst = 0.0
        for i, (pose, selection) in enumerate(zip(poses, self.selections, strict=True)):
            error = selection.T @ _pose_error(pose, self.grasp_target(i, state.pose, state.qe))[0]
            worst = max(worst, float(np.abs(error).max()))
        return worst

    def split_joints(self, q: np.ndarray) -> list[np.ndarray]:
        """Split a concatenated joint vector (nq,) into one vector per arm."""
        return [q[sl] for sl in self._joint_slices]

    def split_torques(self, tau: np.ndarray) -> list[np.ndarray]:
        """Split the actuated torques (a,) into one vector per arm (a_i,)."""
        return [tau[sl] for sl in self._tau_slices]

    def full_torques(self, tau: np.ndarray) -> np.ndarray:
        """Joint torques (nq,) with zeros at passive joints, from the actuated ones (a,)."""
        full = np.zeros(self.nq)
        full[self.actuated_dofs] = tau
        return full

    # ------------------------------------------------------------------ the models
    def equation(self, state: State, check: bool = True) -> coupling.SystemEquation:
        """Eq. (24) at ``state``: ``Ws τ = mass ν̇ + bias`` (see :class:`coopdyn.coupling.SystemEquation`).

        ``check`` validates the state's arrays and that its loops are closed, at position and velocity level
        (residuals at most ``CLOSURE_TOL``, from the same Pinocchio pass as the model).
        """
        if check:
            self._check_state(state)
        return self._equation(state, check)

    def _closed_equation(
        self, pose: np.ndarray, twist: np.ndarray, qe: np.ndarray, dqe: np.ndarray, q_guess: np.ndarray
    ) -> tuple[State, coupling.SystemEquation, float]:
        """Close the loops and build eq. (24) (the simulation's right-hand side), for checked inputs: ``pose``
        (4, 4), ``twist`` (dim,), ``qe``, ``dqe`` (N,), ``q_guess`` (nq,) IK seeds. Also returns the closure
        residual reached."""
        state, residual = self._close(pose, twist, qe, dqe, self.split_joints(q_guess))
        return state, self._equation(state, check=False), residual

    def _equation(self, state: State, check: bool) -> coupling.SystemEquation:
        """Eq. (24) at ``state``: each arm's Pinocchio pass, then one compiled pass
        (:func:`coopdyn.coupling.equation_arrays`); ``check``: refuse a state whose loops are not closed. Errors
        name the arm (singular grasp Jacobian) or the state."""
        arguments = self._compiled_arguments(state, check)
        try:
            terms, checks, bound = coupling.equation_arrays(*arguments)
        except np.linalg.LinAlgError:  # J_L singular: name the arm
            self._refuse(state, check)
            raise  # pragma: no cover - a singular block has an infinite condition number
        if check:
            self._check_closure(state, *checks)
        if not bound <= MAX_JACOBIAN_CONDITION:
            self._check_grasp_jacobians(terms[8])
        return coupling.SystemEquation(*terms, self.actuated_dofs, self.dim)

    def _direct(self, state: State, tau: np.ndarray) -> np.ndarray:
        """ν̇ (n,) of the direct model at a checked ``state`` for checked torques ``tau`` (a,), in one compiled pass
        (:func:`coopdyn.coupling.direct_arrays`) that hands back ν̇ alone; any doubt (closure estimate, conditioning
        bound, inertia, finiteness) is settled by :meth:`equation`'s exact checks and messages."""
        arguments = self._compiled_arguments(state, True)
        try:
            dnu, closed, bound, status = coupling.direct_arrays(tau, CLOSURE_TOL, *arguments)
        except np.linalg.LinAlgError:  # J_L singular: name the arm
            self._refuse(state, True)
            raise  # pragma: no cover - a singular block has an infinite condition number
        if not (closed and bound <= MAX_JACOBIAN_CONDITION):
            self._equation(state, check=True)  # raises with the arm's or the state's name, or passes
        if status == 1:
            raise DynamicsError(f"{self.name}: {coupling._NOT_POSITIVE}")
        return self._finite(dnu, "acceleration") if status else dnu

    def _refuse(self, state: State, check: bool) -> None:
        """Raise the error that explains a singular J_L at ``state``: loops not closed (``check``), else the arm."""
        if check:
            n_arms = len(self.arms)
            self._check_closure(state, np.full(n_arms, np.inf), np.zeros(n_arms), np.zeros(n_arms))
        self._check_grasp_jacobians(self._world_grasp_jacobian(state))

    def _compiled_arguments(self, state: State, check: bool) -> tuple:
        """The arguments of :func:`coopdyn.coupling.equation_arrays` at ``state``: the system's constants, the
        state's arrays, the arms' Pinocchio passes (:meth:`_equation_inputs`) and ``check``."""
        state_arrays, arm_arrays = self._equation_inputs(state)
        return (*self._constants, *state_arrays, *arm_arrays, check)

    def _equation_inputs(self, state: State) -> tuple[tuple, tuple]:
        """The per-call arguments of :func:`coopdyn.coupling.equation_arrays` at ``state``: the state's arrays
        ``(pose, twist, qe, dqe, dq)``, and each arm's Pinocchio pass (:meth:`coopdyn.Arm._joint_space`) as tuples
        over the arms ``(A_i, c_i, J̇_i q̇_i, J_i, grasp poses, bases)``."""
        passes = [
            arm._joint_space(state.q[sl], state.dq[sl]) for arm, sl in zip(self.arms, self._joint_slices, strict=True)
        ]
        inertias, biases, drifts, jacobians, poses = zip(*passes, strict=True)
        # A_i is symmetric, and its transpose C-ordered like every other array here: one compiled signature.
        inertias = tuple(inertia.T for inertia in inertias)
        bases = tuple(arm._base for arm in self.arms)  # read per call: an arm's base may be moved after construction
        state_arrays = tuple(as_compiled(a) for a in (state.pose, state.twist, state.qe, state.dqe, state.dq))
        return state_arrays, (inertias, biases, drifts, jacobians, poses, bases)

    def _world_grasp_jacobian(self, state: State) -> np.ndarray:
        """``J_L = blockdiag(L_iᵀ J_i)`` (nq, nq), world axes, from each arm's :meth:`coopdyn.Arm.terms`."""
        grasp_jacobian = np.zeros((self.nq, self.nq))
        for arm, sl, selection in zip(self.arms, self._joint_slices, self.selections, strict=True):
            grasp_jacobian[sl, sl] = selection.T @ arm._terms(state.q[sl], state.dq[sl]).J
        return grasp_jacobian

    def _check_closure(self, state: State, closure: np.ndarray, mismatch: np.ndarray, scale: np.ndarray) -> None:
        """Refuse ``state`` unless its loops are closed: the grasp frames' poses at ``state.q`` reach the object's
        deformed grasp frames (``CLOSURE_TOL``), and eq. (14) holds: every arm's selected grasp twist
        ``L_iᵀ J_i q̇_i`` equals the object's ``L_iᵀ G_i ν`` within ``CLOSURE_TOL`` relative to it.

        ``closure``, ``mismatch``, ``scale`` (n_arms,) are :func:`coopdyn.coupling.equation_arrays`' ``checks``;
        a pose estimate above the tolerance is decided by the exact :meth:`closure_residual` (Pinocchio's log3)."""
        if not closure.max() <= CLOSURE_TOL:
            residual = self.closure_residual(state)
            if not residual <= CLOSURE_TOL:
                raise StateError(
                    f"{self.name}: the state's loops are not closed (closure residual {residual:.3g} > "
                    f"{CLOSURE_TOL:g}); build states with state_from_object()"
                )
        for arm, residual, magnitude in zip(self.arms, mismatch.tolist(), scale.tolist(), strict=True):
            if not residual <= CLOSURE_TOL * (1.0 + magnitude):
                raise StateError(
                    f"{self.name}: arm {arm.name!r}: the state's joint velocities do not match the object's twist "
                    f"(eq. (14) residual {residual:.3g}); build states with state_from_object()"
                )

    def Ws(self, state: State) -> np.ndarray:
        """System Jacobian W_s ((dim + N) × a) of eqs. (19)–(20) at ``state``."""
        return self.equation(state).Ws

    def classification(self, state: State | None = None) -> Classification:
        """Classify the object from the rank of W_s at ``state`` (default: the initial state)."""
        if state is None and self._classification is not None:
            return self._classification
        ws = self.Ws(self.initial_state() if state is None else state)
        singular = np.linalg.svd(ws, compute_uv=False)
        rank = int(np.sum(singular > RANK_RTOL * singular[0])) if singular.size and singular[0] > 0 else 0
        rows, cols = ws.shape
        if self.n_modes == 0:
            kind = "rigid"
        elif rank < rows:
            kind = "flexible"
        else:
            kind = "articulated"
        result = Classification(kind, rows, cols, rank, cols - rank, RANK_RTOL, singular)
        if state is None:
            self._classification = result
        return result

    def classify(self, state: State | None = None) -> str:
        """``"rigid"``, ``"flexible"`` or ``"articulated"`` (see :meth:`classification`)."""
        return self.classification(state).kind

    def internal_wrench_basis(self, state: State) -> np.ndarray:
        """Λ (a × r): columns span the null space of W_s (r = a − rank), in physical units.

        Torques ``Λ F_int`` change no object or elastic acceleration; they add internal grasp wrenches only. The
        basis is scaled so that ``F_int`` (r,) is the internal wrench arm 1 applies at its grasp (its first r
        selected components, world axes), the other arms balancing it. When that block is singular the basis is
        orthonormal instead.
        """
        return self._internal_basis(self.equation(state))

    def _internal_basis(self, equation: coupling.SystemEquation) -> np.ndarray:
        basis = coupling.rank_revealing(equation.Ws, RANK_RTOL).null_space()
        r = basis.shape[1]
        if r == 0:
            return basis
        # The wrenches the basis creates at the grasps, arm by arm: arm 1's rows first, further arms' rows only
        # when arm 1 has fewer selected directions than r.
        rows = (equation.actuated_map @ basis)[:r]
        if np.linalg.cond(rows) < 1e8:
            return basis @ np.linalg.inv(rows)
        return basis

    def direct_dynamics(self, state: State, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Direct model: object acceleration V̇_p (dim,) and elastic accelerations q̈_e (N,) from torques (a,)."""
        dnu = self._direct(state, self._check_state(state, tau))
        return dnu[: self.dim], dnu[self.dim :]

    def direct_dynamics_batch(self, states, taus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`direct_dynamics` over T samples in one call (offline work on a whole trajectory).

        Args:
            states: T closed states: a sequence of :class:`State`, or a trajectory-like object whose ``q``, ``dq``
                (T, nq), ``pose`` (T, 4, 4), ``twist`` (T, dim), ``qe``, ``dqe`` (T, N) are stacked samples (e.g. a
                :class:`coopdyn.simulate.Trajectory`).
            taus: (T, a) actuated torques, one row per sample.
        Returns:
            dtwist (T, dim) and ddqe (T, N), row k equal to ``direct_dynamics(states[k], taus[k])``.
        """
        samples = self._samples(states)
        taus = self._rows("taus", taus, len(samples), self.n_actuated)
        results = [self.direct_dynamics(state, tau) for state, tau in zip(samples, taus, strict=True)]
        return self._stack([r[0] for r in results], self.dim), self._stack([r[1] for r in results], self.n_modes)

    def inverse_dynamics_batch(
        self,
        states,
        dtwists: np.ndarray,
        ddqe: np.ndarray | None = None,
        internal: np.ndarray | None = None,
    ) -> np.ndarray:
        """:meth:`inverse_dynamics` over T samples in one call: torques (T, a).

        Args:
            states: T closed states (see :meth:`direct_dynamics_batch`).
            dtwists: (T, dim) desired object accelerations.
            ddqe: (T, N) desired elastic accelerations (rigid / articulated objects), or None.
            internal: (T, r) internal wrenches F_int, or None.
        Returns:
            (T, a), row k equal to ``inverse_dynamics(states[k], dtwists[k], ddqe[k], internal[k])``.
        """
        samples = self._samples(states)
        count = len(samples)
        dtwists = self._rows("dtwists", dtwists, count, self.dim)
        ddqe = [None] * count if ddqe is None else self._rows("ddqe", ddqe, count, self.n_modes)
        internal = [None] * count if internal is None else self._rows("internal", internal, count, None)
        torques = [
            self.inverse_dynamics(state, *args) for state, *args in zip(samples, dtwists, ddqe, internal, strict=True)
        ]
        return self._stack(torques, self.n_actuated)

    def _samples(self, states) -> list[State]:
        if all(hasattr(states, name) for name in ("q", "dq", "pose", "twist", "qe", "dqe")):
            arrays = [np.asarray(getattr(states, name), float) for name in ("q", "dq", "pose", "twist", "qe", "dqe")]
            if arrays[2].ndim != 3 or len({len(a) for a in arrays}) != 1:
                raise StateError(
                    f"{self.name}: a trajectory needs stacked samples (q (T, nq), pose (T, 4, 4), ...), got shapes "
                    f"{[a.shape for a in arrays]}"
                )
            return [State(*sample) for sample in zip(*arrays, strict=True)]
        samples = list(states)
        for k, state in enumerate(samples):
            if not isinstance(state, State):
                raise StateError(f"{self.name}: states[{k}] is a {type(state).__name__}, expected a coopdyn State")
        return samples

    def _rows(self, label: str, values, count: int, width: int | None) -> np.ndarray:
        array = np.asarray(values, dtype=float)
        if array.ndim == 1 and width == 0:
            array = array.reshape(count, 0)
        if array.ndim != 2 or array.shape[0] != count or (width is not None and array.shape[1] != width):
            expected = f"({count}, {width if width is not None else 'r'})"
            raise StateError(f"{self.name}: {label} must have shape {expected} (one row per state), got {array.shape}")
        return array

    @staticmethod
    def _stack(rows: list[np.ndarray], width: int) -> np.ndarray:
        return np.array(rows, dtype=float).reshape(len(rows), width)

    def reduced_rigid_model(self, state: State) -> coupling.ReducedRigidModel:
        """The paper's two-step form (eqs. (27)–(31)) at ``state``: A, J_sys^{-T}, c and eq. (27)."""
        return coupling.reduced_rigid_model(self.equation(state))

    def inverse_dynamics(
        self,
        state: State,
        dtwist: np.ndarray,
        ddqe: np.ndarray | None = None,
        internal: np.ndarray | None = None,
    ) -> np.ndarray:
        """Inverse model: actuated torques (a,) for a desired object acceleration.

        - rigid / articulated (rank W_s = dim + N): ``τ = W_s⁺ (mass ν̇ + bias) + Λ F_int`` (eq. (26)); ``ddqe``
          defaults to zero (articulated: vibration suppression).
        - flexible (rank W_s < dim + N): only V̇_p can be imposed; ``τ = J_sys⁺ (A V̇_p + c) + Λ F_int`` (eq. (28))
          and q̈_e then follows from eq. (27). Passing ``ddqe`` raises :class:`DynamicsError`.

        ``internal`` (r,) is F_int in the basis of :meth:`internal_wrench_basis`.
        """
        return self._inverse(state, dtwist, ddqe, internal)[1]

    def inverse_solution(
        self,
        state: State,
        dtwist: np.ndarray,
        ddqe: np.ndarray | None = None,
        internal: np.ndarray | None = None,
    ) -> Solution:
        """:meth:`inverse_dynamics` with everything it implies: q̈_e, grasp wrenches and joint accelerations."""
        equation, tau, dnu = self._inverse(state, dtwist, ddqe, internal)
        return self._solution(equation, tau, dnu)

    def _inverse(
        self, state: State, dtwist: np.ndarray, ddqe: np.ndarray | None, internal: np.ndarray | None
    ) -> tuple[coupling.SystemEquation, np.ndarray, np.ndarray]:
        """The inverse model: eq. (24) at ``state``, the torques τ (a,) and ``ν̇ = [V̇_p; q̈_e]`` (dim + N,)."""
        dtwist = self._vector("dtwist", dtwist, self.dim, default=False)
        equation = self.equation(state)
        rows = self.dim + self.n_modes
        # rank W_s <= a: with fewer actuators than rows the object is flexible, no SVD needed to tell.
        ws = coupling.rank_revealing(equation.Ws, RANK_RTOL) if self.n_actuated >= rows else None
        rank = ws.rank if ws is not None else self.n_actuated
        if rank == rows:
            ddqe = self._vector("ddqe", ddqe, self.n_modes)
            dnu = np.concatenate((dtwist, ddqe))
            tau = ws.solve(equation.mass @ dnu + equation.bias)  # eq. (26), W_s⁺
        else:
            if ddqe is not None and self.n_modes:
                raise DynamicsError(
                    f"{self.name}: the object is flexible (W_s is {rows}x{self.n_actuated}, rank "
                    f"{rank if self.n_actuated >= rows else f'<= {rank}'} < {rows}): its elastic accelerations "
                    f"cannot be imposed; only the {self.dim} components of the object acceleration can, q̈_e then "
                    f"follows from eq. (27)"
                )
            reduced = coupling.reduced_rigid_model(equation)
            jsys = coupling.rank_revealing(reduced.J_sys_inv_T, RANK_RTOL)
            if jsys.rank < self.dim:
                raise DynamicsError(
                    f"{self.name}: J_sys^{{-T}} has rank {jsys.rank} < {self.dim}: the {self.n_actuated} actuated "
                    f"joints cannot impose an arbitrary object acceleration; only a {jsys.rank}-dimensional "
                    f"subspace is achievable"
                )
            tau = jsys.solve(reduced.A @ dtwist + reduced.c)  # eq. (28), J_sys⁺
            # One step of iterative refinement against the one-shot direct model: the stiff modes make eq. (24)
            # ill-conditioned (cond ~1e9), and this keeps direct(inverse(x)) == x at rounding level.
            miss = dtwist - coupling.solve_direct(equation, tau)[: self.dim]
            tau = tau + jsys.solve(reduced.A @ miss)
            ddqe = reduced.elastic_accelerations(tau, dtwist)
            dnu = np.concatenate((dtwist, ddqe))
        if internal is not None:
            basis = self._internal_basis(equation)
            internal = self._vector("internal", internal, basis.shape[1], default=False)
            tau = tau + basis @ internal
        return equation, self._finite(tau, "tau"), dnu

    def direct_solution(self, state: State, tau: np.ndarray) -> Solution:
        """:meth:`direct_dynamics` with grasp wrenches and joint accelerations."""
        tau = self._vector("tau", tau, self.n_actuated, default=False)
        return self._direct_solution(self.equation(state), tau)

    def _direct_solution(self, equation: coupling.SystemEquation, tau: np.ndarray) -> Solution:
        """:meth:`direct_solution` from eq. (24) and checked torques ``tau`` (a,)."""
        dnu = coupling.solve_direct(equation, tau)
        return self._solution(equation, tau, self._finite(dnu, "acceleration"))

    def _solution(self, equation: coupling.SystemEquation, tau: np.ndarray, dnu: np.ndarray) -> Solution:
        wrenches = equation.grasp_wrenches(tau, dnu)
        return Solution(
            dnu[: self.dim],
            dnu[self.dim :],
            tau,
            [wrenches[sl] for sl in self._joint_slices],  # c_i = m_i: the wrench rows follow the joints
            equation.joint_accelerations(dnu),
        )

    def grasp_wrenches(
        self, state: State, tau: np.ndarray, dtwist: np.ndarray, ddqe: np.ndarray | None = None
    ) -> list[np.ndarray]:
        """Eq. (13): the wrench each arm applies on the object (c_i,), world axes at its grasp point."""
        tau = self._vector("tau", tau, self.n_actuated, default=False)
        dnu = np.concatenate(
            (
                self._vector("dtwist", dtwist, self.dim, default=False),
                self._vector("ddqe", ddqe, self.n_modes),
            )
        )
        wrenches = self.equation(state).grasp_wrenches(tau, dnu)
        return [wrenches[sl] for sl in self._joint_slices]

    def joint_accelerations(self, state: State, dtwist: np.ndarray, ddqe: np.ndarray | None = None) -> np.ndarray:
        """All arms' joint accelerations (nq,) implied by an object acceleration, from eq. (15)."""
        dnu = np.concatenate(
            (
                self._vector("dtwist", dtwist, self.dim, default=False),
                self._vector("ddqe", ddqe, self.n_modes),
            )
        )
        return self.equation(state).joint_accelerations(dnu)

    # ------------------------------------------------------------------ energy
    def energy(self, state: State) -> dict[str, float]:
        """Kinetic, gravitational and elastic energy (J) of arms and object; ``total`` is their sum.

        Potential energies are relative to each arm's root height and to p's origin at the world origin.
        """
        obj, rows = self.object, self._object_rows
        mass, _ = floating_frame_dynamics(
            obj.invariants,
            state.pose[:3, :3],
            (self.basis @ state.twist)[3:],
            state.qe,
            state.dqe,
            self.gravity,
            obj.stiffness,
            obj.damping,
        )
        return self._energy(state, mass[np.ix_(rows, rows)])

    def _energy(self, state: State, object_mass: np.ndarray) -> dict[str, float]:
        """:meth:`energy` given the object's inertia of eq. (8) on the motion basis (n, n), e.g. the one
        :class:`coopdyn.coupling.SystemEquation` holds at ``state``."""
        arm_kinetic = arm_potential = 0.0
        for arm, q, dq in zip(self.arms, self.split_joints(state.q), self.split_joints(state.dq), strict=True):
            arm_kinetic += pin.computeKineticEnergy(arm.model, arm.data, q, dq)
            arm_potential += pin.computePotentialEnergy(arm.model, arm.data, q)
        rotation, position = state.pose[:3, :3], state.pose[:3, 3]
        nu = np.concatenate((state.twist, state.dqe))
        invariants = self.object.invariants
        # Σ m_k ρ_k = s0 + S1 q_e: the deformed centre of mass, frame p.
        centre_of_mass = position + rotation @ (invariants.s0 + invariants.S1 @ state.qe) / invariants.m
        object_kinetic = 0.5 * nu @ object_mass @ nu
        object_potential = -invariants.m * self.gravity @ centre_of_mass
        elastic = 0.5 * state.qe @ self.object.stiffness @ state.qe
        parts = {
            "arm_kinetic": float(arm_kinetic),
            "arm_potential": float(arm_potential),
            "object_kinetic": float(object_kinetic),
            "object_potential": float(object_potential),
            "elastic": float(elastic),
        }
        parts["total"] = float(sum(parts.values()))
        return parts

    # ------------------------------------------------------------------ input checks
    def _check_state(self, state: State, tau=None) -> np.ndarray:
        """Shapes, finiteness and the pose of ``state`` (its closure is checked by :meth:`equation`), and of actuated
        torques ``tau`` (a,) if given; returns them checked (empty without)."""
        if not isinstance(state, State):
            raise StateError(f"{self.name}: expected a coopdyn State, got {type(state).__name__}")
        vectors = (
            ("q", state.q, self.nq),
            ("dq", state.dq, self.nq),
            ("twist", state.twist, self.dim),
            ("qe", state.qe, self.n_modes),
            ("dqe", state.dqe, self.n_modes),
        )
        torques = _NO_TORQUES if tau is None else tau
        values = (state.q, state.dq, state.twist, state.qe, state.dqe, state.pose, torques)
        shapes = (*self._state_shapes, (0,) if tau is None else (self.n_actuated,))
        # Well-formed arrays are checked in one compiled pass; anything else, or a failure, goes through the checks
        # one by one for the precise message.
        well_formed = all(
            type(value) is np.ndarray and value.shape == shape and value is as_compiled(value)
            for value, shape in zip(values, shapes, strict=True)
        )
        if well_formed and _compiled.state_is_valid(*values, MAX_MAGNITUDE, self.motion == "planar"):
            return torques
        if tau is not None:
            torques = self._vector("tau", tau, self.n_actuated, default=False)
        for label, value, size in vectors:
            _finite_vector(f"{self.name}: {label}", value, size, error=StateError, copy=False)
        self._check_pose("pose", state.pose)
        return torques

    def _vector(self, label: str, value, size: int, default: bool = True) -> np.ndarray:
        if value is None:
            if default:
                return np.zeros(size)
            raise StateError(f"{self.name}: {label} is required (expected shape ({size},))")
        return _finite_vector(f"{self.name}: {label}", value, size, error=StateError)

    def _check_pose(self, label: str, pose) -> np.ndarray:
        pose = _rigid_transform(f"{self.name}: {label}", pose, error=StateError)
        if self.motion == "planar":
            r20, r21, r22, z = pose[2].tolist()
            if abs(z) > 1e-9 or max(abs(r20), abs(r21)) > 1e-9 or abs(r22 - 1) > 1e-9:
                raise StateError(
                    f"{self.name}: {label} is not in the x–y plane of this planar system "
                    f"(z = {z:.3g}, rotation axis not z)"
                )
        return pose

    def _seeds(self, q_guess) -> list[np.ndarray]:
        if q_guess is None and self.initial is not None and self.initial.q_guess is not None:
            q_guess = self.initial.q_guess
        if q_guess is None:
            return [pin.neutral(arm.model) for arm in self.arms]
        if isinstance(q_guess, np.ndarray) and q_guess.ndim == 1:
            q_guess = self.split_joints(_finite_vector(f"{self.name}: q_guess", q_guess, self.nq, error=StateError))
        if len(q_guess) != len(self.arms):
            raise StateError(f"{self.name}: q_guess needs one seed per arm ({len(self.arms)}), got {len(q_guess)}")
        return [
            _finite_vector(f"{self.name}: q_guess[{i}]", g, arm.nv, error=StateError)
            for i, (arm, g) in enumerate(zip(self.arms, q_guess, strict=True))
        ]

    def _finite(self, value: np.ndarray, label: str) -> np.ndarray:
        if not _all_finite(value):
            raise DynamicsError(f"{self.name}: the model produced a non-finite {label} (singular configuration?)")
        return value

    def __repr__(self) -> str:
        return (
            f"CooperativeSystem({self.name!r}, {len(self.arms)} arms, {type(self.object).__name__}, "
            f"motion={self.motion!r}, dim={self.dim}, N={self.n_modes}, a={self.n_actuated})"
        )


def _all_finite(array: np.ndarray) -> bool:
    """Whether every entry of ``array`` is finite."""
    return bool(np.isfinite(array).all())


def _finite_vector(label: str, value, size: int, error: type[Exception] = ModelError, copy: bool = True) -> np.ndarray:
    """``value`` as a float (size,) array (a copy unless ``copy`` is False); ``error`` if it is not finite or
    larger than ``MAX_MAGNITUDE``."""
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{label}: expected {size} real numbers, got {value!r}") from None
    if array.shape != (size,):
        raise error(f"{label}: expected shape ({size},), got shape {array.shape}")
    # One reduction decides both: NaN fails every comparison, and ±inf exceeds the limit.
    peak = float(np.abs(array).max()) if size else 0.0
    if not peak <= MAX_MAGNITUDE:
        if not _all_finite(array):
            raise error(f"{label}: must be finite, got {array.tolist()}")
        raise error(f"{label}: implausibly large value {peak:.3g} (limit {MAX_MAGNITUDE:g}, SI units)")
    return array.copy() if copy else array


def _rigid_transform(label: str, value, error: type[Exception] = ModelError) -> np.ndarray:
    """A copy of ``value`` as a (4, 4) rigid transform (orthonormal rotation within 1e-9, det +1, last row 0 0 0 1).

    The checks run on Python floats: the numpy versions cost ~15 µs per pose, here ~2 µs."""
    try:
        pose = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise error(f"{label}: expected a 4x4 pose, got {value!r}") from None
    if pose.shape != (4, 4):
        raise error(f"{label}: expected a 4x4 pose, got shape {pose.shape}")
    if not _all_finite(pose):
        raise error(f"{label}: pose must be finite")
    (a, b, c, _), (d, e, f, _), (g, h, i, _), last = pose.tolist()
    gram_error = max(
        abs(a * a + d * d + g * g - 1.0),
        abs(b * b + e * e + h * h - 1.0),
        abs(c * c + f * f + i * i - 1.0),
        abs(a * b + d * e + g * h),
        abs(a * c + d * f + g * i),
        abs(b * c + e * f + h * i),
    )  # max |RᵀR − I|
    determinant = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if gram_error > 1e-9 or determinant < 0 or last != [0.0, 0.0, 0.0, 1.0]:
        raise error(f"{label}: not a rigid transform (rotation not orthonormal or last row not [0 0 0 1])")
    return pose.copy()
