"""coopdyn benchmarks (issue 7): per-call cost against the Pinocchio floor, against Pinocchio's constraintDynamics,
and simulation against the numerical closed-chain counterpart (and Exudyn, when installed).

Run from the repository root::

    .venv/bin/python benchmarks/run.py                 # everything (the counterpart takes minutes)
    .venv/bin/python benchmarks/run.py --only per-call constraint
    .venv/bin/python benchmarks/run.py --sim-time 0.2  # a shorter simulated run

Every figure is the best of ``--repeat`` repeats (µs per call, or s of wall time for simulations); the output is
markdown. See benchmarks/README.md for what is measured and why.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import os
import platform
import subprocess
import sys
import time
import timeit
from pathlib import Path

# Small matrices: one BLAS thread (threads only add synchronisation cost, and make timings noisy).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np
import pinocchio as pin
import scipy.integrate
import scipy.interpolate

ROOT = Path(__file__).resolve().parent.parent
sys.path.append(str(ROOT))  # after PYTHONPATH, so that another checkout of coopdyn can be timed

import coopdyn  # noqa: E402
from coopdyn import control, validation  # noqa: E402
from coopdyn.config import load  # noqa: E402
from coopdyn.robots import robot_urdf  # noqa: E402

CASES = ROOT / "models" / "cases"
PER_CALL_CASES = ("rigid", "flexible", "articulated", "spatial_ur5_beam")
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def best_time(fn, repeat: int, min_time: float = 0.05) -> float:
    """Best per-call wall time (s) of ``fn()`` over ``repeat`` repeats of at least ``min_time`` seconds each."""
    number = 1
    while True:
        elapsed = timeit.timeit(fn, number=number)
        if elapsed >= min_time / 4:
            break
        number *= 4
    number = max(1, int(number * min_time / max(elapsed, 1e-9)))
    return min(timeit.repeat(fn, number=number, repeat=repeat)) / number


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


# ------------------------------------------------------------------------------------------------ per call


def moving_state(system: coopdyn.CooperativeSystem) -> coopdyn.State:
    """A closed, moving state near the initial pose (twist and small elastic motion), for timing."""
    rng = np.random.default_rng(0)
    initial = system.initial_state()
    modal = 1.0 / np.maximum(2 * np.pi * np.asarray(system.object.frequencies_hz), 1.0)
    qe = 1e-4 * rng.standard_normal(system.n_modes) * modal / modal.max(initial=1.0)
    dqe = 1e-3 * rng.standard_normal(system.n_modes)
    return system.state_from_object(initial.pose, 0.1 * rng.standard_normal(system.dim), qe, dqe, initial.q)


def pinocchio_floor(system: coopdyn.CooperativeSystem, state: coopdyn.State):
    """The Pinocchio calls the model needs, per arm, and nothing else: crba, nonLinearEffects, the grasp frame's
    Jacobian and its classical acceleration at q̈ = 0."""
    calls = []
    for arm, q, dq in zip(system.arms, system.split_joints(state.q), system.split_joints(state.dq), strict=True):
        calls.append((arm.model, arm.data, arm.ee_frame_id, q.copy(), dq.copy(), np.zeros(arm.nv)))

    def floor():
        for model, data, frame, q, dq, zero in calls:
            pin.crba(model, data, q)
            pin.nonLinearEffects(model, data, q, dq)
            pin.computeFrameJacobian(model, data, q, frame, _LWA)
            pin.forwardKinematics(model, data, q, dq, zero)
            pin.getFrameClassicalAcceleration(model, data, frame, _LWA)

    return floor


def per_call(repeat: int) -> str:
    rows = []
    for case in PER_CALL_CASES:
        system = load(CASES / f"{case}.toml")
        state = moving_state(system)
        dtwist = np.zeros(system.dim)
        tau = system.inverse_dynamics(state, dtwist)
        floor = best_time(pinocchio_floor(system, state), repeat)
        direct = best_time(lambda s=system, x=state, t=tau: s.direct_dynamics(x, t), repeat)
        inverse = best_time(lambda s=system, x=state, d=dtwist: s.inverse_dynamics(x, d), repeat)
        equation = best_time(lambda s=system, x=state: s.equation(x, check=False), repeat)
        close = best_time(
            lambda s=system, x=state: s.state_from_object(x.pose, x.twist, x.qe, x.dqe, q_guess=x.q), repeat
        )
        rows.append(
            [
                case,
                f"{system.n_modes}",
                f"{direct * 1e6:.0f}",
                f"{inverse * 1e6:.0f}",
                f"{equation * 1e6:.0f}",
                f"{close * 1e6:.0f}",
                f"{floor * 1e6:.1f}",
                f"{100 * floor / direct:.1f} %",
                f"{direct / floor:.0f}×",
                f"{inverse / floor:.0f}×",
            ]
        )
    header = [
        "case",
        "N",
        "direct (µs)",
        "inverse (µs)",
        "equation, unchecked (µs)",
        "state_from_object (µs)",
        "Pinocchio floor (µs)",
        "Pinocchio share of direct",
        "direct / floor",
        "inverse / floor",
    ]
    return "## Per call\n\n" + table(header, rows)


def breakdown(repeat: int, case: str = "flexible") -> str:
    """Where one direct-model call goes, stage by stage (the hot path's own functions, timed alone)."""
    from coopdyn import coupling
    from coopdyn.objects import floating_frame_dynamics

    system = load(CASES / f"{case}.toml")
    state = moving_state(system)
    tau = system.inverse_dynamics(state, np.zeros(system.dim))
    rotation, omega = state.pose[:3, :3], (system.basis @ state.twist)[3:]
    obj = system.object
    splits = list(zip(system.arms, system.split_joints(state.q), system.split_joints(state.dq), strict=True))
    arguments = system._compiled_arguments(state, check=False)
    checked = system._compiled_arguments(state, check=True)
    stages = [
        ("Pinocchio floor (the calls alone)", pinocchio_floor(system, state)),
        ("arms: Pinocchio calls + arrays (A, c, J, J̇q̇, pose)", lambda: [a._joint_space(q, v) for a, q, v in splits]),
        ("arms + the compiled pass's arguments", lambda: system._compiled_arguments(state, check=False)),
        (
            "  in it: eq. (8) (floating frame, invariants), alone",
            lambda: floating_frame_dynamics(
                obj.invariants, rotation, omega, state.qe, state.dqe, system.gravity, obj.stiffness, obj.damping
            ),
        ),
        (
            "  in it: grasp kinematics G_i, h_i (eqs. (14)–(15)), alone",
            lambda: system._grasp_kinematics(rotation, omega, state.qe, state.dqe),
        ),
        (
            "compiled pass: eqs. (8), (14)–(15), J_L⁻¹, (24), 14 arrays out",
            lambda: coupling.equation_arrays(*arguments),
        ),
        ("compiled direct pass: + checks, Cholesky, ν̇ out", lambda: coupling.direct_arrays(tau, 1e-6, *checked)),
        ("eq. (24), unchecked (arms + compiled pass + glue)", lambda: system.equation(state, check=False)),
        ("state checks (shapes, finiteness, pose, closure, eq. (14))", None),
        ("direct_dynamics (checked, public API)", lambda: system.direct_dynamics(state, tau)),
    ]
    times = {name: best_time(fn, repeat) for name, fn in stages if fn is not None}
    checks, unchecked = stages[8][0], stages[7][0]
    times[checks] = best_time(lambda: system.equation(state), repeat) - times[unchecked]
    floor = times[stages[0][0]]
    rows = [[name, f"{times[name] * 1e6:.1f}", f"{times[name] / floor:.1f}×"] for name, _ in stages]
    return (
        f"## Where a direct-model call goes ({case} case, N = {system.n_modes})\n\n"
        "Each stage of `direct_dynamics` timed alone in this run (the glue between stages is the difference).\n\n"
        + table(["stage", "µs", "÷ Pinocchio floor"], rows)
    )


# ------------------------------------------------------------------------------------ constraintDynamics


def _rotation(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return pin.exp3(angle * axis / np.linalg.norm(axis))


def _pose(R=None, t=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def ur5_pair_scene():
    """Two UR5 welded to a free box (the scene of tests/test_reference.py): coopdyn system, state and torques, and
    the same closed chain as a Pinocchio model with two CONTACT_6D constraints."""
    rng = np.random.default_rng(0)
    urdf = robot_urdf("ur5")
    gravity = np.array([0.0, 0.0, -9.81])
    q1 = np.array([0.3, -1.1, 1.4, -0.9, -1.4, 0.4]) + 0.2 * rng.standard_normal(6)
    q2 = np.array([-0.5, -1.7, 1.9, -1.5, 1.2, -0.3]) + 0.2 * rng.standard_normal(6)
    base1 = _pose(_rotation([0.2, 0.1, 1.0], 0.7), [0.1, -0.6, 0.2])
    grasps = [
        _pose(_rotation([0, 1, 0], np.pi / 2), [-0.15, 0.0, 0.02]),
        _pose(_rotation([1, 0, 0], np.pi) @ _rotation([0, 1, 0], np.pi / 2), [0.15, 0.01, -0.02]),
    ]
    mass, com = 3.0, np.array([0.02, -0.01, 0.03])
    inertia = _rotation([1, 2, 3], 0.4) @ np.diag([0.05, 0.08, 0.1]) @ _rotation([1, 2, 3], 0.4).T
    arm1 = coopdyn.Arm(urdf, "tool0", base=base1, gravity=gravity, name="ur5_1")
    pose = arm1.forward_kinematics(q1) @ np.linalg.inv(grasps[0])
    probe = coopdyn.Arm(urdf, "tool0", gravity=gravity)
    base2 = pose @ grasps[1] @ np.linalg.inv(probe.forward_kinematics(q2))
    arm2 = coopdyn.Arm(urdf, "tool0", base=base2, gravity=gravity, name="ur5_2")
    box = coopdyn.RigidObject(mass, com=com, inertia=inertia)
    system = coopdyn.CooperativeSystem(
        [arm1, arm2], box, grasps, ["weld", "weld"], gravity=gravity, motion="spatial", name="two UR5 + box"
    )
    twist = 0.5 * rng.standard_normal(6)
    state = system.state_from_object(pose, twist, q_guess=[q1, q2])
    tau = 20.0 * rng.standard_normal(12)

    # Pinocchio: the box on a free flyer, both arms appended at their bases, welded to it by CONTACT_6D.
    model, _, slices, cmodels = validation.pinocchio_closed_loop_model(
        pin.JointModelFreeFlyer(), pin.Inertia(mass, com, inertia), [arm1, arm2], grasps, gravity
    )
    R = state.pose[:3, :3]
    v_local, w_local = R.T @ state.twist[:3], R.T @ state.twist[3:]
    q = np.concatenate([pin.SE3ToXYZQUAT(pin.SE3(state.pose)), *system.split_joints(state.q)])
    v = np.concatenate([v_local, w_local, *system.split_joints(state.dq)])
    full_tau = np.concatenate([np.zeros(6), tau])
    return system, state, tau, model, cmodels, slices, q, v, full_tau


def constraint_dynamics(repeat: int) -> str:
    system, state, tau, model, cmodels, slices, q, v, full_tau = ur5_pair_scene()
    data = model.createData()
    cdatas = [cm.createData() for cm in cmodels]
    pin.initConstraintDynamics(model, data, cmodels, cdatas)
    settings = pin.ProximalSettings(1e-14, 0.0, 200)

    def pinocchio_call():
        return pin.constraintDynamics(model, data, q, v, full_tau, cmodels, cdatas, settings)

    ddq = pinocchio_call().copy()
    R = state.pose[:3, :3]
    v_local, w_local = v[:3], v[3:6]
    # free-flyer ddq: derivative of the body-frame velocity; classical world acceleration of the box origin:
    dtwist_pin = np.concatenate([R @ (ddq[:3] + np.cross(w_local, v_local)), R @ ddq[3:6]])
    solution = system.direct_solution(state, tau)
    error_twist = np.abs(solution.dtwist - dtwist_pin).max() / np.abs(dtwist_pin).max()
    ddq_pin = np.concatenate([ddq[s] for s in slices])
    error_joints = np.abs(solution.ddq - ddq_pin).max() / np.abs(ddq_pin).max()
    pin_time = best_time(pinocchio_call, repeat)
    direct_time = best_time(lambda: system.direct_dynamics(state, tau), repeat)
    unchecked_time = best_time(lambda: coopdyn.coupling.solve_direct(system.equation(state, check=False), tau), repeat)
    rows = [
        ["pin.constraintDynamics (two CONTACT_6D, μ = 0)", f"{pin_time * 1e6:.0f}", "1.0×", "—"],
        [
            "coopdyn direct_dynamics (checks the state)",
            f"{direct_time * 1e6:.0f}",
            f"{direct_time / pin_time:.1f}×",
            f"{error_twist:.1e} (V̇_p), {error_joints:.1e} (q̈)",
        ],
        [
            "coopdyn eq. (24) unchecked + solve (simulation path)",
            f"{unchecked_time * 1e6:.0f}",
            f"{unchecked_time / pin_time:.1f}×",
            "same",
        ],
    ]
    status = "agree" if max(error_twist, error_joints) < 1e-9 else "DISAGREE"
    return (
        "## Rigid case with two UR5: coopdyn vs Pinocchio's constraintDynamics\n\n"
        "Two UR5 (example-robot-data) welded to a free box (3 kg, offset centre of mass, full inertia), random "
        f"closed moving state and torques. Accelerations {status} (relative difference below).\n\n"
        + table(["model", "µs per call", "ratio", "relative difference to Pinocchio"], rows)
    )


# ---------------------------------------------------------------------------------------------- simulation


def flexible_scenario(lift_time: float = 1.0):
    """The paper's flexible case: static equilibrium, then a 10 cm lift along y in ``lift_time`` s tracked by a
    joint-space PD (reproduce's law), the desired joint motion precomputed as cubic splines so that both simulators
    evaluate the same, cheap torque law ``torques(t, q, dq) -> (nq,)`` (zeros at passive joints)."""
    system = load(CASES / "flexible.toml")
    start = system.initial.pose
    state, tau_eq = control.static_equilibrium(system, start)
    reference = control.translation_reference(system, start, np.array([0.0, 0.1, 0.0]), lift_time)
    grid = np.linspace(0.0, lift_time, 201)
    desired, guess = [], state.q
    for t in grid:
        closed = system.state_from_object(reference.pose(t), reference.twist(t), qe=state.qe, q_guess=guess)
        desired.append(np.concatenate((closed.q, closed.dq)))
        guess = closed.q
    desired = np.array(desired)
    q_ref = scipy.interpolate.CubicSpline(grid, desired[:, : system.nq], bc_type="clamped", extrapolate=False)
    dq_ref = scipy.interpolate.CubicSpline(grid, desired[:, system.nq :], bc_type="clamped", extrapolate=False)
    dofs = system.actuated_dofs
    end_q, end_dq = desired[-1, : system.nq], desired[-1, system.nq :]

    def torques(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        qd, dqd = (q_ref(t), dq_ref(t)) if t <= lift_time else (end_q, end_dq)
        full = np.zeros(system.nq)
        full[dofs] = tau_eq + 2000.0 * (qd - q)[dofs] + 100.0 * (dqd - dq)[dofs]
        return full

    return system, state, torques


def simulation(sim_time: float, rtol: float, dt: float) -> str:
    from benchmarks.closed_chain import ClosedChain

    system, state, torques = flexible_scenario()
    dofs = system.actuated_dofs

    start = time.perf_counter()
    trajectory = coopdyn.simulate(
        system, state, lambda t, s: torques(t, s.q, s.dq)[dofs], sim_time, dt, method="Radau", rtol=rtol, progress=False
    )
    coopdyn_time = time.perf_counter() - start
    coopdyn_pose = np.column_stack(
        (
            trajectory.pose[:, 0, 3],
            trajectory.pose[:, 1, 3],
            np.arctan2(trajectory.pose[:, 1, 0], trajectory.pose[:, 0, 0]),
        )
    )

    chain = ClosedChain(system, torques)
    y0 = chain.pack_static(state)
    start = time.perf_counter()
    result = scipy.integrate.solve_ivp(
        chain.rhs,
        (0.0, sim_time),
        y0,
        method="Radau",
        t_eval=trajectory.t,
        rtol=rtol,
        atol=chain.tolerances(1e-11),
        jac=chain.jacobian,
    )
    counterpart_time = time.perf_counter() - start
    if not result.success:
        raise RuntimeError(f"the counterpart failed: {result.message}")
    n = 2 * system.nq
    counterpart_pose = result.y.T[:, n : n + 3]

    # object trajectory difference, relative to the largest displacement of the object (the 10 cm lift)
    travel = np.abs(coopdyn_pose[:, :2] - coopdyn_pose[0, :2]).max()
    half = system.object.length / 2
    position_error = np.abs(coopdyn_pose[:, :2] - counterpart_pose[:, :2]).max()
    angle_error = np.abs(coopdyn_pose[:, 2] - counterpart_pose[:, 2]).max() * half
    relative_error = max(position_error, angle_error) / travel
    rows = [
        [
            "coopdyn.simulate (22 modes, W/L model, loops closed by IK)",
            f"{coopdyn_time:.2f}",
            "1.0×",
            f"{trajectory.closure.max():.1e}",
        ],
        [
            "closed chain: joint space + 63 nodal DOF + multipliers (Baumgarte)",
            f"{counterpart_time:.2f}",
            f"{counterpart_time / coopdyn_time:.1f}×",
            f"{chain.max_closure:.1e}",
        ],
    ]
    return (
        f"## Simulation of the flexible case: {sim_time:g} s simulated\n\n"
        f"Static equilibrium, then the 10 cm lift in 1 s tracked by the joint-space PD of `coopdyn reproduce`; both "
        f"Radau, rtol {rtol:g}, output every {dt * 1e3:g} ms; the counterpart starts from its own static "
        f"deflection (all 60 FE modes) under the same grasp displacements. "
        f"Object trajectories differ by at most "
        f"{position_error * 1e3:.3f} mm in position and {angle_error * 1e3:.3f} mm at the beam's ends in rotation: "
        f"{100 * relative_error:.2f} % of the {travel * 1e3:.1f} mm travel (target ≤ 1 %). The counterpart needed "
        f"{chain.evaluations} right-hand sides.\n\n"
        + table(["simulator", "wall time (s)", "ratio", "largest closure error (m, rad)"], rows)
    )


def exudyn_section() -> str:
    """The Exudyn comparison (benchmarks/exudyn_flexible.py, timings and agreement, no reference runs), when the
    optional Exudyn is installed; it runs in its own process."""
    try:
        importlib.metadata.version("exudyn")
    except importlib.metadata.PackageNotFoundError:
        return "## Exudyn\n\nExudyn is not installed (`pip install -e '.[bench]'`, an optional benchmark dependency)."
    script = Path(__file__).resolve().parent / "exudyn_flexible.py"
    result = subprocess.run([sys.executable, str(script), "--no-references"], capture_output=True, text=True)
    if result.returncode:
        return f"## Exudyn\n\n`exudyn_flexible.py` failed:\n\n```\n{result.stderr.strip()}\n```"
    return result.stdout.strip()


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=("per-call", "breakdown", "constraint", "simulation", "exudyn"))
    parser.add_argument("--repeat", type=int, default=7, help="repeats per timing (best is reported)")
    parser.add_argument("--sim-time", type=float, default=1.0, help="simulated time (s) of the flexible case")
    parser.add_argument("--rtol", type=float, default=1e-6, help="integrator tolerance of both simulations")
    parser.add_argument("--dt", type=float, default=0.002, help="output step (s) of both simulations")
    args = parser.parse_args(argv)
    parts = args.only or ("per-call", "breakdown", "constraint", "simulation", "exudyn")
    print(
        f"# coopdyn benchmarks\n\ncoopdyn {importlib.metadata.version('coopdyn')}, Pinocchio {pin.__version__}, "
        f"numpy {np.__version__}, Python {platform.python_version()}, {platform.machine()}; best of {args.repeat}.\n"
    )
    sections = {
        "per-call": lambda: per_call(args.repeat),
        "breakdown": lambda: breakdown(args.repeat),
        "constraint": lambda: constraint_dynamics(args.repeat),
        "simulation": lambda: simulation(args.sim_time, args.rtol, args.dt),
        "exudyn": exudyn_section,
    }
    for part in parts:
        print(sections[part]() + "\n", flush=True)


if __name__ == "__main__":
    main()
