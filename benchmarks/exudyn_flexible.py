"""Exudyn counterpart of the paper's flexible case (issue 7, optional): the same planar scene simulated by Exudyn and
by ``coopdyn.simulate``, timed and compared.

Run from the repository root (needs the optional ``bench`` dependencies: ``pip install -e .[bench]``)::

    .venv/bin/python benchmarks/exudyn_flexible.py            # both scenarios, 1 s each, markdown on stdout
    .venv/bin/python benchmarks/exudyn_flexible.py --scenario step --t-final 0.5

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
"""

from __future__ import annotations

import argparse
import os
import sys
import time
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


def run_coopdyn(system, state, tau, t_final: float, out_dt: float):
    """Simulate; returns (wall time (s), t (T,), p origin (T, 2), material midpoint (T, 2))."""
    start = time.perf_counter()
    traj = coopdyn.simulate(system, state, lambda t, s: tau, t_final, out_dt)
    wall = time.perf_counter() - start
    origin = traj.pose[:, :3, 3]
    midpoint = np.array(
        [
            o + T[:3, :3] @ system.object.displacement(np.zeros(3), qe)[:3]
            for o, T, qe in zip(origin, traj.pose, traj.qe, strict=True)
        ]
    )
    return wall, traj.t, origin[:, :2], midpoint[:, :2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", choices=("hold", "step", "both"), default="both")
    parser.add_argument("--t-final", type=float, default=1.0)
    parser.add_argument("--dt", type=float, default=1e-4, help="Exudyn's fixed step (s)")
    parser.add_argument("--out-dt", type=float, default=1e-3, help="output step of both (s)")
    args = parser.parse_args(argv)

    system = coopdyn.load(CASE)
    state, tau_eq = control.static_equilibrium(system, system.initial.pose)
    scenarios = {"hold": tau_eq, "step": tau_eq + np.array([1.0, 0.0, 0.0])}
    names = list(scenarios) if args.scenario == "both" else [args.scenario]

    rows = []
    for name in names:
        tau = scenarios[name]
        w_exu, t_exu, mid_exu = run_exudyn(system, state, tau, args.t_final, args.dt, args.out_dt)
        w_coop, t_coop, origin, mid_coop = run_coopdyn(system, state, tau, args.t_final, args.out_dt)
        # Common samples (both output every out_dt; interpolate to be safe).
        t = t_coop[t_coop <= min(t_exu[-1], t_coop[-1]) + 1e-12]
        exu_t = np.column_stack([np.interp(t, t_exu, mid_exu[:, k]) for k in range(2)])
        travel = max(np.max(np.linalg.norm(mid_coop - mid_coop[0], axis=1)), 1e-300)
        diff_origin = np.max(np.linalg.norm(exu_t - origin[: len(t)], axis=1))
        diff_mid = np.max(np.linalg.norm(exu_t - mid_coop[: len(t)], axis=1))
        travel_exu = np.max(np.linalg.norm(mid_exu - mid_exu[0], axis=1))
        moved = travel > 1e-3  # relative figures only for a scenario where the object moves (> 1 mm)

        def show(value: float, moved: bool = moved, travel: float = travel) -> str:
            return f"{value * 1e6:.1f} ({100 * value / travel:.2f} %)" if moved else f"{value * 1e6:.1f}"

        rows.append(
            [
                name,
                f"{w_exu / args.t_final:.2f}",
                f"{w_coop / args.t_final:.2f}",
                f"{w_exu / w_coop:.2f}",
                f"{travel * 1e6:.1f}",
                f"{travel_exu * 1e6:.1f}",
                show(diff_mid),
                show(diff_origin),
            ]
        )
    print(
        f"## Exudyn {exu.__version__} vs coopdyn: paper's flexible case, {args.t_final:g} s simulated\n\n"
        f"Exudyn: 6 RigidBody2D + RevoluteJoint2D, {N_ELEMENTS} ANCFCable2D, generalized-α (ρ∞ = 0.9), "
        f"fixed step {args.dt:g} s. coopdyn: `coopdyn.simulate(..., dt={args.out_dt:g})` (22 modes). "
        "Constant torques from `static_equilibrium` (+1 N·m on arm 1's shoulder for `step`). Distances in µm; "
        "in brackets, % of the object's travel (coopdyn's material midpoint), when it moves.\n"
    )
    header = [
        "scenario",
        "Exudyn wall (s / sim. s)",
        "coopdyn wall (s / sim. s)",
        "Exudyn / coopdyn",
        "travel, coopdyn (µm)",
        "travel, Exudyn (µm)",
        "max Δ, Exudyn midpoint vs coopdyn material midpoint",
        "max Δ, Exudyn midpoint vs coopdyn p origin",
    ]
    print(table(header, rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
