"""Tutorial 3: an articulated object — full-rank W_s and vibration suppression through the inverse model.

Run it with ``python docs/tutorials/articulated.py``; it writes its figure into ``docs/tutorials/figures/``.
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import coopdyn
from coopdyn import control

CASE = Path(__file__).resolve().parents[2] / "models" / "cases" / "articulated.toml"
LIFT = np.array([0.0, 0.1, 0.0])  # 10 cm up (world y) ...
LIFT_TIME = 0.5  # ... in 0.5 s
RUN_TIME = 1.0  # s
KP, KD = 100.0, 20.0  # object pose gains (1/s², 1/s)
KPE, KDE = 400.0, 40.0  # elastic gains: q̈_e = −400 q_e − 40 q̇_e, critically damped at 20 rad/s
KNOCK = np.array([0.0, 0.0, 0.5])  # initial elastic rate (m/s, m/s, rad/s): the object was knocked


def main(out_dir: Path) -> dict:
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    system = coopdyn.load(CASE)
    print(system)
    print("elastic frequencies (Hz):", system.object.frequencies_hz.round(2))

    # 1. Six actuators, 3 rigid + 3 elastic coordinates: W_s is square and invertible.
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    Ws = system.Ws(state)
    report = system.classification(state)
    print("W_s", Ws.shape, "->", report, f"(condition number {np.linalg.cond(Ws):.3g})")

    reference = control.translation_reference(system, system.initial.pose, LIFT, LIFT_TIME)

    def run(law, start):
        return coopdyn.simulate(system, start, law, RUN_TIME, 0.002, rtol=1e-8, atol=1e-10)

    # 2. Without the model's elastic part: PD on the actuated joints toward the loops closed on the reference,
    #    plus the static-equilibrium torques. The lift excites the elastic joint.
    pd = run(control.joint_tracking(system, reference, tau_eq, stiffness=2000.0, damping=100.0), state)
    # 3. With the inverse model (eq. (26) with W_s invertible): impose V̇_p and q̈_e = −k_pe q_e − k_de q̇_e.
    inverse_law = control.computed_torque(system, reference, KP, KD, elastic_stiffness=KPE, elastic_damping=KDE)
    ct = run(inverse_law, state)
    # 4. The same law after a knock: the elastic coordinates follow the commanded dynamics exactly,
    #    dθ(t) = v0 t exp(−20 t) for q̈ = −400 q − 40 q̇ from q(0) = 0, q̇(0) = v0.
    knocked = run(inverse_law, system.state_from_object(system.initial.pose, dqe=KNOCK, q_guess=state.q))
    expected = KNOCK[2] * knocked.t * np.exp(-np.sqrt(KPE) * knocked.t)
    knock_error = np.abs(knocked.qe[:, 2] - expected).max()

    pd_max = np.abs(pd.qe).max(axis=0)
    ct_max = np.abs(ct.qe).max(axis=0)
    factor = pd_max.max() / max(ct_max.max(), 1e-300)
    print("max |q_e| joint PD:      ", pd_max)
    print("max |q_e| inverse model: ", ct_max, f"(suppression factor {factor:.2g})")
    print(f"knocked: max |dθ − v0 t e^(−20t)| = {knock_error:.2e} rad, max |dθ| = {np.abs(knocked.qe[:, 2]).max():.4f}")

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    top.plot(pd.t, 1e3 * pd.qe[:, 2], label="joint PD (no elastic model)")
    top.plot(ct.t, 1e3 * ct.qe[:, 2], label="inverse model, $\\ddot q_e = -k_{pe} q_e - k_{de} \\dot q_e$")
    top.set_ylabel("$d\\theta$ (mrad)")
    top.set_title("10 cm lift in 0.5 s from rest", fontsize=10)
    top.legend(fontsize=8)
    bottom.plot(knocked.t, 1e3 * knocked.qe[:, 2], label="inverse model after a knock ($\\dot q_e(0) = [0, 0, 0.5]$)")
    bottom.plot(knocked.t, 1e3 * expected, "--", label="$v_0\\, t\\, e^{-20 t}$")
    bottom.set_ylabel("$d\\theta$ (mrad)")
    bottom.set_xlabel("t (s)")
    bottom.legend(fontsize=8)
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_dir / "articulated_suppression.png", dpi=90)
    plt.close(fig)

    return {
        "Ws_shape": Ws.shape,
        "rank": report.rank,
        "kind": report.kind,
        "Ws_condition": float(np.linalg.cond(Ws)),
        "frequencies_hz": system.object.frequencies_hz,
        "pd_max_qe": pd_max,
        "ct_max_qe": ct_max,
        "suppression_factor": float(factor),
        "pd_tracking_error": float(np.abs(pd.pose[:, 1, 3] - [reference.pose(t)[1, 3] for t in pd.t]).max()),
        "ct_tracking_error": float(np.abs(ct.pose[:, 1, 3] - [reference.pose(t)[1, 3] for t in ct.t]).max()),
        "knock_error": float(knock_error),
        "knock_max": float(np.abs(knocked.qe[:, 2]).max()),
        "knock_other_max": float(np.abs(knocked.qe[:, :2]).max()),
        "knock_final": float(np.abs(knocked.qe[-1]).max()),
        "figures": ["articulated_suppression.png"],
    }


if __name__ == "__main__":
    main(Path(__file__).parent / "figures")
