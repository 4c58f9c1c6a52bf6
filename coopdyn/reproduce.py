"""Reproduce the paper's three case studies (section IV, Figs. 4–9) on this machine.

Each case (``models/cases/{rigid,flexible,articulated}.toml``) starts at rest in static equilibrium and lifts the
object by 10 cm along world y in 1 s (quintic rest-to-rest profile), simulated for 1.5 s:

- rigid: computed torque through the inverse model (eq. (26)) with the internal force F_int = [0, 100, 0]
  (arm 1's grasp wrench [fx, fy, mz], world axes) — Figs. 4 and 5;
- flexible: joint-space tracking from the static-equilibrium torques (the 3 actuators cannot control the 22
  elastic coordinates) — Figs. 6 and 7;
- articulated: starting from a deflected equilibrium, computed torque with vibration suppression, q̈_e = −k q_e − d q̇_e
  imposed through the full-rank W_s — Figs. 8 and 9.

The paper validates against ADAMS. Here, at every sample, the model's accelerations and grasp wrenches are compared
with the independent closed-chain solution of :mod:`coopdyn.validation` (joint-space equations + Lagrange
multipliers, no W, L or operational-space terms) evaluated at the same state and torques, in the same elastic
coordinates. (Against the beam's full FE nodal model the modal model agrees to 1e-6 when every mode is kept — see
``tests/test_system.py``; with 22 of 60 modes a modal state is not an equilibrium of the full FE model, so a
sample-by-sample comparison there measures the truncation, not the model.)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from coopdyn import control, validation
from coopdyn.config import load
from coopdyn.simulate import TorqueFunction, Trajectory, simulate
from coopdyn.system import CooperativeSystem, State

CASES_DIR = Path(__file__).resolve().parent.parent / "models" / "cases"
LIFT = np.array([0.0, 0.1, 0.0])
LIFT_TIME = 1.0
RUN_TIME = 1.5
SAMPLE_TIME = 0.002
INTERNAL_FORCE = np.array([0.0, 100.0, 0.0])
ACCELERATION_LABELS = ("$\\dot v_x$ (m/s²)", "$\\dot v_y$ (m/s²)", "$\\dot\\omega_z$ (rad/s²)")


@dataclass(frozen=True)
class CaseResult:
    """One reproduced case: its trajectory, the reference accelerations along it, and the summary figures."""

    name: str
    system: CooperativeSystem
    trajectory: Trajectory
    reference_dtwist: np.ndarray
    reference_ddqe: np.ndarray
    reference_wrenches: np.ndarray
    figures: list[Path]

    def errors(self) -> dict[str, float]:
        """Largest magnitudes and model-vs-reference differences along the run (SI units)."""
        traj = self.trajectory
        return {
            "dtwist": float(np.max(np.abs(self.reference_dtwist))),
            "dtwist_error": float(np.max(np.abs(traj.dtwist - self.reference_dtwist))),
            "ddqe": float(np.max(np.abs(self.reference_ddqe), initial=0.0)),
            "ddqe_error": float(np.max(np.abs(traj.ddqe - self.reference_ddqe), initial=0.0)),
            "wrench_error": float(np.max(np.abs(traj.wrenches - self.reference_wrenches))),
            "closure": float(np.max(traj.closure)),
            "energy_balance": float(np.max(np.abs(traj.energy - traj.energy[0] - (traj.work - traj.dissipated)))),
        }


def case_scenario(name: str, system: CooperativeSystem) -> tuple[State, TorqueFunction]:
    """The initial state and torque law of case ``name`` (see the module docstring)."""
    start = system.initial.pose
    reference = control.translation_reference(system, start, LIFT, LIFT_TIME)
    if name == "rigid":
        state, _ = control.static_equilibrium(system, start)
        return state, control.computed_torque(system, reference, stiffness=100.0, damping=20.0, internal=INTERNAL_FORCE)
    if name == "articulated":
        # Start from a deflected equilibrium (the least-norm torques and joint deflection that balance gravity):
        # the vibration-suppression law then drives q_e to zero through the full-rank W_s.
        state, _ = control.static_equilibrium(system, start, hold_undeformed=False)
        return state, control.computed_torque(
            system, reference, stiffness=100.0, damping=20.0, elastic_stiffness=400.0, elastic_damping=40.0
        )
    state, tau_eq = control.static_equilibrium(system, start)
    return state, control.joint_tracking(
        system, reference, tau_eq, stiffness=2000.0, damping=100.0, deflection=state.qe
    )


def run_case(name: str, out: Path, run_time: float = RUN_TIME) -> CaseResult:
    """Run one case (``"rigid"``, ``"flexible"`` or ``"articulated"``) and write its figures into ``out``."""
    system = load(CASES_DIR / f"{name}.toml")
    state, tau_fn = case_scenario(name, system)
    trajectory = simulate(system, state, tau_fn, run_time, SAMPLE_TIME, rtol=1e-8, atol=1e-10)
    ref_dtwist, ref_ddqe, ref_wrenches = _reference_along(system, trajectory)
    result = CaseResult(name, system, trajectory, ref_dtwist, ref_ddqe, ref_wrenches, [])
    return CaseResult(**{**result.__dict__, "figures": _figures(result, out)})


def _reference_along(system: CooperativeSystem, trajectory: Trajectory):
    dtwists, ddqes, wrenches = [], [], []
    for k in range(trajectory.t.size):
        state = validation.state_at(system, trajectory, k)
        solution = validation.reference_solution(system, state, trajectory.tau[k])
        dtwists.append(solution.dtwist)
        ddqes.append(solution.ddqe)
        wrenches.append(np.concatenate(solution.wrenches))
    return np.array(dtwists), np.array(ddqes).reshape(trajectory.t.size, -1), np.array(wrenches)


def _figures(result: CaseResult, out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    figures = [_acceleration_figure(result, out)]
    if result.name == "rigid":
        figures.append(_wrench_figure(result, out))
    if result.trajectory.ddqe.shape[1]:
        figures.append(_elastic_figure(result, out))
    return figures


_FIGURE_NUMBERS = {"rigid": (4, 5), "flexible": (7, 6), "articulated": (9, 8)}
_WRENCH_LABELS = ("$f_x$ (N)", "$f_y$ (N)", "$m_z$ (N·m)")


def _comparison_figure(
    path: Path, title: str, t: np.ndarray, model: np.ndarray, reference: np.ndarray, labels, overlay: bool = False
) -> Path:
    """Two panels like the paper's figures: the model's signals (top), model − reference (bottom)."""
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for k, label in enumerate(labels):
        top.plot(t, model[:, k], label=label)
        if overlay:
            top.plot(t, reference[:, k], "--", label=f"{label} reference")
        bottom.plot(t, model[:, k] - reference[:, k], label=f"Δ {label}")
    top.set_title(title)
    bottom.set_title("difference from the independent closed-chain solution")
    bottom.set_xlabel("t (s)")
    for axis in (top, bottom):
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7, ncol=2 if overlay else 1)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def _acceleration_figure(result: CaseResult, out: Path) -> Path:
    number = _FIGURE_NUMBERS[result.name][0]
    return _comparison_figure(
        out / f"fig{number}_{result.name}_acceleration.png",
        f"Fig. {number} ({result.name} object): predicted object acceleration",
        result.trajectory.t,
        result.trajectory.dtwist,
        result.reference_dtwist,
        ACCELERATION_LABELS,
    )


def _wrench_figure(result: CaseResult, out: Path) -> Path:
    return _comparison_figure(
        out / "fig5_rigid_internal_force.png",
        f"Fig. 5 (rigid object): arm 1 grasp wrench with F_int = {INTERNAL_FORCE.tolist()}",
        result.trajectory.t,
        result.trajectory.wrenches[:, :3],
        result.reference_wrenches[:, :3],
        [f"arm 1 {label}" for label in _WRENCH_LABELS],
    )


def _elastic_figure(result: CaseResult, out: Path) -> Path:
    number = _FIGURE_NUMBERS[result.name][1]
    largest = np.argsort(-np.max(np.abs(result.reference_ddqe), axis=0))[:3]
    return _comparison_figure(
        out / f"fig{number}_{result.name}_elastic.png",
        f"Fig. {number} ({result.name} object): elastic accelerations of the largest coordinates",
        result.trajectory.t,
        result.trajectory.ddqe[:, largest],
        result.reference_ddqe[:, largest],
        [f"$\\ddot q_{{e{k + 1}}}$" for k in largest],
        overlay=True,
    )


def summary_table(results: list[CaseResult]) -> str:
    """Markdown table of the maximum model-vs-reference differences of every case."""
    lines = [
        "| case | class | W_s | max abs V̇_p | max abs ΔV̇_p | max abs q̈_e | max abs Δq̈_e | max abs ΔF "
        "| max closure | energy balance (J) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for result in results:
        errors = result.errors()
        report = result.system.classification()
        lines.append(
            f"| {result.name} | {report.kind} | {report.rows}×{report.cols} rank {report.rank} "
            f"| {errors['dtwist']:.3g} | {errors['dtwist_error']:.2e} | {errors['ddqe']:.3g} "
            f"| {errors['ddqe_error']:.2e} | {errors['wrench_error']:.2e} | {errors['closure']:.2e} "
            f"| {errors['energy_balance']:.1e} |"
        )
    return "\n".join(lines) + "\n"


def reproduce(out: Path, cases: tuple[str, ...] = ("rigid", "flexible", "articulated")) -> Path:
    """Run the cases, write their figures and ``summary.md`` into ``out``; returns the summary's path."""
    out = Path(out)
    results = [run_case(name, out) for name in cases]
    summary = out / "summary.md"
    body = [
        "# coopdyn reproduce — the paper's three cases",
        "",
        f"Lift of {LIFT[1]:g} m in {LIFT_TIME:g} s, simulated {RUN_TIME:g} s, sampled every {SAMPLE_TIME:g} s. "
        "Differences are between coopdyn's model (eq. (24)) and the independent closed-chain solution "
        "(joint-space equations + Lagrange multipliers, no W/L/operational-space terms) at the same states and "
        "torques, in the same elastic coordinates.",
        "",
        summary_table(results),
        "Figures: " + ", ".join(f"[{p.name}]({p.name})" for r in results for p in r.figures),
        "",
    ]
    summary.write_text("\n".join(body))
    return summary
