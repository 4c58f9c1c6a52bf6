"""Independent closed-chain reference solution for cooperative arms holding one object.

This module is what coopdyn's direct model (paper eqs. (14)–(31), ``coopdyn.coupling``) is checked against.
It solves the *same physics* by a *different route*, so that an error in one is not repeated in the other.

Formulation (one dense KKT / Lagrange-multiplier solve of the whole closed chain)
--------------------------------------------------------------------------------
Unknowns, stacked in this order::

    x = [q̈_1; …; q̈_n; ν̇_r; λ_1; …; λ_n; μ]

* ``q̈_i`` (m_i,): every joint acceleration of arm i (actuated and passive alike);
* ``ν̇_r = [Bᵀ V̇_p; q̈_e]`` (dim + N,): the object's generalized acceleration, ``V̇_p = [v̇_p; ω̇_p]`` the classical
  acceleration of the origin of frame p and the angular acceleration, world axes; ``B`` (6, dim) is the motion
  basis (identity when spatial, columns e1, e2, e6 when planar);
* ``λ_i`` (c_i,): components, along the constrained directions ``S_i`` (6, c_i, world axes), of the wrench
  ``F_i = S_i λ_i`` (force; moment about the grasp point, world axes) that arm i applies **on the object**;
* ``μ`` (r,): multipliers of the beam's mean-axis conditions (nodal coordinates only).

Equations:

* Arm i in joint space, straight from Pinocchio (``crba`` symmetrised, ``nonLinearEffects``, frame Jacobian
  ``LOCAL_WORLD_ALIGNED`` and classical frame acceleration at q̈ = 0, all rotated into world axes by the base
  rotation ``R_b``; gravity enters through ``model.gravity = R_bᵀ g``)::

      A_i q̈_i + (S_iᵀ J_i)ᵀ λ_i = τ_i − c_i

* The object, by the principle of virtual power summed over its mass points k (position u_k in p, mass m_k,
  rotary inertia J_k about the point in p axes, shape functions Φ_dk, Φ_rk).  With R the rotation of p,
  ``r_k = R (u_k + Φ_dk q_e)``, the material point's velocity and its partial velocities are::

      v_k = v_p + ω × r_k + R Φ_dk q̇_e = P_k ν,       P_k = [I₃, −r̂_k, R Φ_dk]           (3, 6 + N)
      a_k = P_k ν̇ + ω × (ω × r_k) + 2 ω × (R Φ_dk q̇_e)                                   (derived below)

  (differentiate ``v_k``: d/dt(ω × r_k) = ω̇ × r_k + ω × ṙ_k with ṙ_k = ω × r_k + RΦ_dk q̇_e, and
  d/dt(R Φ_dk q̇_e) = ω × RΦ_dk q̇_e + RΦ_dk q̈_e).  Newton on the point mass gives the generalized inertia
  force ``m_k P_kᵀ (a_k − g)``.  The rotary inertia follows from the Lagrangian
  ``T_rot = ½ w_bᵀ J_k w_b`` with ``w_b = Rᵀ ω + Φ_rk q̇_e`` (body axes).  Rotations are handled as
  quasi-velocities (Euler–Poincaré): with ``h_b = J_k w_b`` the rotation equation is ``ḣ_b + (Rᵀω) × h_b``, i.e.
  in world axes ``I_k (ω̇ + R Φ_rk q̈_e) + ω × I_k ω_k`` (``I_k = R J_k Rᵀ``, ``ω_k = ω + R Φ_rk q̇_e``); the elastic
  equation is ``d/dt ∂T/∂q̇_e − ∂T/∂q_e = Φ_rkᵀ ḣ_b = (R Φ_rk)ᵀ I_k (ω̇ + R Φ_rk q̈_e)`` (T_rot does not depend on
  q_e).  So the rotary contribution is ``Q_kᵀ I_k Q_k ν̇ + [0; ω × I_k ω_k; 0]`` with ``Q_k = [0, I₃, R Φ_rk]``.
  Elastic forces ``K q_e + D q̇_e``.  The grasp wrench enters through the virtual power of the grasp point's
  twist ``V_i = G_i ν`` (``G_i = [P_i; Q_i]`` evaluated at the grasp point u_i)::

      M ν̇ + b + [0; K q_e + D q̇_e] = Σ_i G_iᵀ S_i λ_i − [0; Cᵀ μ]        (projected by blockdiag(B, I_N))

* Closure at acceleration level (constant S_i)::

      S_iᵀ (J_i q̈_i + J̇_i q̇_i) = S_iᵀ (G_i ν̇ + h_i),   h_i = [ω×(ω×r_i) + 2ω×RΦ_d(i)q̇_e; ω×RΦ_r(i)q̇_e]

  S_i is taken constant in world axes: exact for welds (S = I₆) and for the planar selection [e1, e2, e6];
  for a selection attached to a moving frame the term Ṡ_iᵀ(relative twist) would be missing.

* Beam in nodal coordinates (``nodal=True``): ``C δ̈ = 0`` with ``C = Φ_rigidᵀ M_FE`` (mean axes: the elastic
  deformation is M-orthogonal to the rigid-body modes — the same floating frame as the modal model, whose
  elastic modes are M-orthogonal to the rigid ones).

The system is symmetric, ``[[H, Γᵀ], [Γ, 0]] x = rhs`` with ``H = blockdiag(A_1, …, A_n, M_r)`` and Γ the stacked
constraint rows.  It is row/column equilibrated and solved by SVD least squares (``scipy.linalg.lstsq``, which
also tolerates redundant constraints: accelerations stay unique), followed by one step of iterative refinement;
the relative residual is returned.

Why this is independent of the paper's W/L route
------------------------------------------------
Nothing here forms the grasp matrix W, the selection L as an elimination operator, operational-space inertias
A_x, c_x, generalised inverses J̄ᵀ, or the object matrices of ``newton_euler``.  The arms stay in joint space, the
grasp wrenches are unknowns of their own, the object's inertia forces are summed point by point from the material
accelerations derived above, and a beam uses its finite-element nodal coordinates with explicit mean-axis
multipliers instead of modes.  Agreement with coopdyn therefore checks the elimination algebra of eqs. (21)–(31),
the operational-space terms and the modal reduction at once.  The reference itself is checked against
Pinocchio's own closed-loop solver (``pin.constraintDynamics``) and against the energy balance in
``tests/test_reference.py``.

:func:`reference_solution` applies it to a :class:`coopdyn.CooperativeSystem` state, in the system's own elastic
coordinates (how ``coopdyn reproduce`` plays the role of the paper's ADAMS comparison) or, for a beam, in its FE
nodal coordinates (``nodal=True``: meaningful when every mode is retained, since a truncated modal state is not an
equilibrium of the full FE model).

Conventions: SI units; twists ``[v; ω]`` and wrenches ``[f; n]`` in world axes; poses 4×4; accelerations classical.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from coopdyn.coupling import motion_basis

#: Motion basis of planar systems: rigid motions [vx, vy, ωz] inside the 6-D twist [v; ω].
PLANAR_BASIS = motion_basis("planar")


def _blockdiag3(R: np.ndarray) -> np.ndarray:
    """Return blockdiag(R, R) (6, 6), the rotation of a twist or wrench."""
    X = np.zeros((6, 6))
    X[:3, :3] = R
    X[3:, 3:] = R
    return X


# --------------------------------------------------------------------------------------------------- arms


@dataclass(frozen=True)
class ArmJointSpace:
    """Joint-space terms of one arm, world axes.

    A (m, m) inertia; c (m,) Coriolis + centrifugal + gravity torques; J (6, m) Jacobian of the twist
    [v; ω] of the grasp-frame origin; drift (6,) its classical acceleration at q̈ = 0 (J̇ q̇);
    pose (4, 4) world pose of the grasp (tool) frame.
    """

    A: np.ndarray
    c: np.ndarray
    J: np.ndarray
    drift: np.ndarray
    pose: np.ndarray


def _arm_model(arm, gravity) -> tuple[pin.Model, pin.Data, int]:
    """Copy of the arm's model with gravity ``R_bᵀ g`` in its root frame, a fresh Data and the grasp frame id."""
    model = pin.Model(arm.model)
    Rb = np.asarray(arm.base, dtype=float)[:3, :3]
    model.gravity = pin.Motion(np.concatenate([Rb.T @ np.asarray(gravity, dtype=float), np.zeros(3)]))
    data = model.createData()
    fid = model.getFrameId(arm.ee_frame)
    if fid >= model.nframes:
        raise ValueError(f"arm has no frame named {arm.ee_frame!r}")
    return model, data, fid


def arm_joint_space(arm, q: np.ndarray, dq: np.ndarray, gravity: np.ndarray) -> ArmJointSpace:
    """Joint-space dynamics and grasp-frame kinematics of ``arm`` at (q, dq), straight from Pinocchio.

    ``arm`` has ``.model`` (pin.Model), ``.base`` (4, 4 world pose of the model's root) and ``.ee_frame``.
    ``gravity`` (3,) is in world axes.  The arm object is not modified.
    """
    model, data, fid = _arm_model(arm, gravity)
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    A = pin.crba(model, data, q).copy()
    A = np.triu(A) + np.triu(A, 1).T  # Pinocchio fills the upper triangle
    c = pin.nonLinearEffects(model, data, q, dq).copy()
    J = pin.computeFrameJacobian(model, data, q, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).copy()
    pin.forwardKinematics(model, data, q, dq, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    drift = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).vector
    base = np.asarray(arm.base, dtype=float)
    X = _blockdiag3(base[:3, :3])
    return ArmJointSpace(A=A, c=c, J=X @ J, drift=X @ drift, pose=base @ data.oMf[fid].homogeneous)


def arm_energy(arm, q: np.ndarray, dq: np.ndarray, gravity: np.ndarray) -> float:
    """Kinetic + potential energy of one arm (Pinocchio), potential referred to the world origin."""
    model, data, _ = _arm_model(arm, gravity)
    kinetic = pin.computeKineticEnergy(model, data, q, dq)
    potential = pin.computePotentialEnergy(model, data, q)  # − Σ m g_root · c_root
    mass = sum(inertia.mass for inertia in model.inertias)
    potential -= mass * float(np.dot(gravity, np.asarray(arm.base, dtype=float)[:3, 3]))
    return float(kinetic + potential)


# ------------------------------------------------------------------------------------------------- object


@dataclass(frozen=True)
class ObjectModel:
    """What the reference needs of an object, in one choice of elastic coordinates (N of them).

    points: MassPoints-like (position (K, 3), mass (K,), inertia (K, 3, 3), phi_d / phi_r (K, 3, N));
    K, D (N, N) stiffness and damping; grasp_phi: list of (6, N) [Φ_d; Φ_r] at each grasp point;
    C (r, N) mean-axis constraint rows (nodal beams) or None; to_modal (N_modal, N) the map
    ``modal_matrixᵀ M_FE`` from nodal to modal coordinates, or None.
    """

    points: object
    K: np.ndarray
    D: np.ndarray
    grasp_phi: list
    C: np.ndarray | None = None
    to_modal: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Number N of elastic coordinates."""
        return self.K.shape[0]


def _nodal_damping(beam) -> np.ndarray:
    """Nodal damping (ndof, ndof) of a beam.

    Rayleigh ``α M + β K`` when the beam carries ``rayleigh = (α, β)``.  Otherwise the modal damping D_ee is
    carried over as ``M Φ D_ee Φᵀ M`` (Φ = ``modal_matrix``, mass-normalised), which reproduces it exactly on the
    retained modes (so with all modes retained the two models coincide); zero when D_ee is zero or absent.
    """
    M = np.asarray(beam.fe.M, dtype=float)
    K = np.asarray(beam.fe.K, dtype=float)
    coeffs = getattr(beam, "rayleigh", None)
    if coeffs is not None:
        alpha, beta = (float(v) for v in coeffs)
        return alpha * M + beta * K
    D = getattr(beam, "damping", None)
    Phi = getattr(beam, "modal_matrix", None)
    if D is None or Phi is None or not np.any(np.asarray(D)):
        return np.zeros_like(K)
    MPhi = M @ np.asarray(Phi, dtype=float)
    return MPhi @ np.asarray(D, dtype=float) @ MPhi.T


def object_model(obj, grasps, nodal: bool = False, grasp_phi=None) -> ObjectModel:
    """Collect the object's mass points, K, D, grasp shape functions (and mean-axis rows when ``nodal``).

    Modal / rigid objects: ``obj.mass_points``, ``obj.stiffness``, ``obj.damping``, ``obj.modes_at(u_i)``.
    Beams with ``nodal=True``: ``obj.nodal_mass_points()``, ``obj.fe.K``, nodal damping (:func:`_nodal_damping`),
    ``C = obj.fe.rigid_modesᵀ obj.fe.M`` and the nodal shape functions at the grasp points.
    ``grasp_phi`` (list of (6, N)) overrides the grasp shape functions.
    """
    if nodal:
        points = obj.nodal_mass_points()
        M_fe = np.asarray(obj.fe.M, dtype=float)
        K = np.asarray(obj.fe.K, dtype=float)
        D = _nodal_damping(obj)
        C = np.asarray(obj.fe.rigid_modes, dtype=float).T @ M_fe
        modal = getattr(obj, "modal_matrix", None)
        to_modal = None if modal is None else np.asarray(modal, dtype=float).T @ M_fe
    else:
        points = obj.mass_points
        N = np.asarray(points.phi_d).shape[2]
        K = np.asarray(obj.stiffness, dtype=float).reshape(N, N)
        D = np.asarray(obj.damping, dtype=float).reshape(N, N)
        C = None
        to_modal = None
    N = K.shape[0]
    if grasp_phi is None:
        grasp_phi = []
        for G in grasps:
            u = np.asarray(G, dtype=float)[:3, 3]
            if N == 0:
                grasp_phi.append(np.zeros((6, 0)))
            elif nodal:
                grasp_phi.append(np.asarray(obj.nodal_displacement(u), dtype=float))
            else:
                grasp_phi.append(np.asarray(obj.modes_at(u), dtype=float))
    grasp_phi = [np.asarray(phi, dtype=float).reshape(6, N) for phi in grasp_phi]
    return ObjectModel(points=points, K=K, D=D, grasp_phi=grasp_phi, C=C, to_modal=to_modal)


@dataclass(frozen=True)
class MaterialPoint:
    """Kinematics of one material point of the object (world axes).

    r (3,) position relative to p's origin; v, w (3,) velocity and angular velocity; Pv, Pw (3, 6 + N) partial
    velocities, ``v = Pv ν``, ``w = Pw ν``; av0, aw0 (3,) accelerations at ν̇ = 0 (so a = Pv ν̇ + av0).
    """

    r: np.ndarray
    v: np.ndarray
    w: np.ndarray
    Pv: np.ndarray
    Pw: np.ndarray
    av0: np.ndarray
    aw0: np.ndarray


def material_point(R, v_p, omega, u, phi_d, phi_r, qe, dqe) -> MaterialPoint:
    """Kinematics of the material point at u (3,) of p with shape functions phi_d, phi_r (3, N).

    R (3, 3) rotation of p; v_p, omega (3,) world twist of p's origin; qe, dqe (N,).
    """
    N = len(qe)
    r = R @ (u + phi_d @ qe)
    Rd = R @ phi_d
    Rr = R @ phi_r
    Pv = np.zeros((3, 6 + N))
    Pv[:, :3] = np.eye(3)
    Pv[:, 3:6] = -pin.skew(r)
    Pv[:, 6:] = Rd
    Pw = np.zeros((3, 6 + N))
    Pw[:, 3:6] = np.eye(3)
    Pw[:, 6:] = Rr
    ud = Rd @ dqe  # deformation velocity R Φ_d q̇_e
    wd = Rr @ dqe
    v = v_p + np.cross(omega, r) + ud
    w = omega + wd
    av0 = np.cross(omega, np.cross(omega, r)) + 2.0 * np.cross(omega, ud)
    aw0 = np.cross(omega, wd)
    return MaterialPoint(r=r, v=v, w=w, Pv=Pv, Pw=Pw, av0=av0, aw0=aw0)


def object_inertia_forces(om: ObjectModel, pose, twist6, qe, dqe, gravity) -> tuple[np.ndarray, np.ndarray]:
    """Generalized inertia of the object, ``M (6+N, 6+N)`` and ``b (6+N,)``, summed point by point.

    ``M ν̇ + b`` is the generalized inertia-and-gravity force conjugate to ν = [v_p; ω_p; q̇_e] (world axes);
    elastic and damping forces are *not* included.  See the module docstring for the derivation.
    """
    pts = om.points
    R = np.asarray(pose, dtype=float)[:3, :3]
    v_p, omega = np.asarray(twist6[:3], dtype=float), np.asarray(twist6[3:], dtype=float)
    g = np.asarray(gravity, dtype=float)
    n = 6 + om.n
    M = np.zeros((n, n))
    b = np.zeros(n)
    for k in range(len(pts.mass)):
        mp = material_point(R, v_p, omega, pts.position[k], pts.phi_d[k], pts.phi_r[k], qe, dqe)
        m = float(pts.mass[k])
        M += m * mp.Pv.T @ mp.Pv
        b += m * mp.Pv.T @ (mp.av0 - g)
        I_k = R @ pts.inertia[k] @ R.T
        M += mp.Pw.T @ I_k @ mp.Pw
        b[3:6] += np.cross(omega, I_k @ mp.w)
    return M, b


def object_energy(om: ObjectModel, pose, twist6, qe, dqe, gravity) -> float:
    """Kinetic + gravity + strain energy of the object (potential referred to the world origin)."""
    pts = om.points
    R = np.asarray(pose, dtype=float)[:3, :3]
    p = np.asarray(pose, dtype=float)[:3, 3]
    v_p, omega = np.asarray(twist6[:3], dtype=float), np.asarray(twist6[3:], dtype=float)
    energy = 0.5 * float(qe @ om.K @ qe)
    for k in range(len(pts.mass)):
        mp = material_point(R, v_p, omega, pts.position[k], pts.phi_d[k], pts.phi_r[k], qe, dqe)
        m = float(pts.mass[k])
        energy += 0.5 * m * float(mp.v @ mp.v) + 0.5 * float(mp.w @ (R @ pts.inertia[k] @ R.T) @ mp.w)
        energy -= m * float(np.dot(gravity, p + mp.r))
    return energy


def _grasp_points(om: ObjectModel, grasps, pose, twist6, qe, dqe) -> list[MaterialPoint]:
    R = np.asarray(pose, dtype=float)[:3, :3]
    out = []
    for G, phi in zip(grasps, om.grasp_phi, strict=True):
        u = np.asarray(G, dtype=float)[:3, 3]
        out.append(material_point(R, twist6[:3], twist6[3:], u, phi[:3], phi[3:], qe, dqe))
    return out


def _inputs(twist6, qe, dqe, motion):
    B = motion_basis(motion)
    twist6 = B @ (B.T @ np.asarray(twist6, dtype=float))  # planar: drop out-of-plane components
    qe = np.atleast_1d(np.asarray(qe, dtype=float)).ravel()
    dqe = np.atleast_1d(np.asarray(dqe, dtype=float)).ravel()
    return B, twist6, qe, dqe


# ---------------------------------------------------------------------------------------------- KKT solve


def _solve_equilibrated(K: np.ndarray, rhs: np.ndarray) -> tuple[np.ndarray, float]:
    """Solve K x = rhs by SVD least squares on the row/column-equilibrated matrix, plus one refinement step.

    Returns x and the relative residual ``‖K x − rhs‖ / (‖K‖ ‖x‖ + ‖rhs‖)`` (∞-norms).
    """
    row = 1.0 / np.maximum(np.abs(K).max(axis=1), np.finfo(float).tiny)
    Kr = row[:, None] * K
    col = 1.0 / np.maximum(np.abs(Kr).max(axis=0), np.finfo(float).tiny)
    Ks = Kr * col[None, :]
    y = scipy.linalg.lstsq(Ks, row * rhs, lapack_driver="gelsd")[0]
    x = col * y
    dy = scipy.linalg.lstsq(Ks, row * (rhs - K @ x), lapack_driver="gelsd")[0]
    x = x + col * dy
    res = np.abs(K @ x - rhs).max() / (np.abs(K).max() * np.abs(x).max() + np.abs(rhs).max() + 1e-300)
    return x, float(res)


def closed_chain_accelerations(
    arms,
    q_list,
    dq_list,
    tau_list,
    obj,
    pose,
    twist6,
    qe,
    dqe,
    grasps,
    selections,
    gravity,
    motion: str = "planar",
    nodal: bool = False,
    grasp_phi=None,
) -> dict:
    """Direct dynamics of the closed chain by one KKT solve (see the module docstring).

    Parameters
    ----------
    arms : list of objects with ``.model`` (pin.Model), ``.base`` (4, 4) and ``.ee_frame`` (str), e.g. coopdyn.Arm
    q_list, dq_list, tau_list : lists of (m_i,) joint positions, velocities and full joint torques (zeros at
        passive joints)
    obj : object with ``.mass_points``, ``.stiffness``, ``.damping`` (and ``.modes_at`` if N > 0); for
        ``nodal=True`` a beam with ``.nodal_mass_points()``, ``.fe.K``, ``.fe.M``, ``.fe.rigid_modes``
        and ``.modal_matrix``
    pose : (4, 4) world pose of frame p;  twist6 : (6,) [v_p; ω_p] world
    qe, dqe : (N,) elastic coordinates (nodal ones when ``nodal``: pass ``modal_matrix @ q_modal``)
    grasps : list of (4, 4) grasp frames in p (undeformed);  selections : list of (6, c_i), world axes, constant
    gravity : (3,) world;  motion : "planar" (B = [e1, e2, e6]) or "spatial" (B = I₆)
    grasp_phi : optional list of (6, N) shape functions at the grasp points (overrides the object's)

    Returns
    -------
    dict with ``dtwist6`` (6,) classical [v̇_p; ω̇_p] world; ``ddqe`` (N,); ``ddq`` list of (m_i,);
    ``wrenches`` list of (c_i,) λ_i (wrench of arm i on the object = S_i λ_i); ``grasp_wrenches`` list of (6,)
    S_i λ_i; ``kkt_residual`` float (relative); for nodal beams also ``ddqe_modal`` (modal_matrixᵀ M_FE q̈_e)
    and ``mean_axis_multipliers`` (r,).
    """
    B, twist6, qe, dqe = _inputs(twist6, qe, dqe, motion)
    dim = B.shape[1]
    om = object_model(obj, grasps, nodal=nodal, grasp_phi=grasp_phi)
    N = om.n
    if len(qe) != N or len(dqe) != N:
        raise ValueError(f"qe and dqe must have N = {N} components, got {len(qe)} and {len(dqe)}")
    T = np.zeros((6 + N, dim + N))
    T[:6, :dim] = B
    T[6:, dim:] = np.eye(N)

    terms = [arm_joint_space(a, q, dq, gravity) for a, q, dq in zip(arms, q_list, dq_list, strict=True)]
    sizes = [t.A.shape[0] for t in terms]
    S_list = [np.asarray(S, dtype=float).reshape(6, -1) for S in selections]
    cs = [S.shape[1] for S in S_list]
    r = 0 if om.C is None else om.C.shape[0]
    n_q = sum(sizes)
    n_dyn = n_q + dim + N
    n_con = sum(cs) + r
    n_tot = n_dyn + n_con

    # Object: M ν̇ + b + elastic = Σ G_iᵀ S_i λ_i − [0; Cᵀ μ]
    M_obj, b_obj = object_inertia_forces(om, pose, twist6, qe, dqe, gravity)
    b_obj[6:] += om.K @ qe + om.D @ dqe
    gps = _grasp_points(om, grasps, pose, twist6, qe, dqe)

    KKT = np.zeros((n_tot, n_tot))
    rhs = np.zeros(n_tot)
    offsets = np.cumsum([0, *sizes])
    for i, t in enumerate(terms):
        sl = slice(offsets[i], offsets[i + 1])
        KKT[sl, sl] = t.A
        rhs[sl] = np.asarray(tau_list[i], dtype=float) - t.c
    so = slice(n_q, n_dyn)
    KKT[so, so] = T.T @ M_obj @ T
    rhs[so] = -T.T @ b_obj

    row = n_dyn
    for i, (t, S, gp) in enumerate(zip(terms, S_list, gps, strict=True)):
        c = S.shape[1]
        G = np.vstack([gp.Pv, gp.Pw]) @ T  # (6, dim + N)
        h = np.concatenate([gp.av0, gp.aw0])
        rows = slice(row, row + c)
        KKT[rows, offsets[i] : offsets[i + 1]] = S.T @ t.J
        KKT[rows, so] = -S.T @ G
        rhs[rows] = S.T @ (h - t.drift)
        row += c
    if r:
        KKT[row : row + r, n_q + dim : n_dyn] = om.C
        row += r
    # symmetric KKT: the multiplier columns are the transposed constraint rows
    KKT[:n_dyn, n_dyn:] = KKT[n_dyn:, :n_dyn].T

    x, res = _solve_equilibrated(KKT, rhs)
    ddq = [x[offsets[i] : offsets[i + 1]].copy() for i in range(len(terms))]
    nu = x[so]
    lam = x[n_dyn:]
    lo = np.cumsum([0, *cs])
    wrenches = [lam[lo[i] : lo[i + 1]].copy() for i in range(len(cs))]
    out = {
        "dtwist6": B @ nu[:dim],
        "ddqe": nu[dim:].copy(),
        "ddq": ddq,
        "wrenches": wrenches,
        "grasp_wrenches": [S @ w for S, w in zip(S_list, wrenches, strict=True)],
        "kkt_residual": res,
    }
    if nodal:
        out["mean_axis_multipliers"] = lam[sum(cs) :].copy()
        if om.to_modal is not None:
            out["ddqe_modal"] = om.to_modal @ out["ddqe"]
    return out


# ------------------------------------------------------------------------------------ consistency helpers


def grasp_pose(pose, grasp, phi, qe) -> np.ndarray:
    """World pose (4, 4) of the (deformed) grasp frame: origin p + R(u + Φ_d q_e), axes R exp(Φ_r q_e) R_G."""
    pose = np.asarray(pose, dtype=float)
    grasp = np.asarray(grasp, dtype=float)
    R = pose[:3, :3]
    out = np.eye(4)
    out[:3, 3] = pose[:3, 3] + R @ (grasp[:3, 3] + phi[:3] @ qe)
    out[:3, :3] = R @ pin.exp3(phi[3:] @ qe) @ grasp[:3, :3]
    return out


def closure_residuals(
    arms,
    q_list,
    dq_list,
    obj,
    pose,
    twist6,
    qe,
    dqe,
    grasps,
    selections,
    motion: str = "planar",
    nodal: bool = False,
    grasp_phi=None,
) -> dict:
    """Closure of the loops at position and velocity level, along the constrained directions.

    Position error of grasp i (6,): [p_tool − p_grasp; R_grasp log3(R_graspᵀ R_tool)] (world axes), projected by
    S_iᵀ; velocity error S_iᵀ (J_i q̇_i − V_i) with V_i the material grasp point's twist.  For nodal beams the
    mean-axis conditions C q_e and C q̇_e are reported too.  Gravity does not matter here.

    Returns dict: ``position``, ``velocity`` (lists of (c_i,)), ``max_position``, ``max_velocity`` (floats,
    over all arms and the mean-axis conditions).
    """
    _, twist6, qe, dqe = _inputs(twist6, qe, dqe, motion)
    om = object_model(obj, grasps, nodal=nodal, grasp_phi=grasp_phi)
    gps = _grasp_points(om, grasps, pose, twist6, qe, dqe)
    pos, vel = [], []
    for arm, q, dq, G, phi, S, gp in zip(arms, q_list, dq_list, grasps, om.grasp_phi, selections, gps, strict=True):
        S = np.asarray(S, dtype=float).reshape(6, -1)
        t = arm_joint_space(arm, q, dq, np.zeros(3))
        target = grasp_pose(pose, G, phi, qe)
        err = np.concatenate(
            [t.pose[:3, 3] - target[:3, 3], target[:3, :3] @ pin.log3(target[:3, :3].T @ t.pose[:3, :3])]
        )
        pos.append(S.T @ err)
        vel.append(S.T @ (t.J @ np.asarray(dq, dtype=float) - np.concatenate([gp.v, gp.w])))
    extra_p = [] if om.C is None else [om.C @ qe]
    extra_v = [] if om.C is None else [om.C @ dqe]
    max_p = max([0.0] + [float(np.abs(e).max()) for e in pos + extra_p if e.size])
    max_v = max([0.0] + [float(np.abs(e).max()) for e in vel + extra_v if e.size])
    return {"position": pos, "velocity": vel, "max_position": max_p, "max_velocity": max_v}


def total_energy(
    arms, q_list, dq_list, obj, pose, twist6, qe, dqe, gravity, nodal: bool = False, grasp_phi=None
) -> float:
    """Total mechanical energy: arms' kinetic + potential (Pinocchio) + object kinetic + gravity + strain."""
    om = object_model(obj, [], nodal=nodal, grasp_phi=[] if grasp_phi is None else grasp_phi)
    qe = np.atleast_1d(np.asarray(qe, dtype=float)).ravel()
    dqe = np.atleast_1d(np.asarray(dqe, dtype=float)).ravel()
    energy = sum(arm_energy(a, q, dq, gravity) for a, q, dq in zip(arms, q_list, dq_list, strict=True))
    return energy + object_energy(om, pose, np.asarray(twist6, dtype=float), qe, dqe, gravity)


def energy_rate(
    arms,
    q_list,
    dq_list,
    obj,
    pose,
    twist6,
    qe,
    dqe,
    gravity,
    acc: dict,
    nodal: bool = False,
    eps: float = 1e-3,
) -> float:
    """dE/dt along the state derivative given by ``acc`` (a ``closed_chain_accelerations`` result).

    Directional derivative of :func:`total_energy` along (q̇, q̈, ṗ = v_p, Ṙ = ω̂ R, V̇_p, q̇_e, q̈_e), by a
    sixth-order central difference with step ``eps`` (in seconds).  Compare with the power of the torques
    ``Σ τ_i·q̇_i`` minus the dissipation ``q̇_eᵀ D q̇_e``.
    """
    pose = np.asarray(pose, dtype=float)
    twist6 = np.asarray(twist6, dtype=float)
    qe = np.atleast_1d(np.asarray(qe, dtype=float)).ravel()
    dqe = np.atleast_1d(np.asarray(dqe, dtype=float)).ravel()

    def energy_at(s: float) -> float:
        qs = [pin.integrate(a.model, q, s * dq) for a, q, dq in zip(arms, q_list, dq_list, strict=True)]
        dqs = [dq + s * ddq for dq, ddq in zip(dq_list, acc["ddq"], strict=True)]
        P = np.eye(4)
        P[:3, :3] = pin.exp3(s * twist6[3:]) @ pose[:3, :3]
        P[:3, 3] = pose[:3, 3] + s * twist6[:3]
        return total_energy(
            arms, qs, dqs, obj, P, twist6 + s * acc["dtwist6"], qe + s * dqe, dqe + s * acc["ddqe"], gravity, nodal
        )

    # sixth-order central difference: f'(0) ≈ Σ_k w_k f(k eps) / eps
    weights = {1: 45.0 / 60.0, 2: -9.0 / 60.0, 3: 1.0 / 60.0}
    return sum(w * (energy_at(k * eps) - energy_at(-k * eps)) for k, w in weights.items()) / eps


# ----------------------------------------------------------------------------------- coopdyn systems


def reference_solution(system, state, tau: np.ndarray, nodal: bool = False):
    """The reference at a :class:`coopdyn.State` of ``system`` for actuated torques ``tau`` (a,).

    With ``nodal=True`` a beam is solved in its FE nodal coordinates (the modal state mapped by ``modal_matrix``,
    no modal reduction in the dynamics); by default every object is solved in the system's own elastic
    coordinates, so that the comparison isolates the W/L/operational-space route. Returns a
    :class:`coopdyn.system.Solution` in the system's conventions: ``dtwist`` (dim,), ``ddqe`` (N,) in the system's
    modes, ``wrenches`` (c_i,) per arm, ``ddq`` (nq,).
    """
    from coopdyn.system import Solution

    obj = system.object
    if nodal and not hasattr(obj, "nodal_mass_points"):
        raise TypeError(f"nodal=True needs a beam object, got {type(obj).__name__}")
    qe, dqe = state.qe, state.dqe
    if nodal:
        qe, dqe = obj.modal_matrix @ qe, obj.modal_matrix @ dqe
    result = closed_chain_accelerations(
        system.arms,
        system.split_joints(state.q),
        system.split_joints(state.dq),
        system.split_joints(system.full_torques(tau)),
        obj,
        state.pose,
        system.basis @ state.twist,
        qe,
        dqe,
        system.grasps,
        system.selections,
        system.gravity,
        motion=system.motion,
        nodal=nodal,
        grasp_phi=None if nodal else system.grasp_modes,
    )
    ddqe = result["ddqe_modal"] if nodal else result["ddqe"]
    return Solution(
        dtwist=system.basis.T @ result["dtwist6"],
        ddqe=np.asarray(ddqe),
        tau=np.asarray(tau, float),
        wrenches=result["wrenches"],
        ddq=np.concatenate(result["ddq"]),
    )


def state_at(system, trajectory, index: int):
    """The :class:`coopdyn.State` of sample ``index`` of a :class:`coopdyn.simulate.Trajectory`."""
    from coopdyn.system import State

    return State(
        q=trajectory.q[index],
        dq=trajectory.dq[index],
        pose=trajectory.pose[index],
        twist=trajectory.twist[index],
        qe=trajectory.qe[index],
        dqe=trajectory.dqe[index],
    )


# ------------------------------------------------------------------------- Pinocchio's own closed-loop solver


def prefixed_model(model: pin.Model, prefix: str) -> pin.Model:
    """Copy of ``model`` with every joint and frame name prefixed (``pin.appendModel`` rejects clashing names)."""
    out = pin.Model(model)
    for j in range(1, out.njoints):
        out.names[j] = prefix + out.names[j]
    for frame in out.frames:
        frame.name = prefix + frame.name
    return out


def pinocchio_closed_loop_model(box_joint, box_inertia: pin.Inertia, arms, grasps, gravity):
    """The same closed chain as one Pinocchio model: a rigid box + every arm, welded by ``CONTACT_6D`` constraints.

    Args:
        box_joint: the box's joint model (e.g. ``pin.JointModelFreeFlyer()`` or a planar joint).
        box_inertia: ``pin.Inertia`` of the box in its joint frame.
        arms: objects with ``.model``, ``.base`` (4, 4) and ``.ee_frame`` (e.g. :class:`coopdyn.Arm`).
        grasps: per arm, the 4×4 grasp frame in the box frame.
        gravity: (3,) world gravity.
    Returns:
        ``(model, box joint id, per-arm v slices, constraint models)`` for ``pin.constraintDynamics``.
    """
    model = pin.Model()
    jbox = model.addJoint(0, box_joint, pin.SE3.Identity(), "box")
    model.appendBodyToJoint(jbox, box_inertia, pin.SE3.Identity())
    model.addBodyFrame("box_body", jbox, pin.SE3.Identity(), 0)
    for i, arm in enumerate(arms):
        model = pin.appendModel(model, prefixed_model(arm.model, f"arm{i}_"), 0, pin.SE3(arm.base))
    model.gravity = pin.Motion(np.concatenate([gravity, np.zeros(3)]))
    slices, cmodels = [], []
    for i, (arm, grasp) in enumerate(zip(arms, grasps, strict=True)):
        frame = model.frames[model.getFrameId(f"arm{i}_{arm.ee_frame}")]
        joint = model.joints[frame.parentJoint]
        slices.append(slice(joint.idx_v - arm.model.nv + 1, joint.idx_v + 1))
        cmodels.append(
            pin.RigidConstraintModel(
                pin.ContactType.CONTACT_6D,
                model,
                frame.parentJoint,
                frame.placement,
                jbox,
                pin.SE3(grasp),
                pin.ReferenceFrame.LOCAL,
            )
        )
    return model, jbox, slices, cmodels
