"""The numerical counterpart of ``coopdyn.simulate`` for a planar system holding a beam: the closed chain integrated
in the reference formulation of :mod:`coopdyn.validation` (the paper's "numerical counterparts").

Unknowns at every right-hand side, one dense KKT solve (as ``validation.closed_chain_accelerations``)::

    x = [q̈_1; …; q̈_n; ν̇_r; λ_1; …; λ_n; μ],   ν̇_r = [Bᵀ V̇_p; δ̈]

* arms in joint space, straight from Pinocchio (``coopdyn.Arm.terms``: A, c, J, J̇q̇ in world axes);
* the beam in its **nodal** finite-element coordinates δ (ndof = 63 for the paper's 20 planar elements: every FE
  mode, up to 94 kHz), its inertia summed point by point over the Gauss points of ``BeamObject.nodal_mass_points``
  (the virtual-power formulas of :func:`coopdyn.validation.object_inertia_forces`, vectorised over the points);
  elastic forces ``K δ + D δ̇`` with the nodal damping of :func:`coopdyn.validation._nodal_damping`;
* the floating frame fixed by the mean-axis conditions ``C δ = 0`` (``C = Φ_rigidᵀ M_FE``) with multipliers μ;
* the grasp constraints ``S_iᵀ (J_i q̇_i − G_i ν) = 0`` with multipliers λ_i (wrench on the object).

State ``y = [q (nq), q̇ (nq), (x, y, θ), V_p (3), δ (ndof), δ̇ (ndof)]``: the loops are *not* closed by construction
any more, so the position and velocity constraints drift; Baumgarte stabilisation adds ``2α φ̇ + β² φ`` to every
acceleration-level constraint (grasps: φ the selected pose error of the tool from the deformed grasp frame;
mean axes: ``C δ``). Integrated by Radau with the analogue of coopdyn's stiff Jacobian (kinematic identities and
the elastic forces through the KKT inverse).

Planar systems only (the paper's flexible case); nothing of coopdyn's W, L, operational-space terms or modes is used.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
import scipy.linalg

from coopdyn import validation
from coopdyn.system import CooperativeSystem, State


@dataclass
class ClosedChainRun:
    """A run of the counterpart: times (T,), object poses ``(x, y, θ)`` (T, 3), joint positions (T, nq), the
    largest grasp / mean-axis constraint violation along the run, and the right-hand side count."""

    t: np.ndarray
    object_pose: np.ndarray
    q: np.ndarray
    max_closure: float
    evaluations: int


class ClosedChain:
    """Right-hand side and stiff Jacobian of the closed chain of a planar ``system`` whose object is a beam.

    Args:
        system: a planar :class:`coopdyn.CooperativeSystem` holding a ``BeamObject`` (its arms, grasps,
            selections and gravity are used; its modes are not).
        torques: ``torques(t, q, dq) -> (nq,)`` full joint torques (zeros at passive joints).
        baumgarte: (α, β) in 1/s.
        damping_ratio: if given, modal damping with this ratio on every elastic mode of the FE model; by default
            validation's nodal damping (the beam's own damping on its retained modes, the others undamped).
    """

    def __init__(
        self,
        system: CooperativeSystem,
        torques,
        baumgarte: tuple[float, float] = (20.0, 20.0),
        damping_ratio: float | None = None,
    ) -> None:
        if system.motion != "planar" or not hasattr(system.object, "nodal_mass_points"):
            raise ValueError("the counterpart is written for planar systems holding a beam")
        self.system = system
        self.torques = torques
        self.alpha, self.beta = baumgarte
        self.om = validation.object_model(system.object, system.grasps, nodal=True)
        if damping_ratio is not None:
            # modal damping ζ on *every* elastic FE mode (validation's nodal damping carries the beam's retained
            # modes only, leaving the others undamped): D = (M Φ) diag(2 ζ ω) (M Φ)ᵀ, Φ M-orthonormal.
            fe = system.object.fe
            omega2, shapes = scipy.linalg.eigh(fe.K, fe.M)
            elastic = slice(fe.rigid_modes.shape[1], None)
            m_phi = fe.M @ shapes[:, elastic]
            damping = m_phi @ np.diag(2.0 * damping_ratio * np.sqrt(np.abs(omega2[elastic]))) @ m_phi.T
            self.om = dataclasses.replace(self.om, D=0.5 * (damping + damping.T))
        points = self.om.points
        self.n = self.om.n  # nodal DOF
        self.nq = system.nq
        self.B = system.basis  # (6, 3)
        self.dim = 3
        self.T = np.zeros((6 + self.n, self.dim + self.n))
        self.T[:6, : self.dim] = self.B
        self.T[6:, self.dim :] = np.eye(self.n)
        self.u = np.asarray(points.position)  # (K, 3)
        self.m = np.asarray(points.mass)  # (K,)
        self.sqrt_m = np.sqrt(self.m)
        self.J = np.asarray(points.inertia)  # (K, 3, 3) rotary inertia, p axes
        self.phi_d = np.asarray(points.phi_d)  # (K, 3, n)
        self.phi_r = np.asarray(points.phi_r)
        self.C = self.om.C  # (r, n)
        self.r = self.C.shape[0]
        self.cs = [S.shape[1] for S in system.selections]
        self.n_dyn = self.nq + self.dim + self.n
        self.n_con = sum(self.cs) + self.r
        self.evaluations = 0
        self.max_closure = 0.0
        self._last: tuple[np.ndarray, np.ndarray] | None = None

    # ------------------------------------------------------------------ state vector
    def split(self, y: np.ndarray):
        nq, n = self.nq, self.n
        q, dq = y[:nq], y[nq : 2 * nq]
        pose, twist = y[2 * nq : 2 * nq + 3], y[2 * nq + 3 : 2 * nq + 6]
        delta, ddelta = y[2 * nq + 6 : 2 * nq + 6 + n], y[2 * nq + 6 + n :]
        return q, dq, pose, twist, delta, ddelta

    def pack(self, state: State) -> np.ndarray:
        """The counterpart's state for a coopdyn state (its modal q_e mapped to nodal δ = Φ q_e)."""
        phi = self.system.object.modal_matrix
        pose = state.pose
        coordinates = [pose[0, 3], pose[1, 3], np.arctan2(pose[1, 0], pose[0, 0])]
        return np.concatenate((state.q, state.dq, coordinates, state.twist, phi @ state.qe, phi @ state.dqe))

    def pack_static(self, state: State) -> np.ndarray:
        """:meth:`pack` with the nodal deflection replaced by the full FE model's own static one: ``K δ = f_g``
        (gravity on the nodal masses, p axes) under the grasp points' selected displacements of ``state`` and the
        mean-axis conditions ``C δ = 0``. The 22-mode static sag is not an equilibrium of all 60 FE modes; starting
        from it would ring the truncated modes (up to 94 kHz) for the whole run. ``state`` must be at rest."""
        y = self.pack(state)
        system, n = self.system, self.n
        R = state.pose[:3, :3]
        gravity_p = R.T @ system.gravity
        load = np.einsum("k,kan,a->n", self.m, self.phi_d, gravity_p)
        rows, values = [self.C], [np.zeros(self.r)]
        modal = system.grasp_modes
        for S, phi_nodal, phi_modal in zip(system.selections, self.om.grasp_phi, modal, strict=True):
            # selected components in p axes (planar S: x, y, θz are the same in p and world axes about z)
            rows.append(S.T @ phi_nodal)
            values.append(S.T @ (phi_modal @ state.qe))
        A = np.vstack(rows)
        k = A.shape[0]
        matrix = np.block([[self.om.K, A.T], [A, np.zeros((k, k))]])
        delta = np.linalg.lstsq(matrix, np.concatenate((load, *values)), rcond=None)[0][:n]
        nq = self.nq
        y[2 * nq + 6 : 2 * nq + 6 + n] = delta
        return y

    @staticmethod
    def pose_matrix(coordinates: np.ndarray) -> np.ndarray:
        pose = np.eye(4)
        c, s = np.cos(coordinates[2]), np.sin(coordinates[2])
        pose[:2, :2] = [[c, -s], [s, c]]
        pose[:2, 3] = coordinates[:2]
        return pose

    # ------------------------------------------------------------------ KKT
    def _object(self, R, omega, delta, ddelta, gravity):
        """Generalized inertia M (6+n, 6+n) and inertia/gravity forces b (6+n,), summed over the mass points."""
        K, n = len(self.m), self.n
        r = (self.u + self.phi_d @ delta) @ R.T  # (K, 3) r_k = R (u_k + Φ_dk δ)
        Rd = np.einsum("ab,kbn->kan", R, self.phi_d)  # (K, 3, n)
        Rr = np.einsum("ab,kbn->kan", R, self.phi_r)
        Pv = np.zeros((K, 3, 6 + n))
        Pv[:, [0, 1, 2], [0, 1, 2]] = 1.0
        Pv[:, 0, 4], Pv[:, 0, 5] = r[:, 2], -r[:, 1]  # −r̂
        Pv[:, 1, 3], Pv[:, 1, 5] = -r[:, 2], r[:, 0]
        Pv[:, 2, 3], Pv[:, 2, 4] = r[:, 1], -r[:, 0]
        Pv[:, :, 6:] = Rd
        Pw = np.zeros((K, 3, 6 + n))
        Pw[:, [0, 1, 2], [3, 4, 5]] = 1.0
        Pw[:, :, 6:] = Rr
        I_world = R @ self.J @ R.T  # (K, 3, 3)
        weighted = (self.sqrt_m[:, None, None] * Pv).reshape(3 * K, 6 + n)
        M = weighted.T @ weighted + Pw.reshape(3 * K, 6 + n).T @ (I_world @ Pw).reshape(3 * K, 6 + n)
        ud = Rd @ ddelta  # (K, 3)
        wd = Rr @ ddelta
        av0 = np.cross(omega, np.cross(omega, r)) + 2.0 * np.cross(omega, ud)
        b = ((self.m[:, None] * (av0 - gravity)).reshape(3 * K)) @ Pv.reshape(3 * K, 6 + n)
        w = omega + wd
        b[3:6] += np.cross(omega, np.einsum("kab,kb->ka", I_world, w)).sum(axis=0)
        return M, b

    def _grasp(self, i, R, omega, delta, ddelta):
        """G_i (6, 6+n) with V_i = G_i ν, and the drift h_i (6,), at grasp i's material point."""
        u = self.system.grasps[i][:3, 3]
        phi = self.om.grasp_phi[i]
        mp = validation.material_point(R, np.zeros(3), omega, u, phi[:3], phi[3:], delta, ddelta)
        return np.vstack([mp.Pv, mp.Pw]), np.concatenate([mp.av0, mp.aw0])

    def kkt(self, t: float, y: np.ndarray):
        """The KKT matrix (n_dyn + n_con square) and right-hand side at (t, y)."""
        system = self.system
        q, dq, coordinates, twist, delta, ddelta = self.split(y)
        pose = self.pose_matrix(coordinates)
        R = pose[:3, :3]
        twist6 = self.B @ twist
        omega = twist6[3:]
        size = self.n_dyn + self.n_con
        KKT = np.zeros((size, size))
        rhs = np.zeros(size)
        tau = self.torques(t, q, dq)
        arm_rows = system._joint_slices
        terms = [
            arm.terms(q[sl], dq[sl]) for arm, sl in zip(system.arms, arm_rows, strict=True)
        ]  # joint space, world axes
        for sl, term in zip(arm_rows, terms, strict=True):
            KKT[sl, sl] = term.A
            rhs[sl] = tau[sl] - term.c
        M, b = self._object(R, omega, delta, ddelta, system.gravity)
        b[6:] += self.om.K @ delta + self.om.D @ ddelta
        obj = slice(self.nq, self.n_dyn)
        KKT[obj, obj] = self.T.T @ M @ self.T
        rhs[obj] = -self.T.T @ b
        row = self.n_dyn
        closure = 0.0
        for i, (sl, term, S) in enumerate(zip(arm_rows, terms, system.selections, strict=True)):
            G, h = self._grasp(i, R, omega, delta, ddelta)
            c = S.shape[1]
            rows = slice(row, row + c)
            target = validation.grasp_pose(pose, system.grasps[i], self.om.grasp_phi[i], delta)
            error = np.concatenate(
                (
                    term.pose[:3, 3] - target[:3, 3],
                    target[:3, :3] @ pin.log3(target[:3, :3].T @ term.pose[:3, :3]),
                )
            )
            phi = S.T @ error
            dphi = S.T @ (term.J @ dq[sl] - G @ (self.T @ np.concatenate((twist, ddelta))))
            KKT[rows, sl] = S.T @ term.J
            KKT[rows, obj] = -S.T @ G @ self.T
            rhs[rows] = S.T @ (h - term.drift) - 2.0 * self.alpha * dphi - self.beta**2 * phi
            closure = max(closure, float(np.abs(phi).max()))
            row += c
        mean = slice(row, row + self.r)
        KKT[mean, self.nq + self.dim : self.n_dyn] = self.C
        rhs[mean] = -2.0 * self.alpha * (self.C @ ddelta) - self.beta**2 * (self.C @ delta)
        closure = max(closure, float(np.abs(self.C @ delta).max()))
        KKT[: self.n_dyn, self.n_dyn :] = KKT[self.n_dyn :, : self.n_dyn].T
        return KKT, rhs, closure

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """ẏ at (t, y): one KKT solve (LU)."""
        KKT, rhs, closure = self.kkt(t, y)
        self.evaluations += 1
        self.max_closure = max(self.max_closure, closure)
        x = np.linalg.solve(KKT, rhs)
        self._last = (y.copy(), KKT)
        _, dq, _, twist, _, ddelta = self.split(y)
        return np.concatenate(
            (dq, x[: self.nq], twist, x[self.nq : self.nq + self.dim], ddelta, x[self.nq + 3 : self.n_dyn])
        )

    def jacobian(self, t: float, y: np.ndarray) -> np.ndarray:
        """Kinematic identities, the elastic forces and the Baumgarte terms through the KKT inverse.

        With x = KKT⁻¹ rhs: the elastic rows of rhs hold ``−K δ − D δ̇`` and the constraint rows ``−β² φ − 2α φ̇``
        with ``∂φ/∂(q, pose, δ) = ∂φ̇/∂(q̇, V_p, δ̇) = Γ``, the constraint block of the KKT matrix. (The
        configuration dependence of the inertia and of the drifts is left out: it is not stiff.) The torque law's
        derivatives (a joint PD is stiff) are taken by central differences.
        """
        if self._last is not None and np.array_equal(self._last[0], y):
            KKT = self._last[1]
        else:
            KKT = self.kkt(t, y)[0]
        nq, n, size, n_dyn = self.nq, self.n, y.size, self.n_dyn
        jac = np.zeros((size, size))
        positions = np.r_[0:nq, 2 * nq : 2 * nq + 3, 2 * nq + 6 : 2 * nq + 6 + n]  # order of the KKT unknowns
        velocities = np.r_[nq : 2 * nq, 2 * nq + 3 : 2 * nq + 6, 2 * nq + 6 + n : size]
        jac[positions, velocities] = 1.0
        inverse = np.linalg.inv(KKT)[:n_dyn]
        constraints = KKT[n_dyn:, :n_dyn]  # Γ
        to_constraints = inverse[:, n_dyn:] @ constraints
        elastic = inverse[:, nq + self.dim : n_dyn]
        d_positions = -(self.beta**2) * to_constraints
        d_positions[:, nq + self.dim :] -= elastic @ self.om.K
        d_velocities = -2.0 * self.alpha * to_constraints
        d_velocities[:, nq + self.dim :] -= elastic @ self.om.D
        # the torque law (a stiff joint PD): ∂τ/∂q, ∂τ/∂q̇ by central differences, into the arms' rows
        q, dq = y[:nq], y[nq : 2 * nq]
        d_tau_q, d_tau_dq = np.empty((nq, nq)), np.empty((nq, nq))
        for j in range(nq):
            step = np.zeros(nq)
            step[j] = 1e-6
            d_tau_q[:, j] = (self.torques(t, q + step, dq) - self.torques(t, q - step, dq)) / 2e-6
            d_tau_dq[:, j] = (self.torques(t, q, dq + step) - self.torques(t, q, dq - step)) / 2e-6
        d_positions[:, :nq] += inverse[:, :nq] @ d_tau_q
        d_velocities[:, :nq] += inverse[:, :nq] @ d_tau_dq
        jac[np.ix_(velocities, positions)] = d_positions
        jac[np.ix_(velocities, velocities)] = d_velocities
        return jac

    def tolerances(self, atol: float) -> np.ndarray:
        """Absolute tolerances: ``atol`` on positions, scaled by the nodal model's ω on velocities."""
        nq, n = self.nq, self.n
        omega_max = 2 * np.pi * float(np.max(self.system.object.frequencies_hz))
        tol = np.full(2 * nq + 6 + 2 * n, atol)
        tol[nq : 2 * nq] = atol * omega_max
        tol[2 * nq + 3 : 2 * nq + 6] = atol * omega_max
        tol[2 * nq + 6 + n :] = atol * omega_max
        return tol
