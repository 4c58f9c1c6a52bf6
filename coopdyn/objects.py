"""Rigid, flexible (modal beam) and articulated objects behind one interface (paper eqs. (1)–(8)).

Every object is described by its :class:`MassPoints` — an exact quadrature of its kinetic energy under the
linear floating-frame kinematics of eq. (2): material point k sits at ``r_k = R (u_k + Φ_dk q_e)`` from the
origin of the object frame p and its section/body turns by ``Φ_rk q_e`` — and by its elastic stiffness and
damping. One implementation, :meth:`ModalBody.newton_euler`, turns that into eq. (8) for every object.

Frames: ``u_k``, ``Φ_dk``, ``Φ_rk``, ``J_k`` are in p axes (undeformed body); ``R`` is the world rotation of p;
``ν = [v_p; ω_p; q̇_e]`` with v_p, ω_p the twist of p's origin in world axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np
import numpy.typing as npt
import pinocchio as pin
import scipy.linalg
import trimesh

from coopdyn._compiled import as_compiled, cross, matmul, matvec
from coopdyn.errors import ModelError, StateError
from coopdyn.flexible import sections as _sections
from coopdyn.flexible.assembly import BeamFE, assemble_beam, quadrature_points
from coopdyn.flexible.elements import N_GAUSS
from coopdyn.flexible.modes import free_free_modes, modal_damping, rayleigh_damping
from coopdyn.flexible.sections import Section, check_positive

PLANAR_AXES = (0, 1, 5)
"""Rows vx, vy, ωz of a 6-D twist: the rigid motions of a planar object."""

DEFAULT_N_MODES = 4
"""Modes kept by :class:`BeamObject` when neither ``n_modes`` nor ``max_frequency_hz`` is given."""


def skew(a: np.ndarray) -> np.ndarray:
    """Cross-product matrix (3, 3) of a (3,) vector: ``skew(a) @ b == a × b`` (``pin.skew``, 0.2 µs)."""
    return pin.skew(np.asarray(a, dtype=float))


# ------------------------------------------------------------------------------------------------ mass points


@dataclass(frozen=True)
class MassPoints:
    """Exact quadrature of an object's kinetic energy (K points, N elastic coordinates), frame p.

    ``position (K, 3)`` undeformed positions u_k; ``mass (K,)``; ``inertia (K, 3, 3)`` rotary inertia J_k
    about the point, p axes; ``phi_d (K, 3, N)`` / ``phi_r (K, 3, N)`` displacement / rotation per unit q_e.
    """

    position: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    phi_d: np.ndarray
    phi_r: np.ndarray

    def __post_init__(self) -> None:
        k = len(self.mass)
        n = np.shape(self.phi_d)[-1] if np.ndim(self.phi_d) == 3 else -1
        shapes = {
            "position": (k, 3),
            "mass": (k,),
            "inertia": (k, 3, 3),
            "phi_d": (k, 3, n),
            "phi_r": (k, 3, n),
        }
        for name, shape in shapes.items():
            value = np.array(getattr(self, name), dtype=float)
            if value.shape != shape or not np.all(np.isfinite(value)):
                raise ModelError(f"MassPoints.{name}: expected finite array of shape {shape}, got {value.shape}")
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    @property
    def n_modes(self) -> int:
        return self.phi_d.shape[2]


@dataclass(frozen=True)
class FloatingFrameInvariants:
    """Sums over the mass points (p axes) from which eq. (8) follows for any R, ω, q_e, q̇_e.

    ``m = Σ m_k``; ``s0 = Σ m_k u_k`` (3,); ``S1 = Σ m_k Φ_dk`` (3, N); ``P0 = Σ m_k u_k u_kᵀ`` (3, 3);
    ``P1[a, b, n] = Σ m_k u_ka Φ_dk[b, n]`` (3, 3, N); ``P2[a, b, n, l] = Σ m_k Φ_dk[a, n] Φ_dk[b, l]``
    (3, 3, N, N); ``J0 = Σ J_k`` (3, 3); ``H1 = Σ J_k Φ_rk`` (3, N);
    ``Mee = Σ m_k Φ_dkᵀ Φ_dk + Φ_rkᵀ J_k Φ_rk`` (N, N).
    """

    m: float
    s0: np.ndarray
    S1: np.ndarray
    P0: np.ndarray
    P1: np.ndarray
    P2: np.ndarray
    J0: np.ndarray
    H1: np.ndarray
    Mee: np.ndarray

    @classmethod
    def from_points(cls, pts: MassPoints) -> FloatingFrameInvariants:
        m, u, pd, pr, J = pts.mass, pts.position, pts.phi_d, pts.phi_r, pts.inertia
        mee = np.einsum("k,kan,kal->nl", m, pd, pd) + np.einsum("kan,kab,kbl->nl", pr, J, pr)
        return cls(
            m=float(m.sum()),
            s0=m @ u,
            S1=np.einsum("k,kan->an", m, pd),
            P0=np.einsum("k,ka,kb->ab", m, u, u),
            P1=np.einsum("k,ka,kbn->abn", m, u, pd),
            P2=np.einsum("k,kan,kbl->abnl", m, pd, pd),
            J0=J.sum(axis=0),
            H1=np.einsum("kab,kbn->an", J, pr),
            Mee=0.5 * (mee + mee.T),
        )

    @cached_property
    def kernel_arrays(self) -> tuple:
        """The invariants as the compiled eq. (8) takes them (:func:`coopdyn._compiled.as_compiled` arrays, not to be
        modified; ``m`` a float): ``m, s0, S1, P0``, P1 as (9, N), P2 as (N, 9 N) — row n holding
        ``P2[:, :, n, :]`` (contracting its third index from the left) — ``J0, H1, Mee``."""
        n = self.S1.shape[1]
        p1 = self.P1.reshape(9, n)
        p2 = self.P2.transpose(2, 0, 1, 3).reshape(n, 9 * n)
        arrays = [as_compiled(a) for a in (self.s0, self.S1, self.P0, p1, p2, self.J0, self.H1, self.Mee)]
        return (float(self.m), *arrays)


def floating_frame_dynamics(
    inv: FloatingFrameInvariants,
    rotation: np.ndarray,
    omega: np.ndarray,
    qe: np.ndarray,
    dqe: np.ndarray,
    gravity: np.ndarray,
    stiffness: np.ndarray,
    damping: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (8) at p's origin, world axes: ``M ν̇ + c = [f_p; n_p; Q_p]`` with ``ν = [v_p; ω_p; q̇_e]``.

    Per mass point k (ρ_k = u_k + Φ_dk q_e, r_k = R ρ_k, J_k = point Jacobian ``[[I, −r̂_k, RΦ_dk], [0, I, RΦ_rk]]``):
    translational ``M += m_k J_linᵀ J_lin``, ``c += m_k J_linᵀ (ω×(ω×r_k) + 2 ω×(RΦ_dk q̇_e))``; rotary
    ``M += [[I_k, I_k RΦ_rk], [(RΦ_rk)ᵀ I_k, (RΦ_rk)ᵀ I_k RΦ_rk]]`` on (ω, q_e), ``c_ω += ω × I_k ω_k`` with
    ``I_k = R J_k Rᵀ``, ``ω_k = ω + RΦ_rk q̇_e``; gravity ``c −= M[:, :3] g``; elastic ``c_e += K q_e + D q̇_e``.
    The sums over k are taken once (:class:`FloatingFrameInvariants`), so the cost is independent of K.
    This model conserves energy exactly: ``νᵀ c_velocity = ½ νᵀ Ṁ ν``.

    Dependence on q_e (nothing is truncated; every term is exact for the linear kinematics r = R(u + Φ_d q_e)):
    ``m I``, ``M S_de = R S1``, ``m_ee`` are constant; the first moment ``M Ŝ_rᵀ = −(R s)^`` (s = s0 + S1 q_e)
    and the elastic–rotation coupling ``M S_re`` are affine in q_e; the inertia tensor ``I_0p`` is quadratic in
    q_e. In c: ``f_c = ω×(ω×R s) + 2 ω×R S1 q̇_e`` is affine in q_e; ``n_c`` is quadratic in q_e (through I_0p)
    plus the affine Coriolis term ``2 R Σ m ρ×(ω_b×Φ_d q̇_e)``; ``Q_c`` is affine in q_e. All velocity terms are
    quadratic in (ω, q̇_e).

    Shapes: rotation (3, 3); omega, gravity (3,) world; qe, dqe (N,); stiffness, damping (N, N).
    Returns M (6+N, 6+N) symmetric and c (6+N,). Compiled (:func:`_floating_frame`); the first call of a process
    loads it from numba's cache.
    """
    vectors = (as_compiled(a) for a in (rotation, omega, qe, dqe, gravity, stiffness, damping))
    return _floating_frame(*inv.kernel_arrays, *vectors)


@numba.njit(cache=True)
def _floating_frame(m, s0, S1, P0, P1, P2, J0, H1, Mee, rotation, omega, qe, dqe, gravity, stiffness, damping):
    """:func:`floating_frame_dynamics` on the invariants' :attr:`~FloatingFrameInvariants.kernel_arrays`
    (C-contiguous float64 arrays throughout). Loops over the small (3 × 3, 9 × N) blocks; products with R as
    :func:`coopdyn._compiled.matmul` products."""
    R = rotation
    N = qe.shape[0]
    wb = matvec(R.T, omega)  # body-axes angular velocity
    s = s0 + matvec(S1, qe)  # Σ m ρ, ρ = u + Φ_d q_e
    s1_rate = matvec(S1, dqe)  # Σ m Φ_d q̇_e
    h1_rate = matvec(H1, dqe)  # Σ J Φ_r q̇_e
    # F[(b, c), l] = Σ m ρ_b Φ_d[c, l] = P1 + Σ_n q_e,n P2[n];
    # X[(b, a), l] = Σ_n q̇_e,n P2[n] = Σ m Φ_d[a, l] (Φ_d q̇_e)_b
    F = P1 + matvec(P2.T, qe).reshape(9, N)
    X = matvec(P2.T, dqe).reshape(9, N)
    F_qe = matvec(F, qe)
    F_dqe = matvec(F, dqe)
    P1_qe = matvec(P1, qe)
    theta = np.empty((3, 3))  # Σ m ρ ρᵀ
    for a in range(3):
        for b in range(3):
            theta[a, b] = P0[a, b] + P1_qe[3 * b + a] + F_qe[3 * a + b]
    trace = theta[0, 0] + theta[1, 1] + theta[2, 2]
    i_body = J0 - theta  # I_0p in body axes: tr(Θ) I − Θ + J0
    for a in range(3):
        i_body[a, a] += trace
    m_we_body = H1.copy()  # Σ m ρ̂ Φ_d + Σ J Φ_r: rows (ε_abc F[(b, c)])_a
    m_we_body[0] += F[5] - F[7]
    m_we_body[1] += F[6] - F[2]
    m_we_body[2] += F[1] - F[3]

    M = np.zeros((6 + N, 6 + N))
    rs = matvec(R, s)
    for a in range(3):
        M[a, a] = m
    M[3, 1], M[3, 2], M[4, 0], M[4, 2], M[5, 0], M[5, 1] = -rs[2], rs[1], rs[2], -rs[0], -rs[1], rs[0]  # (R s)^
    for a in range(3):
        for b in range(3):
            M[a, 3 + b] = -M[3 + a, b]  # M Ŝ_rᵀ
    M[:3, 6:] = matmul(R, S1)  # M S_de
    M[3:6, 3:6] = matmul(matmul(R, i_body), R.T)  # I_0p
    M[3:6, 6:] = matmul(R, m_we_body)  # M S_re
    M[6:, :6] = M[:6, 6:].T
    M[6:, 6:] = Mee  # m_ee

    # velocity terms [f_c; n_c; Q_c] in body axes, then rotated to world
    f_b = cross(wb, cross(wb, s) + 2.0 * s1_rate)  # ω×(ω×s) + 2 ω×(S1 q̇_e)
    spin = matvec(i_body, wb) + h1_rate
    n_b = cross(wb, spin)
    g_trace = F_dqe[0] + F_dqe[4] + F_dqe[8]  # G = Σ m (Φ_d q̇_e) ρᵀ, G[a, b] = F_dqe[3 b + a]
    for a in range(3):
        n_b[a] += 2.0 * (wb[a] * g_trace - (F_dqe[a] * wb[0] + F_dqe[3 + a] * wb[1] + F_dqe[6 + a] * wb[2]))
    w_hat = np.array([[0.0, -wb[2], wb[1]], [wb[2], 0.0, -wb[0]], [-wb[1], wb[0], 0.0]])
    # (ω̂ω̂)ᵀ = ω̂ω̂ and ω̂ᵀ = −ω̂: the flattened transposes the contractions need.
    q_c = matvec(F.T, matmul(w_hat, w_hat).reshape(9)) - 2.0 * matvec(X.T, w_hat.reshape(9))
    c = np.empty(6 + N)
    c[:3] = matvec(R, f_b)
    c[3:6] = matvec(R, n_b)
    c[6:] = q_c + matvec(stiffness, qe) + matvec(damping, dqe)
    for r in range(6 + N):  # eq. (8): v̇_p − g
        c[r] -= M[r, 0] * gravity[0] + M[r, 1] * gravity[1] + M[r, 2] * gravity[2]
    return M, c


# -------------------------------------------------------------------------------------------------- helpers


def _state(name: str, value, n: int) -> np.ndarray:
    """Fast shape check of a hot-path input."""
    v = np.asarray(value, dtype=float)
    if v.shape != (n,):
        v = v.reshape(-1)
        if v.shape != (n,):
            raise StateError(f"{name} must have {n} entries, got shape {np.shape(value)}")
    return v


def _vector(name: str, value, n: int, error=ModelError) -> np.ndarray:
    try:
        v = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise error(f"{name} must be {n} numbers, got {value!r}") from None
    if v.shape != (n,) or not np.all(np.isfinite(v)):
        raise error(f"{name} must be {n} finite numbers, got {value!r}")
    return v


def _matrix(name: str, value, n: int, symmetric: bool = True, psd: bool = True) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a {n}x{n} matrix, got {value!r}") from None
    if a.ndim == 1 and a.shape == (n,):
        a = np.diag(a)
    if a.shape != (n, n) or not np.all(np.isfinite(a)):
        raise ModelError(f"{name} must be a finite {n}x{n} matrix, got {value!r}")
    scale = max(float(np.max(np.abs(a))), 1e-300)
    if symmetric and not np.allclose(a, a.T, rtol=0, atol=1e-9 * scale):
        raise ModelError(f"{name} must be symmetric, got {value!r}")
    a = 0.5 * (a + a.T) if symmetric else a
    if psd and n and np.min(np.linalg.eigvalsh(a)) < -1e-9 * scale:
        raise ModelError(f"{name} must be positive semi-definite, got eigenvalues {np.linalg.eigvalsh(a)}")
    return a


def _pose(name: str, value) -> np.ndarray:
    if value is None:
        return np.eye(4)
    try:
        T = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a 4x4 homogeneous matrix, got {value!r}") from None
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise ModelError(f"{name} must be a finite 4x4 homogeneous matrix, got {value!r}")
    R = T[:3, :3]
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-9) or np.linalg.det(R) < 0 or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ModelError(f"{name} is not a rigid transform (orthonormal rotation, last row [0 0 0 1]): {value!r}")
    return T


def box_inertia(mass: float, size) -> np.ndarray:
    """Inertia (3, 3) about the centre of a uniform box of extents ``size`` (3,)."""
    a, b, c = size
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


# ---------------------------------------------------------------------------------------------- base class


class ModalBody:
    """What every object shares: mass, com, generic frequencies, ``displacement`` and ``newton_euler``.

    Subclasses provide ``mass_points``, ``stiffness``, ``damping``, ``planar``, ``modes_at`` and ``contains``.
    """

    planar: bool = False
    mass_points: MassPoints
    stiffness: np.ndarray
    damping: np.ndarray

    @property
    def n_modes(self) -> int:
        """N, number of elastic coordinates."""
        return self.mass_points.n_modes

    @property
    def mass(self) -> float:
        """Total mass (kg)."""
        return float(self.mass_points.mass.sum())

    @property
    def com(self) -> np.ndarray:
        """Undeformed centre of mass (3,) in frame p (for a RigidObject: in its own frame, see there)."""
        pts = self.mass_points
        return pts.mass @ pts.position / pts.mass.sum()

    @cached_property
    def invariants(self) -> FloatingFrameInvariants:
        """The floating-frame sums of :attr:`mass_points` (computed once)."""
        return FloatingFrameInvariants.from_points(self.mass_points)

    @cached_property
    def frequencies_hz(self) -> np.ndarray:
        """Free-free frequencies (N,) Hz of the elastic coordinates, from the mass points at q_e = 0.

        ``K x = ω² (m_ee − M_er M_rr⁻¹ M_re) x``: the rigid block (planar: vx, vy, ωz) is condensed out.
        """
        N = self.n_modes
        if N == 0:
            return np.zeros(0)
        M, _ = self.newton_euler(np.eye(3), np.zeros(3), np.zeros(N), np.zeros(N), np.zeros(3))
        r = list(PLANAR_AXES) if self.planar else list(range(6))
        e = list(range(6, 6 + N))
        Mc = M[np.ix_(e, e)] - M[np.ix_(e, r)] @ np.linalg.solve(M[np.ix_(r, r)], M[np.ix_(r, e)])
        lam = scipy.linalg.eigh(self.stiffness, 0.5 * (Mc + Mc.T), eigvals_only=True)
        return np.sqrt(np.maximum(lam, 0.0)) / (2 * np.pi)

    def displacement(self, point: npt.ArrayLike, qe: npt.ArrayLike, **kwargs) -> np.ndarray:
        """``[Φ_d; Φ_r] q_e`` (6,): displacement and small rotation of the material point ``point`` (3,), p axes."""
        qe = _vector("qe", qe, self.n_modes, StateError)
        return self.modes_at(point, **kwargs) @ qe

    def newton_euler(
        self,
        rotation: npt.ArrayLike,
        omega: npt.ArrayLike,
        qe: npt.ArrayLike,
        dqe: npt.ArrayLike,
        gravity: npt.ArrayLike,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Eq. (8) in world coordinates at p's origin: (M (6+N, 6+N), c (6+N,)), see :func:`floating_frame_dynamics`.

        rotation (3, 3) world rotation of p; omega (3,) world angular velocity; qe, dqe (N,); gravity (3,) world.
        The object obeys ``M ν̇ + c = [f_p; n_p; Q_p]`` with ``ν = [v_p; ω_p; q̇_e]``.
        """
        N = self.n_modes
        R = np.asarray(rotation, dtype=float)
        if R.shape != (3, 3):
            raise StateError(f"rotation must be 3x3, got shape {R.shape}")
        return floating_frame_dynamics(
            self.invariants,
            R,
            _state("omega", omega, 3),
            _state("qe", qe, N),
            _state("dqe", dqe, N),
            _state("gravity", gravity, 3),
            self.stiffness,
            self.damping,
        )


# ------------------------------------------------------------------------------------------------- rigid


class RigidObject(ModalBody):
    """A rigid body (N = 0): ``RigidObject(mass, com=(0, 0, 0), inertia=None, size=None, mesh=None, pose=None)``.

    ``com`` (3,) and ``inertia`` (3, 3, about the com) are in the body's **own frame**; ``pose`` (4, 4) is that
    frame in p (identity for a stand-alone object, the part's placement in an :class:`ArticulatedObject`).
    ``inertia=None`` with ``size`` gives the uniform box. ``size`` (3,) are box extents centred at the com, in
    own axes, used by :meth:`contains` (and drawings); ``mesh`` (a trimesh, own frame) replaces the box.
    Without size or mesh, every point is accepted as on the body. ``mass_points`` is one point, in p.
    """

    def __init__(
        self,
        mass: float,
        com: npt.ArrayLike = (0.0, 0.0, 0.0),
        inertia: npt.ArrayLike | None = None,
        size: npt.ArrayLike | None = None,
        mesh: trimesh.Trimesh | None = None,
        pose: npt.ArrayLike | None = None,
    ) -> None:
        self.mass_value = check_positive("mass", mass)
        self.com_own = _vector("com", com, 3)
        self.size = None if size is None else np.array([check_positive(f"size[{i}]", s) for i, s in enumerate(size)])
        if self.size is not None and len(self.size) != 3:
            raise ModelError(f"size must be 3 box extents (m), got {size!r}")
        if inertia is None:
            if self.size is None:
                raise ModelError("inertia is required (3x3 about the com), or give size for a uniform box")
            inertia = box_inertia(self.mass_value, self.size)
        self.inertia = _matrix("inertia", inertia, 3)
        self.mesh = mesh
        self.pose = _pose("pose", pose)
        self.stiffness = np.zeros((0, 0))
        self.damping = np.zeros((0, 0))

    @property
    def com(self) -> np.ndarray:  # type: ignore[override]
        """Centre of mass (3,) in the object's own frame (= frame p when ``pose`` is the identity)."""
        return self.com_own.copy()

    @property
    def mass(self) -> float:
        return self.mass_value

    @classmethod
    def from_mesh(cls, mesh, density: float, pose: npt.ArrayLike | None = None) -> RigidObject:
        """Uniform body of a watertight mesh (path or ``trimesh.Trimesh``, mesh frame = own frame).

        Mass, com and inertia about the com from ``trimesh`` mass properties at ``density`` (kg/m³).
        """
        rho = check_positive("density", density)
        tm = _sections.load_mesh(mesh) if not isinstance(mesh, trimesh.Trimesh) else _sections.check_mesh(mesh)
        tm = tm.copy()
        tm.density = rho
        props = tm.mass_properties
        return cls(
            props.mass,
            com=props.center_mass,
            inertia=props.inertia,
            size=tm.extents,
            mesh=tm,
            pose=pose,
        )

    @cached_property
    def mass_points(self) -> MassPoints:  # type: ignore[override]
        R, t = self.pose[:3, :3], self.pose[:3, 3]
        return MassPoints(
            position=(R @ self.com_own + t)[None],
            mass=np.array([self.mass_value]),
            inertia=(R @ self.inertia @ R.T)[None],
            phi_d=np.zeros((1, 3, 0)),
            phi_r=np.zeros((1, 3, 0)),
        )

    def contains(self, point: npt.ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``point`` (3,), in the object's **own frame**, lies on the body (mesh, else box, else True)."""
        x = _vector("point", point, 3)
        if self.mesh is not None:
            return bool(trimesh.proximity.signed_distance(self.mesh, x[None])[0] >= -tol)
        if self.size is not None:
            return bool(np.all(np.abs(x - self.com_own) <= self.size / 2 + tol))
        return True

    def modes_at(self, point: npt.ArrayLike) -> np.ndarray:
        """(6, 0): a rigid body has no elastic coordinates. ``point`` must lie on the body (ModelError)."""
        x = _vector("point", point, 3)
        if not self.contains(x):
            raise ModelError(f"point {x.tolist()} is outside the rigid object")
        return np.zeros((6, 0))


# -------------------------------------------------------------------------------------------------- beam


class BeamObject(ModalBody):
    """Free-free modal beam of 3D frame elements (Rayleigh beam), frame p at its undeformed centre by default.

    ``BeamObject(length, E, rho, section, G=None, nu=0.33, n_elements=20, n_modes=None,
    max_frequency_hz=None, damping_ratio=0.0, rayleigh=None, planar=False, frame=None)``

    - ``section``: a :class:`~coopdyn.flexible.sections.Section` or one per element (non-uniform beam).
    - ``G`` shear modulus, default ``E / (2 (1 + nu))``.
    - modes: the ``n_modes`` lowest elastic free-free modes, or those below ``max_frequency_hz``, else
      :data:`DEFAULT_N_MODES`; mass-normalised, ``K_ee = diag(ω²)``.
    - damping: modal ratio ``damping_ratio`` (scalar or (N,)), or ``rayleigh=(α, β)`` giving ``Φᵀ(αM+βK)Φ``.
    - ``planar``: keep only the in-plane DOF [ux, uy, θz] of p's x–y plane (axial + in-plane bending).
    - ``frame`` (4, 4): the beam's axis frame in p (x along the axis, y the section's width axis); the beam
      runs over ``s ∈ [−L/2, L/2]`` of it. Default identity: centred at p, along p's x.

    Attributes (design notes): ``length, E, G, rho, area, Iy, Iz, J`` (floats for a uniform beam, (n_elements,)
    arrays otherwise), ``n_elements``, ``frequencies_hz``; for the reference solver: ``fe`` (:class:`BeamFE`,
    nodal DOF in p axes), ``modal_matrix`` (ndof, N), ``omega2`` (N,), :meth:`nodal_mass_points`,
    :meth:`nodal_displacement`.
    """

    def __init__(
        self,
        length: float,
        E: float,
        rho: float,
        section: Section | list[Section] | None = None,
        G: float | None = None,
        nu: float = 0.33,
        n_elements: int = 20,
        n_modes: int | None = None,
        max_frequency_hz: float | None = None,
        damping_ratio: float | npt.ArrayLike = 0.0,
        rayleigh: tuple[float, float] | None = None,
        planar: bool = False,
        frame: npt.ArrayLike | None = None,
        n_gauss: int = N_GAUSS,
        _mesh: trimesh.Trimesh | None = None,
        _mesh_pose: np.ndarray | None = None,
    ) -> None:
        self.length = check_positive("length", length)
        self.E = check_positive("E", E)
        self.rho = check_positive("rho", rho)
        if G is None:
            nu_f = float(nu)
            if not math.isfinite(nu_f) or not -1.0 < nu_f < 0.5:
                raise ModelError(f"nu (Poisson's ratio) must lie in (-1, 0.5), got {nu!r}")
            self.G = self.E / (2.0 * (1.0 + nu_f))
        else:
            self.G = check_positive("G", G)
        if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
            raise ModelError(f"n_elements must be an integer >= 1, got {n_elements!r}")
        if n_gauss < N_GAUSS:
            raise ModelError(f"n_gauss must be >= {N_GAUSS} (exact mass quadrature), got {n_gauss!r}")
        self.n_elements = int(n_elements)
        self.n_gauss = int(n_gauss)
        self.sections = self._sections(section)
        self.planar = bool(planar)
        self.frame = _pose("frame", frame)
        if self.planar and not (
            np.allclose(self.frame[:3, 2], [0, 0, 1], atol=1e-12) and abs(self.frame[2, 3]) < 1e-12
        ):
            raise ModelError(f"planar beam: frame must keep z (rotation about z, offset in the x-y plane): {frame!r}")
        self.mesh = _mesh
        self.mesh_pose = _mesh_pose  # pose of p in the mesh's coordinates (from_mesh), else None
        s_nodes = np.linspace(-self.length / 2, self.length / 2, self.n_elements + 1)
        self.fe: BeamFE = assemble_beam(
            s_nodes,
            self.sections,
            self.E,
            self.G,
            self.rho,
            rotation=self.frame[:3, :3],
            origin=self.frame[:3, 3],
            planar=self.planar,
            n_gauss=self.n_gauss,
        )
        if n_modes is None and max_frequency_hz is None:
            n_modes = min(DEFAULT_N_MODES, self.fe.ndof - self.fe.rigid_modes.shape[1])
        n_rigid = self.fe.rigid_modes.shape[1]
        self.omega2, self.modal_matrix = free_free_modes(
            self.fe.K, self.fe.M, n_rigid, n_modes, max_frequency_hz, rigid_modes=self.fe.rigid_modes
        )
        self.stiffness = np.diag(self.omega2)  # K_ee
        if rayleigh is not None:
            if np.any(np.asarray(damping_ratio, dtype=float) != 0):
                raise ModelError("give either damping_ratio or rayleigh, not both")
            alpha, beta = (float(v) for v in rayleigh)
            self.rayleigh: tuple[float, float] | None = (alpha, beta)
            self.damping = rayleigh_damping(alpha, beta, self.modal_matrix, self.fe.M, self.fe.K)
        else:
            self.rayleigh = None
            self.damping = modal_damping(self.omega2, damping_ratio)  # D_ee
        self.damping_ratio = damping_ratio

    def _sections(self, section) -> list[Section]:
        if section is None:
            raise ModelError("section is required (rectangle, circle, tube or explicit)")
        secs = [section] * self.n_elements if isinstance(section, Section) else list(section)
        if len(secs) != self.n_elements or not all(isinstance(s, Section) for s in secs):
            raise ModelError(f"section must be a Section or {self.n_elements} Sections (one per element)")
        for i, s in enumerate(secs):
            for name in ("area", "Iy", "Iz", "J"):
                check_positive(f"section[{i}].{name}", getattr(s, name))
        return secs

    def _section_values(self, name: str):
        v = np.array([getattr(s, name) for s in self.sections])
        return float(v[0]) if np.all(v == v[0]) else v

    area = property(lambda self: self._section_values("area"), doc="Section area (m²).")
    Iy = property(lambda self: self._section_values("Iy"), doc="∫z² dA (m⁴): bending in the x–z plane.")
    Iz = property(lambda self: self._section_values("Iz"), doc="∫y² dA (m⁴): bending in the x–y plane.")
    J = property(lambda self: self._section_values("J"), doc="Torsion constant (m⁴).")

    @classmethod
    def from_mesh(
        cls, mesh, E: float, rho: float, n_elements: int = 20, length: float | None = None, **kwargs
    ) -> BeamObject:
        """Beam of a watertight bar mesh (path or ``trimesh.Trimesh``): non-uniform sections from slices.

        Frame p: origin at the mesh's centre of mass, axes its principal inertia axes
        (:func:`~coopdyn.flexible.sections.mesh_axis_frame`; x the long axis). Length: extent of the vertices
        along x. Sections: ``mesh.section`` at each element's midpoint (:func:`slice_mesh`; torsion constant
        estimated as A⁴/(4π² Ip)). ``length``, if given, must agree with the mesh's within 0.1 %.
        ``mesh_pose`` (4, 4) of the result is frame p in the mesh's coordinates. Other keywords as the
        constructor.
        """
        tm = _sections.load_mesh(mesh) if not isinstance(mesh, trimesh.Trimesh) else _sections.check_mesh(mesh)
        origin, axes = _sections.mesh_axis_frame(tm)
        x = (np.asarray(tm.vertices) - origin) @ axes[:, 0]
        x0, x1 = float(x.min()), float(x.max())
        mesh_length = x1 - x0
        if length is not None and abs(check_positive("length", length) - mesh_length) > 1e-3 * mesh_length:
            raise ModelError(f"length={length!r} disagrees with the mesh's length {mesh_length:.6g} m along its axis")
        if isinstance(n_elements, bool) or not isinstance(n_elements, (int, np.integer)) or n_elements < 1:
            raise ModelError(f"n_elements must be an integer >= 1, got {n_elements!r}")
        stations = x0 + (np.arange(n_elements) + 0.5) * mesh_length / n_elements
        secs = _sections.slice_mesh(tm, origin, axes, stations)
        frame = np.eye(4)
        frame[0, 3] = 0.5 * (x0 + x1)
        mesh_pose = np.eye(4)
        mesh_pose[:3, :3], mesh_pose[:3, 3] = axes, origin
        return cls(
            mesh_length,
            E,
            rho,
            section=secs,
            n_elements=n_elements,
            frame=frame,
            _mesh=tm,
            _mesh_pose=mesh_pose,
            **kwargs,
        )

    # ------------------------------------------------------------------ geometry
    def _axis_coordinates(self, point: np.ndarray) -> tuple[float, np.ndarray]:
        """(s, (y, z)) of ``point`` (3,) of p in the axis frame."""
        d = self.frame[:3, :3].T @ (point - self.frame[:3, 3])
        return float(d[0]), d[1:]

    def contains(self, point: npt.ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``point`` (3,) of p lies in the undeformed beam (within ``tol`` metres)."""
        x = _vector("point", point, 3)
        s, yz = self._axis_coordinates(x)
        half = self.length / 2
        if not -half - tol <= s <= half + tol:
            return False
        if self.mesh is not None:
            xm = self.mesh_pose[:3, :3] @ x + self.mesh_pose[:3, 3]
            return bool(trimesh.proximity.signed_distance(self.mesh, xm[None])[0] >= -tol)
        e, _ = self.fe.element_of(s)
        return self.sections[e].contains(yz[0], yz[1], tol)

    def nodal_displacement(self, point: npt.ArrayLike) -> np.ndarray:
        """[Φ_d; Φ_r] (6, ndof) of the nodal DOF at the material point ``point`` (3,) of p.

        Interpolated with the element shape functions at the point's axis coordinate; an off-axis point of
        the section moves rigidly with it: ``Φ_d = N_d − ê N_r``, ``Φ_r = N_r`` (e = offset from the axis).
        """
        x = _vector("point", point, 3)
        if not self.contains(x):
            s, yz = self._axis_coordinates(x)
            raise ModelError(
                f"point {x.tolist()} is outside the beam (axis coordinate s={s:.6g} m, section offset "
                f"{yz.tolist()} m; the beam spans s in [{-self.length / 2:g}, {self.length / 2:g}])"
            )
        s, _ = self._axis_coordinates(x)
        e, xi = self.fe.element_of(s)
        Nd, Nr = self.fe.axis_interpolation(np.array([e]), np.array([xi]))
        on_axis = self.frame[:3, 3] + np.clip(s, -self.length / 2, self.length / 2) * self.frame[:3, 0]
        offset = x - on_axis
        return np.vstack([Nd[0] - skew(offset) @ Nr[0], Nr[0]])

    def modes_at(self, point: npt.ArrayLike) -> np.ndarray:
        """Φ(i) = [Φ_d; Φ_r] (6, N) at the material point ``point`` (3,) of p (eqs. (4)–(6))."""
        return self.nodal_displacement(point) @ self.modal_matrix

    # ------------------------------------------------------------------ quadrature
    def _gauss_points(self, phi: np.ndarray) -> MassPoints:
        e, xi, wl = quadrature_points(self.fe, self.n_gauss)
        Nd, Nr = self.fe.axis_interpolation(e, xi)
        s = self.fe.s_nodes[e] + xi * np.diff(self.fe.s_nodes)[e]
        R = self.frame[:3, :3]
        area = np.array([sec.area for sec in self.sections])[e]
        rot = np.array([[sec.Ip, sec.Iy, sec.Iz] for sec in self.sections])[e]  # ρ·[Ip, Iy, Iz] per length
        inertia = np.einsum("ab,kb,cb->kac", R, self.rho * rot * wl[:, None], R)
        return MassPoints(
            position=self.frame[:3, 3] + s[:, None] * R[:, 0],
            mass=self.rho * area * wl,
            inertia=inertia,
            phi_d=Nd @ phi,
            phi_r=Nr @ phi,
        )

    @cached_property
    def mass_points(self) -> MassPoints:  # type: ignore[override]
        """Gauss points of every element (n_gauss each): exact for the cubic shape functions' products."""
        return self._gauss_points(self.modal_matrix)

    def nodal_mass_points(self) -> MassPoints:
        """The same quadrature with the nodal shape functions as phi (N = ndof)."""
        return self._gauss_points(np.eye(self.fe.ndof))


# ------------------------------------------------------------------------------------------- articulated


class ArticulatedObject(ModalBody):
    """Two rigid parts joined by an elastic joint: ``ArticulatedObject(part1, part2, joint_pose, stiffness,
    damping=None, planar=False)``.

    Frame p is fixed to part 1; each part's ``.pose`` places it in p. ``q_e`` is the small displacement of part 2
    relative to part 1 at the joint, in joint axes: ``[d; δθ]`` (N = 6), planar ``[dx, dy, dθ]`` (N = 3).
    A material point u of part 2 moves by ``Φ_d(u) = [R_j, −(u − o_j)^ R_j]`` and turns by ``Φ_r = [0, R_j]``
    (planar: columns x, y, θz); part 1 does not move (Φ = 0). ``stiffness``, ``damping`` (N, N) in joint axes.
    """

    def __init__(
        self,
        part1: RigidObject,
        part2: RigidObject,
        joint_pose: npt.ArrayLike,
        stiffness: npt.ArrayLike,
        damping: npt.ArrayLike | None = None,
        planar: bool = False,
    ) -> None:
        for name, part in (("part1", part1), ("part2", part2)):
            if not isinstance(part, RigidObject):
                raise ModelError(f"{name} must be a RigidObject, got {type(part).__name__}")
        self.parts = (part1, part2)
        self.joint_pose = _pose("joint_pose", joint_pose)
        self.planar = bool(planar)
        if self.planar and not (
            np.allclose(self.joint_pose[:3, 2], [0, 0, 1], atol=1e-12) and abs(self.joint_pose[2, 3]) < 1e-12
        ):
            raise ModelError(f"planar articulated object: joint_pose must keep z (in the x-y plane): {joint_pose!r}")
        n = 3 if self.planar else 6
        self.stiffness = _matrix("stiffness", stiffness, n)
        self.damping = np.zeros((n, n)) if damping is None else _matrix("damping", damping, n)

    def _joint_modes(self, u: np.ndarray) -> np.ndarray:
        """[Φ_d; Φ_r] (6, N) of a material point ``u`` (3,) of part 2 (p)."""
        Rj, oj = self.joint_pose[:3, :3], self.joint_pose[:3, 3]
        phi = np.zeros((6, 6))
        phi[:3, :3] = Rj
        phi[:3, 3:] = -skew(u - oj) @ Rj
        phi[3:, 3:] = Rj
        return phi[:, list(PLANAR_AXES)] if self.planar else phi

    @cached_property
    def mass_points(self) -> MassPoints:  # type: ignore[override]
        pts = [p.mass_points for p in self.parts]
        u2 = pts[1].position[0]
        phi2 = self._joint_modes(u2)
        n = phi2.shape[1]
        return MassPoints(
            position=np.vstack([p.position for p in pts]),
            mass=np.concatenate([p.mass for p in pts]),
            inertia=np.vstack([p.inertia for p in pts]),
            phi_d=np.stack([np.zeros((3, n)), phi2[:3]]),
            phi_r=np.stack([np.zeros((3, n)), phi2[3:]]),
        )

    def _in_part(self, index: int, x: np.ndarray, tol: float) -> bool:
        part = self.parts[index]
        own = part.pose[:3, :3].T @ (x - part.pose[:3, 3])
        return part.contains(own, tol)

    def contains(self, point: npt.ArrayLike, tol: float = 1e-9) -> bool:
        """Whether ``point`` (3,) of p lies on either part."""
        x = _vector("point", point, 3)
        return self._in_part(0, x, tol) or self._in_part(1, x, tol)

    def modes_at(self, point: npt.ArrayLike, part: int | None = None) -> np.ndarray:
        """Φ(i) (6, N) at ``point`` (3,) of p; ``part`` (1 or 2) says which part when the point is on both."""
        x = _vector("point", point, 3)
        if part is None:
            inside = [self._in_part(i, x, 1e-9) for i in (0, 1)]
            if all(inside):
                raise ModelError(
                    f"point {x.tolist()} lies on both parts (at the joint): pass part=1 or part=2 to say which"
                )
            if not any(inside):
                raise ModelError(f"point {x.tolist()} is outside the articulated object (on neither part)")
            part = 1 if inside[0] else 2
        if part not in (1, 2):
            raise ModelError(f"part must be 1 or 2, got {part!r}")
        if not self._in_part(part - 1, x, 1e-9):
            raise ModelError(f"point {x.tolist()} is outside part {part}")
        n = self.n_modes
        return np.zeros((6, n)) if part == 1 else self._joint_modes(x)
