"""Time integration of the direct model (eq. (24)) with ``scipy.integrate.solve_ivp``.

The integrated state is the object's — its pose, twist, elastic coordinates and their rates; the arms follow by
closing the loops at every evaluation (:meth:`CooperativeSystem.state_from_object`), so the closure residual stays
at the inverse-kinematics tolerance for the whole run (projection, not stabilisation). Each evaluation closes the
loops and builds eq. (24) in one pass (``CooperativeSystem._closed_equation``), with the inverse kinematics seeded
by the last closed state advanced by its joint velocities (``q + q̇ Δt``: one or two Newton steps). Pose
coordinates: planar ``(x, y, θ)``; spatial position plus a unit quaternion ``(x, y, z, w)`` renormalised at every
read.

Stiff objects (beams with kHz modes) are integrated with Radau, given the Jacobian of :func:`_jacobian`: kinematic
identities, central differences of the direct model (the loops closed, the torque law and eq. (24)) with increments
well above the inverse-kinematics rounding — the integrator's own finite differences, at ~1e-8 increments, would
resolve that rounding and stall the Newton iterations — and the exact rows of the work and dissipation integrals.
"""

from __future__ import annotations

import csv
import sys
from collections.abc import Callable
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import scipy.integrate
from scipy.spatial.transform import Rotation

from coopdyn import coupling
from coopdyn.errors import CoopdynError, SimulationError
from coopdyn.system import CooperativeSystem, State

TorqueFunction = Callable[[float, State], np.ndarray]

#: Fastest elastic mode (rad/s) above which "auto" integrates with Radau instead of DOP853: past it, the explicit
#: method's stability limit (step ≈ 3.3 / ω_max) costs more right-hand sides than Radau's Newton iterations.
STIFF_OMEGA = 2.0e4
#: Condition number of an arm's grasp Jacobian L_iᵀ J_i at which a run stops (approaching a singularity).
MAX_CONDITION = 1.0e6
#: Largest move of a joint (rad or m) from its predicted position q + q̇ Δt to the closed one: a larger move means the
#: inverse kinematics converged to another branch of the closed chain (an elbow flipped), and the run stops.
MAX_JOINT_JUMP = 0.5


@dataclass(frozen=True)
class Trajectory:
    """A simulated run sampled every ``dt``; T samples. Arrays are indexed by sample first.

    Attributes:
        t: (T,) time (s). pose: (T, 4, 4) world pose of p. twist, dtwist: (T, dim) object twist and acceleration.
        qe, dqe, ddqe: (T, N) elastic coordinates, rates and accelerations. q, dq, ddq: (T, nq) all arms' joints.
        tau: (T, a) actuated torques. wrenches: (T, c) grasp wrenches of all arms, concatenated in arm order
        (world axes, eq. (13)). closure: (T,) closure residual. energy: (T,) total mechanical energy (J).
        power: (T,) power of the actuated torques τ · q̇_a (W). work: (T,) ∫ τ · q̇_a dt (J) and dissipated: (T,)
        ∫ q̇_eᵀ D_ee q̇_e dt (J), integrated with the motion, so that ``energy − energy[0] == work − dissipated`` up
        to the integrator's tolerance (the energy balance).
        method: the integrator used. nfev, njev, nlu: its work — right-hand sides, Jacobians and LU factorisations
        (``solve_ivp``'s counts; the output samples are not included).
    """

    t: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    dtwist: np.ndarray
    qe: np.ndarray
    dqe: np.ndarray
    ddqe: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    wrenches: np.ndarray
    closure: np.ndarray
    energy: np.ndarray
    power: np.ndarray
    work: np.ndarray
    dissipated: np.ndarray
    method: str = ""
    nfev: int = 0
    njev: int = 0
    nlu: int = 0

    def columns(self) -> dict[str, np.ndarray]:
        """Flat named columns (T,) for tables: pose as position and rotation vector, then every array."""
        table = {"t": self.t}
        rotation = Rotation.from_matrix(self.pose[:, :3, :3]).as_rotvec()
        for k, axis in enumerate("xyz"):
            table[f"p_{axis}"] = self.pose[:, k, 3]
        for k, axis in enumerate("xyz"):
            table[f"rot_{axis}"] = rotation[:, k]
        for name in ("twist", "dtwist", "qe", "dqe", "ddqe", "q", "dq", "ddq", "tau", "wrenches"):
            values = getattr(self, name)
            for k in range(values.shape[1]):
                table[f"{name}_{k}"] = values[:, k]
        for name in ("closure", "energy", "power", "work", "dissipated"):
            table[name] = getattr(self, name)
        return table

    def to_csv(self, path: str | Path) -> Path:
        """Write :meth:`columns` as CSV (header row, one row per sample)."""
        path = Path(path)
        table = self.columns()
        with path.open("w", newline="") as handle:
            writer = csv.writer(handle)
            writer.writerow(table)
            writer.writerows(np.column_stack(list(table.values())).tolist())
        return path

    def to_npz(self, path: str | Path) -> Path:
        """Write every array to a compressed ``.npz``."""
        path = Path(path)
        np.savez_compressed(path, **{f.name: np.asarray(getattr(self, f.name)) for f in fields(self)})
        return path


class _ObjectCoordinates:
    """Maps between the ODE vector ``y = [pose coordinates, twist, q_e, q̇_e, work, dissipated]`` and states."""

    def __init__(self, system: CooperativeSystem) -> None:
        self.system = system
        self.planar = system.motion == "planar"
        self.n_pose = 3 if self.planar else 7
        self.dim, self.n_modes = system.dim, system.n_modes
        self.q_guess: np.ndarray | None = None
        # The last closed state (time, q, dq) predicts the next IK seed, q + q̇ Δt (revolute/prismatic joints only),
        # so that inverse kinematics converges in one or two Newton steps; and the last (y, state, equation) serves
        # the stiff Jacobian, which the integrators ask for at the point whose right-hand side they just evaluated.
        self._last: tuple[float, np.ndarray, np.ndarray] | None = None
        self._last_equation: tuple[np.ndarray, State, coupling.SystemEquation] | None = None
        #: closure residual (m, rad) the last :meth:`closed` reached.
        self.closure = 0.0

    def pack(self, state: State) -> np.ndarray:
        pose = state.pose
        if self.planar:
            coordinates = np.array([pose[0, 3], pose[1, 3], np.arctan2(pose[1, 0], pose[0, 0])])
        else:
            coordinates = np.concatenate((pose[:3, 3], Rotation.from_matrix(pose[:3, :3]).as_quat()))
        return np.concatenate((coordinates, state.twist, state.qe, state.dqe, [0.0, 0.0]))

    def split(self, y: np.ndarray):
        n, d, m = self.n_pose, self.dim, self.n_modes
        return y[:n], y[n : n + d], y[n + d : n + d + m], y[n + d + m : n + d + 2 * m]

    def pose(self, coordinates: np.ndarray) -> np.ndarray:
        pose = np.eye(4)
        if self.planar:
            c, s = np.cos(coordinates[2]), np.sin(coordinates[2])
            pose[:2, :2] = [[c, -s], [s, c]]
            pose[:2, 3] = coordinates[:2]
        else:
            pose[:3, :3] = Rotation.from_quat(coordinates[3:] / np.linalg.norm(coordinates[3:])).as_matrix()
            pose[:3, 3] = coordinates[:3]
        return pose

    def closed(self, t: float, y: np.ndarray) -> tuple[State, coupling.SystemEquation]:
        """The closed state at ``y`` (time ``t``) and eq. (24) there, in one pass (the right-hand side's work)."""
        if not np.isfinite(y).all():
            raise SimulationError(f"the run diverged at t = {t:.6g} s (non-finite state)")
        coordinates, twist, qe, dqe = self.split(y)
        if self._last is None:
            seed = self.q_guess
        else:
            t_last, q_last, dq_last = self._last
            seed = q_last + dq_last * (t - t_last)
        state, equation, self.closure = self.system._closed_equation(
            self.pose(coordinates), twist.copy(), qe.copy(), dqe.copy(), seed
        )
        self._check_branch(t, seed, state.q)
        self._last = (t, state.q, state.dq)
        self._last_equation = (y.copy(), state, equation)
        return state, equation

    def _check_branch(self, t: float, seed: np.ndarray, q: np.ndarray) -> None:
        """:class:`SimulationError` when a joint moved more than ``MAX_JOINT_JUMP`` from its prediction ``seed``."""
        jump = np.abs(q - seed)
        if jump.max() <= MAX_JOINT_JUMP:
            return
        worst = int(np.argmax(jump))
        for arm, sl in zip(self.system.arms, self.system._joint_slices, strict=True):
            if sl.start <= worst < sl.stop:
                raise SimulationError(
                    f"the run stopped at t = {t:.6g} s: the inverse kinematics of arm {arm.name!r} moved joint "
                    f"{arm.joint_names[worst - sl.start]!r} by {jump[worst]:.3g} from its prediction (limit "
                    f"{MAX_JOINT_JUMP:g}): it jumped to another branch of the closed chain"
                )

    def closed_at(self, t: float, y: np.ndarray) -> tuple[State, coupling.SystemEquation]:
        """:meth:`closed`, reusing the last right-hand side's pass when it was at this ``y``."""
        if self._last_equation is not None and np.array_equal(self._last_equation[0], y):
            return self._last_equation[1], self._last_equation[2]
        return self.closed(t, y)

    def pose_rate(self, coordinates: np.ndarray, twist: np.ndarray) -> np.ndarray:
        if self.planar:
            return twist.copy()
        x, y, z, w = coordinates[3:] / np.linalg.norm(coordinates[3:])
        wx, wy, wz = twist[3:]
        # q̇ = ½ [ω; 0] ⊗ q for a world-axes angular velocity, scalar-last quaternions.
        quaternion_rate = 0.5 * np.array(
            [
                wx * w + wy * z - wz * y,
                -wx * z + wy * w + wz * x,
                wx * y - wy * x + wz * w,
                -wx * x - wy * y - wz * z,
            ]
        )
        return np.concatenate((twist[:3], quaternion_rate))


def simulate(
    system: CooperativeSystem,
    state: State,
    tau_fn: TorqueFunction,
    t_final: float,
    dt: float,
    method: str = "auto",
    rtol: float = 1e-9,
    atol: float = 1e-11,
    progress: bool | None = None,
    max_condition: float = MAX_CONDITION,
) -> Trajectory:
    """Integrate the direct model from ``state`` for ``t_final`` seconds, sampled every ``dt``.

    Args:
        system: the cooperative system.
        state: initial closed state (e.g. :meth:`CooperativeSystem.initial_state`).
        tau_fn: ``tau_fn(t, state) -> (a,)`` actuated torques, a function of its arguments only: the integrator
            calls it at trial points and rejected steps, and differences it for its Jacobian, so a law that updates
            internal state on each call (an integral term accumulated per call) would be corrupted.
        t_final: duration (s).
        dt: output step (s).
        method: ``"auto"`` (DOP853, or Radau when the fastest elastic mode exceeds ``STIFF_OMEGA``), or any
            ``solve_ivp`` method name.
        rtol: relative tolerance of the integrator.
        atol: absolute tolerance on positions (velocity tolerances are scaled by each mode's ω; the object's twist
            gets atol itself, per second, and its error control sets the steps of a moving flexible object). The
            defaults are tight: for the paper's flexible case moved by a torque step they resolve the vibration it
            rings with far below a nanometre, with ~50 000 right-hand sides per simulated second; rtol 1e-4,
            atol 1e-6 keep the beam within 0.1 µm of that with ~300 (benchmarks/README.md).
        progress: show a tqdm bar (default: only when stderr is a terminal).
        max_condition: stop with :class:`SimulationError` as soon as an arm's grasp Jacobian ``L_iᵀ J_i`` is this
            ill-conditioned (approaching a singularity), instead of creeping into it in ever smaller steps.
    Raises:
        SimulationError: the run diverged, approached a singular or unreachable configuration, its inverse
            kinematics jumped to another branch of the closed chain, or torques were not finite (the message gives the
            time and the cause).
    """
    if not (np.isfinite(t_final) and np.isfinite(dt) and t_final > 0 and 0 < dt <= t_final):
        raise SimulationError(f"need 0 < dt <= t_final, finite; got t_final={t_final!r}, dt={dt!r}")
    coordinates = _ObjectCoordinates(system)
    coordinates.q_guess = state.q
    omega_max = 2 * np.pi * float(np.max(system.object.frequencies_hz, initial=0.0))
    if method == "auto":
        method = "Radau" if omega_max > STIFF_OMEGA else "DOP853"
    y0 = coordinates.pack(state)
    times = np.linspace(0.0, t_final, round(t_final / dt) + 1)
    bar = _progress_bar(t_final, progress)

    def torques(t: float, current: State) -> np.ndarray:
        tau = np.asarray(tau_fn(t, current), dtype=float)
        if tau.shape != (system.n_actuated,) or not np.all(np.isfinite(tau)):
            raise SimulationError(
                f"tau_fn returned {tau!r} at t = {t:.6g} s; expected {system.n_actuated} finite torques"
            )
        return tau

    def accelerations(t: float, y: np.ndarray) -> tuple[State, np.ndarray, np.ndarray]:
        """The closed state at ``y``, the torques there and ``ν̇ = [V̇_p; q̈_e]`` (the direct model)."""
        try:
            current, equation = coordinates.closed(t, y)
            _check_conditioning(system, equation, t, max_condition)
            tau = torques(t, current)
            dnu = coupling.solve_direct(equation, tau)
        except SimulationError:
            raise
        except CoopdynError as error:
            raise SimulationError(f"the run stopped at t = {t:.6g} s: {error}") from error
        if not np.all(np.isfinite(dnu)):
            raise SimulationError(f"the run diverged at t = {t:.6g} s (non-finite accelerations)")
        return current, tau, dnu

    def rhs(t: float, y: np.ndarray) -> np.ndarray:
        current, tau, dnu = accelerations(t, y)
        if bar is not None:
            bar.update(max(0.0, t - bar.n))
        pose_coordinates, twist, _, dqe = coordinates.split(y)
        power = tau @ current.dq[system.actuated_dofs]
        dissipation = dqe @ system.object.damping @ dqe
        return np.concatenate(
            (
                coordinates.pose_rate(pose_coordinates, twist),
                dnu[: system.dim],
                dqe,
                dnu[system.dim :],
                [power, dissipation],
            )
        )

    options = {}
    if method in ("Radau", "BDF", "LSODA"):
        options["jac"] = lambda t, y: _jacobian(system, coordinates, accelerations, t, y)
    tolerance = np.full(y0.shape, atol)
    if system.n_modes:
        # q̇_e ≈ ω q_e: scale the velocity tolerances so that every mode is resolved to the same relative accuracy.
        omegas = 2 * np.pi * np.asarray(system.object.frequencies_hz)
        dqe_slice = slice(y0.size - 2 - system.n_modes, y0.size - 2)
        tolerance[dqe_slice] = atol * np.maximum(omegas, 1.0)
    try:
        result = scipy.integrate.solve_ivp(
            rhs, (0.0, t_final), y0, method=method, t_eval=times, rtol=rtol, atol=tolerance, **options
        )
    finally:
        if bar is not None:
            bar.close()
    if not result.success:
        raise SimulationError(f"the integrator ({method}) failed at t = {result.t[-1]:.6g} s: {result.message}")
    counts = {"nfev": result.nfev, "njev": result.njev, "nlu": result.nlu}
    return _sample(system, coordinates, result.t, result.y.T, torques, method, counts)


def _check_conditioning(system: CooperativeSystem, equation: coupling.SystemEquation, t: float, limit: float) -> None:
    """Stop the run when an arm's grasp Jacobian is more ill-conditioned than ``limit``: the Frobenius bound
    ``κ₂ <= ‖J_Li‖_F ‖J_Li⁻¹‖_F`` from the equation's inverse, and the exact κ₂ (SVD) only when the bound fails."""
    for arm, sl in zip(system.arms, system._joint_slices, strict=True):
        jacobian, inverse = equation.grasp_jacobian[sl, sl], equation.grasp_jacobian_inverse[sl, sl]
        if np.vdot(jacobian, jacobian) * np.vdot(inverse, inverse) <= limit * limit:
            continue
        condition = np.linalg.cond(jacobian)
        if not condition <= limit:
            raise SimulationError(
                f"the run stopped at t = {t:.6g} s: arm {arm.name!r} approaches a singular configuration "
                f"(condition number of its grasp Jacobian {condition:.3g} > {limit:g})"
            )


def _sample(system, coordinates, times, ys, torques, method: str, counts: dict[str, int]) -> Trajectory:
    rows = []
    coordinates._last = None  # the samples start again from t = 0: seed from the initial state, then predict
    for t, y in zip(times, ys, strict=True):
        state, equation = coordinates.closed(t, y)  # one pass, as the right-hand side
        solution = system._direct_solution(equation, torques(t, state))
        power = solution.tau @ state.dq[system.actuated_dofs]
        # the closure residual is the inverse kinematics' last error, and the object's inertia is the equation's
        rows.append((state, solution, coordinates.closure, system._energy(state, equation.object_mass)["total"], power))
    states = [row[0] for row in rows]
    solutions = [row[1] for row in rows]

    def stack(values, width):
        return np.array(values, dtype=float).reshape(len(times), width)

    return Trajectory(
        t=np.asarray(times),
        pose=np.array([s.pose for s in states]),
        twist=stack([s.twist for s in states], system.dim),
        dtwist=stack([s.dtwist for s in solutions], system.dim),
        qe=stack([s.qe for s in states], system.n_modes),
        dqe=stack([s.dqe for s in states], system.n_modes),
        ddqe=stack([s.ddqe for s in solutions], system.n_modes),
        q=stack([s.q for s in states], system.nq),
        dq=stack([s.dq for s in states], system.nq),
        ddq=stack([s.ddq for s in solutions], system.nq),
        tau=stack([s.tau for s in solutions], system.n_actuated),
        wrenches=np.array([np.concatenate(s.wrenches) for s in solutions]),
        closure=np.array([row[2] for row in rows]),
        energy=np.array([row[3] for row in rows]),
        power=np.array([row[4] for row in rows]),
        work=ys[:, -2].copy(),
        dissipated=ys[:, -1].copy(),
        method=method,
        **counts,
    )


#: Relative increment of the finite differences of the accelerations in :func:`_jacobian` (absolute below 1):
#: far above the inverse kinematics' rounding (~1e-13), far below the motion.
JACOBIAN_INCREMENT = 1e-6
#: The same in the velocity columns (V_p, q̇_e): at a given configuration the model is quadratic in the velocities,
#: so central differences are exact but for the torque law's curvature, and the larger increment divides the
#: accelerations' rounding (~4e-9 for the paper's beam, cond(M) ~1.5e9) by 100: columns to ~1e-4, not ~1e-2.
VELOCITY_INCREMENT = 1e-4


def _jacobian(
    system: CooperativeSystem,
    coordinates: _ObjectCoordinates,
    accelerations: Callable[[float, np.ndarray], tuple[State, np.ndarray, np.ndarray]],
    t: float,
    y: np.ndarray,
) -> np.ndarray:
    """∂ẏ/∂y at ``y`` for the Newton iterations of the implicit integrators.

    Rows, for ``y = [pose coordinates, V_p, q_e, q̇_e, work, dissipated]``:

    * pose and q_e: the kinematic identities (planar ``(ẋ, ẏ, θ̇) = V_p``; spatial ``ṗ = v``, the quaternion rows
      left out);
    * V̇_p, q̈_e: central differences of the direct model (``accelerations``: closing the loops, the torque law and
      eq. (24)) in every coordinate but the two integrals, with increments ``JACOBIAN_INCREMENT · max(1, |y_j|)``
      (``VELOCITY_INCREMENT`` in the velocity columns).
      They hold the elastic forces through the inertia and, unlike that stiff part alone, the dependence on the
      pose and on a torque law that feeds back the state: for the PD-tracked lift of the paper's flexible case
      (benchmarks/run.py, rtol 1e-6) Radau then needs 5 Jacobians and 1144 right-hand sides instead of 119 and
      2496, at 2 (dim + N) model evaluations per Jacobian;
    * work, dissipated: ``∂(τ·q̇_a)/∂ν = W_s τ`` (τ·q̇_a = (W_s τ)·ν at a given configuration) and
      ``∂(q̇_eᵀ D q̇_e)/∂q̇_e = 2 D q̇_e``. Without these two rows the Newton increments of the work lag one
      iteration behind the velocities' while its tolerance is as tight as theirs (atol, in J, for |W_s τ| of tens
      of N): once the steps exceed a few ms, Radau reads the lag as divergence — Newton failures, halved steps and
      new Jacobians (about 80 failures in 48 steps for the paper's flexible case held still for 1 s at the default
      tolerances, 3 in 6 with them).
    """
    n_pose, dim, n_modes = coordinates.n_pose, system.dim, system.n_modes
    size = y.size  # the last two (work, dissipated) do not feed back: zero columns
    jacobian = np.zeros((size, size))
    twist_rows = slice(n_pose, n_pose + dim)
    qe_rows = slice(n_pose + dim, n_pose + dim + n_modes)
    dqe_rows = slice(n_pose + dim + n_modes, n_pose + dim + 2 * n_modes)
    if coordinates.planar:
        jacobian[:n_pose, twist_rows] = np.eye(dim)
    else:
        jacobian[:3, n_pose : n_pose + 3] = np.eye(3)
    jacobian[qe_rows, dqe_rows] = np.eye(n_modes)
    _, tau, _ = accelerations(t, y)
    equation = coordinates.closed_at(t, y)[1]  # the pass accelerations just made
    velocities = np.r_[twist_rows, dqe_rows]
    jacobian[size - 2, velocities] = equation.Ws @ tau
    jacobian[size - 1, dqe_rows] = 2.0 * system.object.damping @ y[dqe_rows]
    relative = np.full(size - 2, JACOBIAN_INCREMENT)
    relative[velocities] = VELOCITY_INCREMENT
    for j in range(size - 2):
        increment = relative[j] * max(1.0, abs(y[j]))
        plus, minus = y.copy(), y.copy()
        plus[j] += increment
        minus[j] -= increment
        jacobian[velocities, j] = (accelerations(t, plus)[2] - accelerations(t, minus)[2]) / (2.0 * increment)
    coordinates.closed(t, y)  # leave the loops closed at y: the next right-hand side is seeded from here
    return jacobian


def _progress_bar(t_final: float, progress: bool | None):
    if progress is None:
        progress = sys.stderr.isatty()
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(
        total=t_final,
        unit="s",
        desc="simulating",
        leave=False,
        delay=1.0,
        bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s",
    )
