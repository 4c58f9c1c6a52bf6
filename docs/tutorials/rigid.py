"""Tutorial 1: a rigid box held by two planar 3R arms — W_s, internal wrenches, inverse dynamics and a lift.

Run it with ``python docs/tutorials/rigid.py``; it writes its figure into ``docs/tutorials/figures/``.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import coopdyn
from coopdyn import control

CASE = Path(__file__).resolve().parents[2] / "models" / "cases" / "rigid.toml"
INTERNAL = np.array([0.0, 100.0, 0.0])  # F_int: arm 1's internal grasp wrench [fx, fy, mz] (N, N, N·m)
LIFT = np.array([0.0, 0.1, 0.0])  # 10 cm up (world y)
LIFT_TIME = 0.5  # s


def main(out_dir: Path) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    # 1. The system and its closed initial state (inverse kinematics of both arms).
    system = coopdyn.load(CASE)
    state = system.initial_state()
    print(system)
    print("closure residual:", system.closure_residual(state))

    # 2. The system Jacobian W_s ((dim + N) x a = 3 x 6) and the object class.
    Ws = system.Ws(state)
    report = system.classification(state)
    print("W_s", Ws.shape, "->", report)

    # 3. The internal-wrench basis: 3 torque directions that move nothing.
    basis = system.internal_wrench_basis(state)
    print("Λ", basis.shape, "max |W_s Λ| =", np.abs(Ws @ basis).max())

    # 4. Inverse dynamics: accelerate the box upward at 1 m/s², without and with F_int = [0, 100, 0].
    dtwist = np.array([0.0, 1.0, 0.0])
    plain = system.inverse_solution(state, dtwist)
    loaded = system.inverse_solution(state, dtwist, internal=INTERNAL)
    delta_arm1 = loaded.wrenches[0] - plain.wrenches[0]
    delta_arm2 = loaded.wrenches[1] - plain.wrenches[1]
    print("tau without F_int:", plain.tau.round(3))
    print("tau with F_int:   ", loaded.tau.round(3))
    print("arm 1 wrench change:", delta_arm1.round(9), " arm 2:", delta_arm2.round(9))
    back, _ = system.direct_dynamics(state, loaded.tau)  # the direct model gives the acceleration back
    print("direct(inverse) =", back.round(12))

    # 5. A 10 cm lift in 0.5 s by computed torque through the inverse model, holding F_int all along.
    start, _ = control.static_equilibrium(system, system.initial.pose, internal=INTERNAL)
    reference = control.translation_reference(system, system.initial.pose, LIFT, LIFT_TIME)
    law = control.computed_torque(system, reference, stiffness=100.0, damping=20.0, internal=INTERNAL)
    traj = coopdyn.simulate(system, start, law, t_final=0.6, dt=0.005)
    desired_y = np.array([reference.pose(t)[1, 3] for t in traj.t])
    tracking = np.abs(traj.pose[:, 1, 3] - desired_y).max()
    # The wrenches the arms must supply for the motion alone: half of m (a - g) each, plus F_int on arm 1.
    motion_fy = 0.5 * system.object.mass * (traj.dtwist[:, 1] - system.gravity[1])
    internal_fy = traj.wrenches[:, 1] - motion_fy
    print(f"lift: max tracking error {tracking:.2e} m, final p {traj.pose[-1][:3, 3].round(6)}")

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    top.plot(traj.t, 100 * (traj.pose[:, 1, 3] - start.pose[1, 3]), label="simulated")
    top.plot(traj.t, 100 * (desired_y - start.pose[1, 3]), "--", label="reference")
    top.set_ylabel("object lift (cm)")
    top.legend(fontsize=8)
    bottom.plot(traj.t, traj.wrenches[:, 1], label="arm 1 $f_y$")
    bottom.plot(traj.t, traj.wrenches[:, 4], label="arm 2 $f_y$")
    bottom.plot(traj.t, internal_fy, ":", label="arm 1 $f_y - m(\\dot v_y - g_y)/2$")
    bottom.set_ylabel("grasp force (N)")
    bottom.set_xlabel("t (s)")
    bottom.legend(fontsize=8)
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
    fig.suptitle("Rigid box: computed-torque lift with $F_{int} = [0, 100, 0]$", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "rigid_lift.png", dpi=90)
    plt.close(fig)

    return {
        "Ws_shape": Ws.shape,
        "rank": report.rank,
        "kind": report.kind,
        "redundancy": report.redundancy,
        "basis_shape": basis.shape,
        "Ws_basis_max": float(np.abs(Ws @ basis).max()),
        "tau_plain": plain.tau,
        "tau_loaded": loaded.tau,
        "delta_arm1": delta_arm1,
        "delta_arm2": delta_arm2,
        "direct_back": back,
        "tracking_error": float(tracking),
        "final_position": traj.pose[-1][:3, 3],
        "closure_max": float(traj.closure.max()),
        "internal_fy": internal_fy,
        "figures": ["rigid_lift.png"],
    }


if __name__ == "__main__":
    main(Path(__file__).parent / "figures")
