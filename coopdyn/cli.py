"""The ``coopdyn`` command: ``info``, ``inverse``, ``simulate`` and ``reproduce``.

Errors are one line on stderr naming the file and the problem, with exit status 1.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

from coopdyn.errors import ConfigError, CoopdynError


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``coopdyn`` console script; returns the exit status."""
    parser = _parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except CoopdynError as error:
        print(f"coopdyn: error: {error}", file=sys.stderr)
        return 1
    except OSError as error:
        print(f"coopdyn: error: {error.filename or ''}: {error.strerror or error}", file=sys.stderr)
        return 1


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coopdyn", description="Dynamics of cooperative arms holding a rigid, flexible or articulated object."
    )
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    info = commands.add_parser("info", help="describe a system: dimensions, object class, W_s rank, modes")
    info.add_argument("system", type=Path, help="system file (TOML)")
    info.set_defaults(handler=_info)

    inverse = commands.add_parser("inverse", help="joint torques along an object trajectory, to CSV")
    inverse.add_argument("system", type=Path, help="system file (TOML)")
    inverse.add_argument(
        "--trajectory",
        type=Path,
        required=True,
        help="CSV with columns t, pose (x y theta | x y z rx ry rz), twist, acceleration; see docs",
    )
    inverse.add_argument("--out", type=Path, default=None, help="output CSV (default: stdout)")
    inverse.set_defaults(handler=_inverse)

    sim = commands.add_parser("simulate", help="simulate the direct model from the initial state")
    sim.add_argument("system", type=Path, help="system file (TOML)")
    sim.add_argument("--t", type=float, default=1.0, dest="t_final", help="duration in s (default 1)")
    sim.add_argument("--dt", type=float, default=0.005, help="output step in s (default 0.005)")
    sim.add_argument(
        "--tau", default="gravity", help="'gravity' (static-equilibrium torques) or a CSV with columns t, tau_0, ..."
    )
    sim.add_argument("--out", type=Path, default=Path("out"), help="output directory (default ./out)")
    sim.add_argument("--rtol", type=float, default=1e-8, help="integrator relative tolerance (default 1e-8)")
    sim.add_argument("--atol", type=float, default=1e-10, help="integrator absolute tolerance (default 1e-10)")
    sim.set_defaults(handler=_simulate)

    rep = commands.add_parser("reproduce", help="reproduce the paper's three cases: figures and summary.md")
    rep.add_argument("--out", type=Path, default=Path("reproduce-out"), help="output directory")
    rep.add_argument(
        "--case", action="append", choices=("rigid", "flexible", "articulated"), help="run only these cases"
    )
    rep.set_defaults(handler=_reproduce)
    return parser


def _info(args) -> int:
    from coopdyn.config import load

    system = load(args.system)
    report = system.classification()
    print(f"{system.name}  ({args.system})")
    print(f"  motion {system.motion}: dim {system.dim}, elastic coordinates N = {system.n_modes}")
    print(f"  object: {type(system.object).__name__}, mass {system.object.mass:.6g} kg")
    for i, arm in enumerate(system.arms):
        passive = [arm.joint_names[j] for j in arm.passive]
        print(
            f"  arm {i + 1} {arm.name!r}: {arm.urdf_path.name}, {arm.nv} joints, grasp frame {arm.ee_frame!r}, "
            f"{len(arm.actuated)} actuated" + (f", passive {passive}" if passive else "")
        )
    print(f"  actuated joints a = {system.n_actuated}")
    print(f"  class: {report}")
    if system.n_modes:
        frequencies = ", ".join(f"{f:.4g}" for f in system.object.frequencies_hz)
        print(f"  elastic frequencies (Hz): {frequencies}")
    return 0


def _read_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    if len(rows) < 2:
        raise ConfigError(f"{path}: expected a header row and at least one data row")
    header = [name.strip() for name in rows[0]]
    try:
        data = np.array([[float(x) for x in row] for row in rows[1:] if row], dtype=float)
    except ValueError as error:
        raise ConfigError(f"{path}: non-numeric value ({error})") from None
    if data.shape[1] != len(header):
        raise ConfigError(f"{path}: rows have {data.shape[1]} values but the header names {len(header)} columns")
    if not np.all(np.isfinite(data)):
        raise ConfigError(f"{path}: contains non-finite values")
    return {name: data[:, k] for k, name in enumerate(header)}


def _columns(table: dict[str, np.ndarray], names: list[str], path: Path) -> np.ndarray:
    missing = [name for name in names if name not in table]
    if missing:
        raise ConfigError(f"{path}: missing columns {missing} (has {list(table)})")
    return np.column_stack([table[name] for name in names])


def _trajectory_columns(system) -> tuple[list[str], list[str], list[str]]:
    if system.motion == "planar":
        return ["x", "y", "theta"], ["vx", "vy", "wz"], ["ax", "ay", "alphaz"]
    return (
        ["x", "y", "z", "rx", "ry", "rz"],
        ["vx", "vy", "vz", "wx", "wy", "wz"],
        ["ax", "ay", "az", "alphax", "alphay", "alphaz"],
    )


def _pose_from_row(system, values: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation

    pose = np.eye(4)
    if system.motion == "planar":
        pose[:3, :3] = Rotation.from_rotvec([0.0, 0.0, values[2]]).as_matrix()
        pose[:2, 3] = values[:2]
    else:
        pose[:3, :3] = Rotation.from_rotvec(values[3:6]).as_matrix()
        pose[:3, 3] = values[:3]
    return pose


def _inverse(args) -> int:
    from coopdyn.config import load

    system = load(args.system)
    table = _read_csv(args.trajectory)
    pose_names, twist_names, acceleration_names = _trajectory_columns(system)
    times = _columns(table, ["t"], args.trajectory)[:, 0]
    poses = _columns(table, pose_names, args.trajectory)
    twists = _columns(table, twist_names, args.trajectory)
    accelerations = _columns(table, acceleration_names, args.trajectory)
    q_guess = None
    rows = []
    for k, t in enumerate(times):
        state = system.state_from_object(_pose_from_row(system, poses[k]), twists[k], q_guess=q_guess)
        q_guess = state.q
        rows.append([t, *system.inverse_dynamics(state, accelerations[k])])
    header = ["t"] + [f"tau_{j}" for j in range(system.n_actuated)]
    handle = args.out.open("w", newline="") if args.out else sys.stdout
    try:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
    finally:
        if args.out:
            handle.close()
    return 0


def _simulate(args) -> int:
    from coopdyn import control
    from coopdyn.config import load
    from coopdyn.simulate import simulate

    system = load(args.system)
    if args.tau == "gravity":
        state, tau_eq = control.static_equilibrium(system, system.initial.pose)

        def tau_fn(t, current):
            return tau_eq
    else:
        path = Path(args.tau)
        table = _read_csv(path)
        times = _columns(table, ["t"], path)[:, 0]
        torques = _columns(table, [f"tau_{j}" for j in range(system.n_actuated)], path)
        state = system.initial_state()

        def tau_fn(t, current):
            return np.array([np.interp(t, times, torques[:, j]) for j in range(torques.shape[1])])

    trajectory = simulate(system, state, tau_fn, args.t_final, args.dt, rtol=args.rtol, atol=args.atol)
    args.out.mkdir(parents=True, exist_ok=True)
    trajectory.to_csv(args.out / "trajectory.csv")
    figure = _trajectory_figure(system, trajectory, args.out / "trajectory.png")
    print(f"wrote {args.out / 'trajectory.csv'} and {figure} ({trajectory.t.size} samples, {trajectory.method})")
    return 0


def _trajectory_figure(system, trajectory, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    panels = 3 if system.n_modes else 2
    fig, axes = plt.subplots(panels, 1, figsize=(7, 2.6 * panels), sharex=True)
    for k, axis in enumerate("xyz"[: 2 if system.motion == "planar" else 3]):
        axes[0].plot(trajectory.t, trajectory.pose[:, k, 3], label=axis)
    axes[0].set_ylabel("object position (m)")
    for k in range(system.dim):
        axes[1].plot(trajectory.t, trajectory.dtwist[:, k], label=f"V̇_p[{k}]")
    axes[1].set_ylabel("object acceleration")
    if system.n_modes:
        axes[2].plot(trajectory.t, trajectory.qe)
        axes[2].set_ylabel("elastic coordinates $q_e$")
    axes[-1].set_xlabel("t (s)")
    for axis in axes[:2]:
        axis.legend(fontsize=8)
    for axis in axes:
        axis.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _reproduce(args) -> int:
    from coopdyn.reproduce import reproduce

    cases = tuple(args.case) if args.case else ("rigid", "flexible", "articulated")
    summary = reproduce(args.out, cases)
    print(summary.read_text())
    print(f"figures and summary in {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
