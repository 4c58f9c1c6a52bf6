"""Tutorial 2: a flexible aluminium beam — free-free modes, static sag, the direct model and vibration.

Run it with ``python docs/tutorials/flexible.py``; it writes its figures into ``docs/tutorials/figures/``.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import scipy.linalg

import coopdyn
from coopdyn import control

CASE = Path(__file__).resolve().parents[2] / "models" / "cases" / "flexible.toml"
# Roots β_n L of cos(βL) cosh(βL) = 1: the free-free Euler–Bernoulli beam.
BETA_L = np.array([4.730040745, 7.853204624, 10.99560784, 14.13716549, 17.27875966, 20.42035225])
STEP = np.array([5.0, 0.0, 0.0])  # N·m added to arm 1's shoulder at t = 0
RUN_TIME = 0.06  # s


def main(out_dir: Path) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = coopdyn.load(CASE)
    beam = system.object
    n = system.n_modes
    print(system)

    # 1. Free-free frequencies against Euler–Bernoulli. Sort the modes into bending (y) and axial (x) ones.
    stations = np.linspace(-beam.length / 2, beam.length / 2, 121)
    points = np.column_stack((stations, np.zeros_like(stations), np.zeros_like(stations)))

    def shape(qe):  # (121, 6) displacement and rotation along the axis, frame p
        return np.array([beam.displacement(point, qe) for point in points])

    shapes = [shape(np.eye(n)[k]) for k in range(n)]
    bending = [k for k in range(n) if np.sum(shapes[k][:, 1] ** 2) > np.sum(shapes[k][:, 0] ** 2)]
    axial = [k for k in range(n) if k not in bending]
    wave = np.sqrt(beam.E * beam.Iz / (beam.rho * beam.area * beam.length**4))  # in-plane bending: I_z
    analytic_bending = BETA_L**2 * wave / (2 * np.pi)
    model_bending = beam.frequencies_hz[bending[: BETA_L.size]]
    analytic_axial = np.arange(1, len(axial) + 1) / (2 * beam.length) * np.sqrt(beam.E / beam.rho)
    model_axial = beam.frequencies_hz[axial]
    print("bending (Hz):", model_bending.round(2), "Euler–Bernoulli:", analytic_bending.round(2))
    print("relative difference:", (model_bending / analytic_bending - 1).round(6))
    print("axial (Hz):", model_axial.round(1), "analytic:", analytic_axial.round(1))

    # 2. Static equilibrium: the beam sags under gravity until W_s τ = bias(q_e).
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    static_shape = shape(state.qe)
    ends = 0.5 * (static_shape[0, 1] + static_shape[-1, 1])
    sag = static_shape[stations.size // 2, 1] - ends  # mid-span deflection below the ends' chord
    print(f"holding torques {tau_eq.round(4)} N·m, mid-span sag {sag * 1e6:.1f} µm")
    # Beam theory: a pinned beam under its weight w, plus the end moments the grasps apply (passive wrists).
    held = system.direct_solution(state, tau_eq)
    end_moment = 0.5 * (abs(held.wrenches[0][2]) + abs(held.wrenches[1][2]))
    tension = 0.5 * (abs(held.wrenches[0][0]) + abs(held.wrenches[1][0]))
    weight = beam.rho * beam.area * abs(system.gravity[1])
    stiffness_ei = beam.E * beam.Iz
    beam_theory_sag = 5 * weight * beam.length**4 / (384 * stiffness_ei) + end_moment * beam.length**2 / (
        8 * stiffness_ei
    )
    print(f"end moments {end_moment:.4f} N·m, tension {tension:.2f} N -> beam theory {beam_theory_sag * 1e6:.1f} µm")

    # 3. The direct model: at equilibrium nothing accelerates; a torque step accelerates object and modes.
    rest_dtwist, rest_ddqe = system.direct_dynamics(state, tau_eq)
    step_dtwist, step_ddqe = system.direct_dynamics(state, tau_eq + STEP)
    reduced = system.reduced_rigid_model(state)  # eqs. (27)-(31): A (3x3), J_sys^{-T} (3x3), c (3,)
    print("at rest: max |V̇_p| =", np.abs(rest_dtwist).max(), " max |q̈_e| =", np.abs(rest_ddqe).max())
    print("after the step: V̇_p =", step_dtwist.round(5))

    # In-system frequencies: eq. (24)'s total inertia (arms included) against the beam's stiffness.
    equation = system.equation(state)
    stiffness = np.zeros_like(equation.mass)
    stiffness[system.dim :, system.dim :] = beam.stiffness
    eigenvalues = scipy.linalg.eigh(stiffness, equation.mass, eigvals_only=True)
    held_hz = np.sqrt(np.clip(eigenvalues, 0.0, None)) / (2 * np.pi)
    held_hz = held_hz[held_hz > 1e-3]
    print("held-beam frequencies (Hz):", held_hz[:4].round(2))

    # 4. Simulate the step: the beam rings on top of its static sag.
    traj = coopdyn.simulate(system, state, lambda t, s: tau_eq + STEP, RUN_TIME, 0.0005, rtol=1e-6, atol=1e-10)
    middle, first, last = (np.array([beam.displacement(p, qe)[1] for qe in traj.qe]) for p in points[[60, 0, -1]])
    deflection = middle - 0.5 * (first + last) - sag  # change of the mid-span deflection (m)
    trend = np.polyval(np.polyfit(traj.t, deflection, 2), traj.t)  # the slow wrist modes
    ringing = deflection - trend
    crossings = traj.t[np.nonzero(np.diff(np.sign(ringing)))[0]]
    vibration_hz = 1.0 / (2.0 * np.mean(np.diff(crossings)))
    print(f"simulated ringing at {vibration_hz:.1f} Hz; closure ≤ {traj.closure.max():.1e}")

    # Figures.
    fig, (modes_axis, sag_axis) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    for k in bending[:3]:
        y = shapes[k][:, 1]
        modes_axis.plot(stations, y / np.abs(y).max(), label=f"mode {k + 1}: {beam.frequencies_hz[k]:.1f} Hz")
    modes_axis.set_ylabel("$\\Phi_{d,y}$ (normalised)")
    modes_axis.set_title("First bending modes (free-free, mean axes)", fontsize=10)
    modes_axis.legend(fontsize=8)
    sag_axis.plot(stations, 1e6 * static_shape[:, 1], label="static deflection $\\Phi_{d,y} q_e$")
    sag_axis.set_ylabel("deflection (µm)")
    sag_axis.set_xlabel("axial coordinate s (m)")
    sag_axis.set_title(f"Static sag held by the arms: {abs(sag) * 1e6:.0f} µm at mid-span", fontsize=10)
    for axis in (modes_axis, sag_axis):
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "flexible_modes.png", dpi=90)
    plt.close(fig)

    fig, (qe_axis, mid_axis) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    for k in bending[:3]:
        qe_axis.plot(1e3 * traj.t, traj.qe[:, k] - state.qe[k], label=f"$q_{{e{k + 1}}}$")
    qe_axis.set_ylabel("$q_e - q_{e,static}$")
    qe_axis.set_title(f"Torque step of {STEP[0]:g} N·m on arm 1's shoulder at t = 0", fontsize=10)
    qe_axis.legend(fontsize=8)
    mid_axis.plot(1e3 * traj.t, 1e6 * deflection, label="mid-span deflection change")
    mid_axis.plot(1e3 * traj.t, 1e6 * trend, "--", label="slow trend (wrist modes)")
    mid_axis.set_ylabel("µm")
    mid_axis.set_xlabel("t (ms)")
    mid_axis.legend(fontsize=8)
    for axis in (qe_axis, mid_axis):
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "flexible_step.png", dpi=90)
    plt.close(fig)

    return {
        "Ws_shape": system.Ws(state).shape,
        "kind": system.classify(),
        "frequencies_hz": beam.frequencies_hz,
        "bending_hz": model_bending,
        "bending_analytic_hz": analytic_bending,
        "axial_hz": model_axial,
        "axial_analytic_hz": analytic_axial,
        "tau_eq": tau_eq,
        "sag": float(sag),
        "beam_theory_sag": float(beam_theory_sag),
        "end_moment": float(end_moment),
        "tension": float(tension),
        "rest_dtwist": rest_dtwist,
        "rest_ddqe": rest_ddqe,
        "step_dtwist": step_dtwist,
        "step_ddqe": step_ddqe,
        "reduced_shapes": (reduced.A.shape, reduced.J_sys_inv_T.shape, reduced.c.shape),
        "held_hz": held_hz,
        "vibration_hz": float(vibration_hz),
        "ringing_amplitude": float(np.abs(ringing).max()),
        "closure_max": float(traj.closure.max()),
        "method": traj.method,
        "figures": ["flexible_modes.png", "flexible_step.png"],
    }


if __name__ == "__main__":
    main(Path(__file__).parent / "figures")
