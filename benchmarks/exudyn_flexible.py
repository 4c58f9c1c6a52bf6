"""Exudyn counterpart of the paper's flexible case (issue 7, optional): the same planar scene simulated by Exudyn and
by ``coopdyn.simulate``, timed and compared.

Run from the repository root (needs the optional ``bench`` dependencies: ``pip install -e .[bench]``)::

    .venv/bin/python benchmarks/exudyn_flexible.py            # both scenarios, 1 s each, markdown on stdout
    .venv/bin/python benchmarks/exudyn_flexible.py --scenario step --t-final 0.5
    .venv/bin/python benchmarks/exudyn_flexible.py --no-references   # timings only (no accuracy columns)

Scene (models/cases/flexible.toml): two planar 3R arms (bases (0, 0) and (1.2, 0)), links as Exudyn
``RigidBody2D`` with ``RevoluteJoint2D`` (redundant coordinates, index-3 constraints), each link's mass and ZZ on
its own joint axis; the aluminium beam (0.6 m, 5 mm x 20 mm) as 16 ``ANCFCable2D`` elements (axial + bending,
nonlinear), welded at both ends to the tools by ``GenericJoint`` (x, y and rotation z locked) between a rigid marker
on the tool link and a rigid marker on the end element (its slope gives the rotation). Gravity (0, -9.81, 0).
Implicit generalized-α, fixed step 1e-4 (``--dt``). Structural damping: coopdyn uses modal ζ = 0.01; the cable gets
strain-rate damping β·EI and β·EA with β = 2ζ/ω₁ (ζ = 0.01 at the first free-free mode, stiffer modes more damped).

Scenarios, both driven by constant torques (order: arm 1 joint1, joint2, arm 2 joint2):

* ``hold``: the static-equilibrium torques of ``coopdyn.control.static_equilibrium`` for 1 s — the object should
  stay near rest in both simulators;
* ``step``: the same plus 1 N·m on arm 1's shoulder for 1 s — the object moves.

Both start from coopdyn's static equilibrium (arms' joints and the beam's sag, from the 22 modes, on the Exudyn
nodes). Compared: wall time per simulated second, and the object centre — Exudyn: the beam's material midpoint
(node 8 of 17); coopdyn: the origin of p (``traj.pose[:, :3, 3]``) and, for an exact like-for-like, the material
midpoint ``p + R Φ_d(0) q_e``. The maximum difference is reported relative to the object's travel.

Equal accuracy is measured, not assumed: each simulator's integration error is the largest distance between its
midpoint and its own reference run — Exudyn at a step ten times smaller, coopdyn at rtol 1e-8, atol 1e-10 — and
coopdyn runs at the tolerance (``--rtol``, ``--atol``; default 1e-4, 1e-6) whose error does not exceed Exudyn's.
coopdyn's solver counts (right-hand sides, Jacobians, LU factorisations of ``solve_ivp``) are reported with its time.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

try:
    import exudyn as exu
    import exudyn.itemInterface as eii
    import exudyn.utilities as exu_util  # noqa: F401  (registers mbs.Create* helpers)
except ImportError:
    sys.exit(
        "benchmarks/exudyn_flexible.py needs Exudyn, an optional benchmark dependency: "
        "pip install -e '.[bench]' (or pip install 'exudyn>=1.9')."
    )

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.append(str(ROOT))

import coopdyn  # noqa: E402
from coopdyn import control  # noqa: E402

CASE = ROOT / "models" / "cases" / "flexible.toml"
N_ELEMENTS = 16
D = (0.0, 0.5, 0.5)  # modified DH d_j (Table I)
TOOL = 0.2  # tool frame along x of link 3
MASS = (10.0, 5.0, 5.0)
ZZ = (5.0, 5.0, 4.0)
ZETA = 0.01
RTOL, ATOL = 1e-4, 1e-6  # coopdyn's tolerance for the comparison: its error then stays below Exudyn's (README)
REFERENCE_RTOL, REFERENCE_ATOL = 1e-8, 1e-10  # coopdyn's reference run
REFERENCE_REFINEMENT = 10  # Exudyn's reference run: a step this many times smaller


def table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines)


def link_frames(base: np.ndarray, q: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """World (position (2,), angle) of the link-j frames (on joint j's axis) of a planar 3R arm."""
    frames, position, angle = [], np.asarray(base[:2], dtype=float), 0.0
    for d, qj in zip(D, q, strict=True):
        position = position + d * np.array([np.cos(angle), np.sin(angle)])
        angle += qj
        frames.append((position.copy(), angle))
    return frames


def beam_nodes(system: coopdyn.CooperativeSystem, state: coopdyn.State) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, 2) and unit slopes (n, 2) of the 17 ANCF nodes on coopdyn's deformed beam."""
    beam = system.object
    x = np.linspace(-beam.length / 2, beam.length / 2, N_ELEMENTS + 1)
    R, p = state.pose[:3, :3], state.pose[:3, 3]
    positions, slopes = [], []
    for xi in x:
        u = beam.displacement(np.array([xi, 0.0, 0.0]), state.qe)
        positions.append((p + R @ (np.array([xi, 0.0, 0.0]) + u[:3]))[:2])
        tangent = R @ np.array([np.cos(u[5]), np.sin(u[5]), 0.0])
        slopes.append(tangent[:2])
    return np.array(positions), np.array(slopes)


def build_exudyn(system: coopdyn.CooperativeSystem, state: coopdyn.State, tau: np.ndarray):
    """The Exudyn scene at coopdyn's state, constant joint torques ``tau`` (a,). Returns (SC, mbs, mid-node index)."""
    SC = exu.SystemContainer()
    mbs = SC.AddSystem()
    g = np.asarray(system.gravity, dtype=float)
    ground = mbs.AddObject(eii.ObjectGround())

    torque_of = {(0, 0): tau[0], (0, 1): tau[1], (1, 1): tau[2]}
    tools = []
    for i, (arm, q) in enumerate(zip(system.arms, system.split_joints(state.q), strict=True)):
        frames = link_frames(arm.base[:3, 3], q)
        parent = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=ground, localPosition=list(arm.base[:3, 3])))
        parent_rigid = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=ground, localPosition=list(arm.base[:3, 3])))
        parent_offset, previous = 0.0, ground
        for j, (position, angle) in enumerate(frames):
            node = mbs.AddNode(eii.NodeRigidBody2D(referenceCoordinates=[position[0], position[1], angle]))
            body = mbs.AddObject(eii.ObjectRigidBody2D(mass=MASS[j], inertia=ZZ[j], nodeNumber=node))
            at_joint = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
            rigid = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=body, localPosition=[0.0, 0.0, 0.0]))
            if j > 0:
                parent = mbs.AddMarker(eii.MarkerBodyPosition(bodyNumber=previous, localPosition=[parent_offset, 0, 0]))
            mbs.AddObject(eii.ObjectJointRevolute2D(markerNumbers=[parent, at_joint]))
            mbs.AddLoad(eii.LoadForceVector(markerNumber=at_joint, loadVector=list(MASS[j] * g)))
            torque = torque_of.get((i, j), 0.0)
            if torque:
                mbs.AddLoad(eii.LoadTorqueVector(markerNumber=rigid, loadVector=[0.0, 0.0, torque]))
                mbs.AddLoad(eii.LoadTorqueVector(markerNumber=parent_rigid, loadVector=[0.0, 0.0, -torque]))
            previous, parent_rigid = body, rigid
            parent_offset = D[j + 1] if j + 1 < len(D) else TOOL
        tools.append(previous)

    beam = system.object
    EI, EA = beam.E * beam.Iz, beam.E * beam.area
    omega1 = 2 * np.pi * float(beam.frequencies_hz[0])
    beta = 2 * ZETA / omega1
    positions, slopes = beam_nodes(system, state)
    nodes = [
        mbs.AddNode(eii.NodePoint2DSlope1(referenceCoordinates=[*r, *s]))
        for r, s in zip(positions, slopes, strict=True)
    ]
    element_length = beam.length / N_ELEMENTS
    elements = []
    for e in range(N_ELEMENTS):
        elements.append(
            mbs.AddObject(
                eii.ObjectANCFCable2D(
                    nodeNumbers=[nodes[e], nodes[e + 1]],
                    length=element_length,
                    massPerLength=beam.rho * beam.area,
                    bendingStiffness=EI,
                    axialStiffness=EA,
                    bendingDamping=beta * EI,
                    axialDamping=beta * EA,
                )
            )
        )
        mass = mbs.AddMarker(eii.MarkerBodyMass(bodyNumber=elements[-1]))
        mbs.AddLoad(eii.LoadMassProportional(markerNumber=mass, loadVector=list(g)))

    # Welds: tool frame (TOOL along x of link 3) and the beam's end; arm 2's tool points along -x of the beam.
    for tool, element, local, flip in (
        (tools[0], elements[0], 0.0, 0.0),
        (tools[1], elements[-1], element_length, np.pi),
    ):
        c, s = np.cos(flip), np.sin(flip)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        tool_frame = exu.HT(rotation=rotation, translation=np.array([TOOL, 0.0, 0.0]))
        m_tool = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=tool, localHT=tool_frame))
        m_beam = mbs.AddMarker(eii.MarkerBodyRigid(bodyNumber=element, localPosition=[local, 0.0, 0.0]))
        mbs.AddObject(eii.ObjectJointGeneric(markerNumbers=[m_tool, m_beam], constrainedAxes=[1, 1, 0, 0, 0, 1]))
    mbs.Assemble()
    return SC, mbs, nodes[N_ELEMENTS // 2]


def run_exudyn(system, state, tau, t_final: float, dt: float, out_dt: float):
    """Simulate; returns (wall time (s), t (T,), midpoint (T, 2))."""
    _container, mbs, mid = build_exudyn(system, state, tau)
    settings = exu.SimulationSettings()
    settings.timeIntegration.numberOfSteps = round(t_final / dt)
    settings.timeIntegration.endTime = t_final
    settings.timeIntegration.generalizedAlpha.spectralRadius = 0.9
    settings.timeIntegration.newton.useModifiedNewton = True
    settings.timeIntegration.verboseMode = 0
    settings.solution.file.write = False
    settings.solution.sensors.writePeriod = out_dt
    settings.show.statistics = False
    settings.show.computationTime = False
    sensor = mbs.AddSensor(
        eii.SensorNode(
            nodeNumber=mid, storeInternal=True, writeToFile=False, outputVariableType=exu.OutputVariableType.Position
        )
    )
    mbs.Assemble()
    start = time.perf_counter()
    exu.SolveDynamic(mbs, settings)
    wall = time.perf_counter() - start
    data = mbs.GetSensorStoredData(sensor)
    return wall, data[:, 0], data[:, 1:3]


@dataclass(frozen=True)
class CoopdynRun:
    """One ``coopdyn.simulate`` run: wall time (s), samples t (T,), p's origin and the material midpoint (T, 2),
    the largest energy-balance error |E − E0 − (W − D)| and the largest |W| (J), and the solver's counts."""

    wall: float
    t: np.ndarray
    origin: np.ndarray
    midpoint: np.ndarray
    balance: float
    work: float
    nfev: int
    njev: int
    nlu: int


def run_coopdyn(system, state, tau, t_final: float, out_dt: float, rtol: float, atol: float) -> CoopdynRun:
    """Simulate at ``rtol``, ``atol``; the solver's counts come with the trajectory."""
    start = time.perf_counter()
    traj = coopdyn.simulate(system, state, lambda t, s: tau, t_final, out_dt, rtol=rtol, atol=atol)
    wall = time.perf_counter() - start
    origin = traj.pose[:, :3, 3]
    midpoint = np.array(
        [
            o + T[:3, :3] @ system.object.displacement(np.zeros(3), qe)[:3]
            for o, T, qe in zip(origin, traj.pose, traj.qe, strict=True)
        ]
    )
    balance = float(np.max(np.abs(traj.energy - traj.energy[0] - (traj.work - traj.dissipated))))
    work = float(np.max(np.abs(traj.work)))
    return CoopdynRun(wall, traj.t, origin[:, :2], midpoint[:, :2], balance, work, traj.nfev, traj.njev, traj.nlu)


def largest_distance(t: np.ndarray, path: np.ndarray, t_other: np.ndarray, other: np.ndarray) -> float:
    """Largest distance between two sampled planar paths, ``other`` interpolated at ``t`` (within its span)."""
    keep = t <= t_other[-1] + 1e-12
    resampled = np.column_stack([np.interp(t[keep], t_other, other[:, k]) for k in range(2)])
    return float(np.max(np.linalg.norm(path[keep] - resampled, axis=1)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=("hold", "step", "both"), default="both")
    parser.add_argument("--t-final", type=float, default=1.0)
    parser.add_argument("--dt", type=float, default=1e-4, help="Exudyn's fixed step (s)")
    parser.add_argument("--out-dt", type=float, default=1e-3, help="output step of both (s)")
    parser.add_argument("--rtol", type=float, default=RTOL, help=f"coopdyn's relative tolerance (default {RTOL:g})")
    parser.add_argument("--atol", type=float, default=ATOL, help=f"coopdyn's absolute tolerance (default {ATOL:g})")
    parser.add_argument(
        "--no-references",
        dest="references",
        action="store_false",
        help="skip the reference runs (Exudyn at dt/10, coopdyn at rtol 1e-8) and the accuracy columns",
    )
    args = parser.parse_args(argv)

    system = coopdyn.load(CASE)
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    scenarios = {"hold": tau_eq, "step": tau_eq + np.array([1.0, 0.0, 0.0])}
    names = list(scenarios) if args.scenario == "both" else [args.scenario]

    # Warm up both (first-call costs: Exudyn's solver set-up, coopdyn's imports), then time.
    run_exudyn(system, state, tau_eq, 10 * args.dt, args.dt, args.dt)
    run_coopdyn(system, state, tau_eq, 10 * args.out_dt, args.out_dt, args.rtol, args.atol)
    speed, accuracy = [], []
    for name in names:
        tau = scenarios[name]
        w_exu, t_exu, mid_exu = run_exudyn(system, state, tau, args.t_final, args.dt, args.out_dt)
        run = run_coopdyn(system, state, tau, args.t_final, args.out_dt, args.rtol, args.atol)
        travel = max(np.max(np.linalg.norm(run.midpoint - run.midpoint[0], axis=1)), 1e-300)
        moved = travel > 1e-3  # relative figures only for a scenario where the object moves (> 1 mm)

        def show(value: float, moved: bool = moved, travel: float = travel) -> str:
            return f"{value * 1e6:.2f} ({100 * value / travel:.2g} %)" if moved else f"{value * 1e6:.2f}"

        diff_mid = largest_distance(run.t, run.midpoint, t_exu, mid_exu)
        diff_origin = largest_distance(run.t, run.origin, t_exu, mid_exu)
        row = [
            name,
            f"{w_exu / args.t_final:.2f}",
            f"{run.wall / args.t_final:.2f}",
            f"{w_exu / run.wall:.2f}",
            f"{run.nfev} / {run.njev} / {run.nlu}",
        ]
        errors = ["—", "—"]
        if args.references:
            dt_ref = args.dt / REFERENCE_REFINEMENT
            w_exu_ref, t_exu_ref, mid_exu_ref = run_exudyn(system, state, tau, args.t_final, dt_ref, args.out_dt)
            ref = run_coopdyn(system, state, tau, args.t_final, args.out_dt, REFERENCE_RTOL, REFERENCE_ATOL)
            row += [f"{w_exu_ref / args.t_final:.2f}", f"{ref.wall / args.t_final:.2f}"]
            errors = [
                show(largest_distance(t_exu, mid_exu, t_exu_ref, mid_exu_ref)),
                show(largest_distance(run.t, run.midpoint, ref.t, ref.midpoint)),
            ]
        balance = f"{run.balance:.1e} of {run.work:.2g}"
        accuracy.append([name, f"{travel * 1e6:.1f}", *errors, balance, show(diff_mid), show(diff_origin)])
        speed.append(row)
    print(
        f"## Exudyn {exu.__version__} vs coopdyn: paper's flexible case, {args.t_final:g} s simulated\n\n"
        f"Exudyn: 6 RigidBody2D + RevoluteJoint2D, {N_ELEMENTS} ANCFCable2D, generalized-α (ρ∞ = 0.9), "
        f"fixed step {args.dt:g} s. coopdyn: `coopdyn.simulate(..., dt={args.out_dt:g}, rtol={args.rtol:g}, "
        f"atol={args.atol:g})` (22 modes, Radau). Constant torques from `static_equilibrium` (+1 N·m on arm 1's "
        "shoulder for `step`). Wall times per simulated second.\n"
    )
    header = [
        "scenario",
        "Exudyn (s / sim. s)",
        "coopdyn (s / sim. s)",
        "Exudyn / coopdyn",
        "coopdyn right-hand sides / Jacobians / LU",
    ]
    if args.references:
        header += [
            f"reference: Exudyn at {args.dt / REFERENCE_REFINEMENT:g} s (s / sim. s)",
            f"reference: coopdyn at rtol {REFERENCE_RTOL:g}, atol {REFERENCE_ATOL:g} (s / sim. s)",
        ]
    print(table(header, speed))
    print(
        "\nDistances in µm between beam midpoints; in brackets, % of the object's travel (coopdyn's material "
        "midpoint), when it moves. Integration error: each simulator against its own reference run.\n"
    )
    header = [
        "scenario",
        "travel, coopdyn (µm)",
        "integration error, Exudyn",
        "integration error, coopdyn",
        "coopdyn energy balance error (J), of the work (J)",
        "Exudyn midpoint vs coopdyn material midpoint",
        "Exudyn midpoint vs coopdyn p origin",
    ]
    print(table(header, accuracy))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
