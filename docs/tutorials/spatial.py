"""Tutorial 4: two UR5 arms (example-robot-data) holding a 3D aluminium beam — the spatial model.

Run it with ``python docs/tutorials/spatial.py``; it writes its figure into ``docs/tutorials/figures/``.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import coopdyn
from coopdyn import control

CASE = Path(__file__).resolve().parents[2] / "models" / "cases" / "spatial_ur5_beam.toml"
LIFT_ACCELERATION = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0])  # [v̇; ω̇]: 1 m/s² straight up


def main(out_dir: Path) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    # 1. What the system is (the same facts as `coopdyn info`).
    system = coopdyn.load(CASE)
    state = system.initial_state()
    beam = system.object
    print(system)
    for arm in system.arms:
        print(f"  {arm.name}: {arm.urdf_path.name}, joints {arm.joint_names}, grasp frame {arm.ee_frame!r}")
    print(f"  beam {beam.length} m, {beam.mass:.4g} kg, first modes (Hz) {beam.frequencies_hz[:4].round(1)}")
    print("  closure residual:", system.closure_residual(state))

    # 2. Classification: W_s is (6 + 20) x 12 of rank 12 < 26 -> flexible.
    report = system.classification(state)
    print(report)

    # 3. Inverse dynamics for the rigid acceleration only (the elastic one cannot be imposed), eqs. (27)-(28).
    hold = system.inverse_solution(state, np.zeros(6))
    lift = system.inverse_solution(state, LIFT_ACCELERATION)
    back, ddqe = system.direct_dynamics(state, lift.tau)
    print("tau (hold):", hold.tau.round(3))
    print("tau (lift):", lift.tau.round(3))
    print("direct(inverse):", back.round(10), " max |q̈_e| =", np.abs(ddqe).max().round(4))
    reduced = system.reduced_rigid_model(state)
    # The undeformed beam is not in equilibrium under gravity: it starts to sag (q̈_e ≠ 0 from eq. (27)) and the
    # arms, welded to its ends, accelerate with it. control.static_equilibrium finds the held state at rest.
    print("joint accelerations implied by the hold (rad/s²):", np.abs(hold.ddq).max().round(2))
    rest, tau_rest = control.static_equilibrium(system, system.initial.pose)
    rest_dtwist, rest_ddqe = system.direct_dynamics(rest, tau_rest)
    print("static equilibrium torques:", tau_rest.round(3), " max |V̇_p| =", np.abs(rest_dtwist).max())
    print("A", reduced.A.shape, "J_sys^-T", reduced.J_sys_inv_T.shape)

    # 4. The grasp wrenches [f; n] (world axes, at each grasp point) and their resultant at p.
    force = sum(w[:3] for w in lift.wrenches)
    levers = [system.grasp_target(i, state.pose, state.qe)[:3, 3] - state.pose[:3, 3] for i in range(2)]
    moment = sum(w[3:] + np.cross(r, w[:3]) for r, w in zip(levers, lift.wrenches, strict=True))
    weight_and_lift = beam.mass * (LIFT_ACCELERATION[:3] - system.gravity)
    for arm, wrench in zip(system.arms, lift.wrenches, strict=True):
        print(f"  {arm.name}: f = {wrench[:3].round(4)} N, n = {wrench[3:].round(4)} N·m")
    print("resultant force", force.round(9), "= m (a − g) =", weight_and_lift.round(9), "; moment", moment.round(9))
    try:
        system.inverse_dynamics(state, LIFT_ACCELERATION, ddqe=np.zeros(system.n_modes))
        refused = False
    except coopdyn.DynamicsError as error:
        refused = True
        print("imposing q̈_e is refused:", str(error)[:90], "...")

    fig, axis = plt.subplots(figsize=(6.4, 3.4))
    index = np.arange(system.n_actuated)
    axis.bar(index - 0.27, tau_rest, width=0.27, label="static equilibrium (beam sagged)")
    axis.bar(index, hold.tau, width=0.27, label="$\\dot V_p = 0$, undeformed beam")
    axis.bar(index + 0.27, lift.tau, width=0.27, label="$\\dot v_z = 1$ m/s², undeformed beam")
    names = [f"{arm.name.split('_')[-1]}\n{j.replace('_joint', '')}" for arm in system.arms for j in arm.joint_names]
    axis.set_xticks(index, names, fontsize=6, rotation=90)
    axis.set_ylabel("joint torque (N·m)")
    axis.legend(fontsize=8)
    axis.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(out_dir / "spatial_torques.png", dpi=90)
    plt.close(fig)

    return {
        "dim": system.dim,
        "n_modes": system.n_modes,
        "n_actuated": system.n_actuated,
        "Ws_shape": (report.rows, report.cols),
        "rank": report.rank,
        "kind": report.kind,
        "closure": system.closure_residual(state),
        "tau_hold": hold.tau,
        "tau_lift": lift.tau,
        "tau_rest": tau_rest,
        "rest_accelerations": np.concatenate((rest_dtwist, rest_ddqe)),
        "hold_ddq_max": float(np.abs(hold.ddq).max()),
        "direct_back": back,
        "ddqe": ddqe,
        "wrenches": lift.wrenches,
        "resultant_force": force,
        "resultant_moment": moment,
        "expected_force": weight_and_lift,
        "refused_ddqe": refused,
        "reduced_shapes": (reduced.A.shape, reduced.J_sys_inv_T.shape),
        "figures": ["spatial_torques.png"],
    }


if __name__ == "__main__":
    main(Path(__file__).parent / "figures")
