"""Validation of the independent closed-chain reference (coopdyn/validation.py) on its own.

The reference is checked against Pinocchio's closed-loop solver (``pin.constraintDynamics`` with 6-D loop
closures) on two UR5 arms holding a free-floating box and on the paper's planar 3R arms holding a box, and by the
energy balance dE/dt = Σ τ·q̇ (no damping); with coopdyn's beam, nodal coordinates + mean axes equal all modes.
"""

from __future__ import annotations

import importlib.metadata
import pathlib
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
import pytest

from coopdyn import validation as ref

GRAVITY_Z = np.array([0.0, 0.0, -9.81])
GRAVITY_Y = np.array([0.0, -9.81, 0.0])


def _ur5_urdf() -> str:
    dist = importlib.metadata.distribution("example-robot-data")
    path = dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")
    return str(path)


# ------------------------------------------------------------------------------------------- stand-ins


@dataclass
class ArmStandIn:
    """What the reference needs of an arm: a Pinocchio model, its world base pose and the grasp frame name."""

    model: pin.Model
    base: np.ndarray
    ee_frame: str


@dataclass(frozen=True)
class PointMasses:
    """Shaped like coopdyn's MassPoints: position (K, 3), mass (K,), inertia (K, 3, 3), phi_d/phi_r (K, 3, N)."""

    position: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    phi_d: np.ndarray
    phi_r: np.ndarray


@dataclass
class RigidStandIn:
    """A rigid body as one mass point at its centre of mass (N = 0)."""

    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the com, p axes
    mass_points: PointMasses = field(init=False)
    stiffness: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    damping: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))

    def __post_init__(self):
        self.mass_points = PointMasses(
            position=np.asarray(self.com, dtype=float)[None, :],
            mass=np.array([self.mass]),
            inertia=np.asarray(self.inertia, dtype=float)[None, :, :],
            phi_d=np.zeros((1, 3, 0)),
            phi_r=np.zeros((1, 3, 0)),
        )


def _se3(R=None, t=None) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def _rot(axis, angle) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    return pin.exp3(angle * axis / np.linalg.norm(axis))


def _pinocchio_solve(model, cmodels, q, v, tau, mu=0.0):
    data = model.createData()
    cdatas = [cm.createData() for cm in cmodels]
    pin.initConstraintDynamics(model, data, cmodels, cdatas)
    settings = pin.ProximalSettings(1e-14, mu, 200)
    ddq = pin.constraintDynamics(model, data, q, v, tau, cmodels, cdatas, settings)
    return ddq.copy(), data


def _rel(a, b) -> float:
    return float(np.abs(a - b).max() / np.abs(b).max())


# ------------------------------------------------------------------------------------------ two UR5 arms


def _ur5_scene(rng, obj=None, grasps=None, qe=(), dqe=(), nodal=False):
    """Two UR5s welded to an object: consistent positions and velocities, random torques.

    Arm 1's base is tilted; the object sits where arm 1's tool says; arm 2's base is placed where its tool must
    be.  Default object: a box with an offset centre of mass and a full inertia tensor.  With an elastic ``obj``
    the tools hold the *deformed* grasp frames (coordinates ``qe``, ``dqe``).
    """
    ur5 = pin.buildModelFromUrdf(_ur5_urdf())
    q1 = np.array([0.3, -1.1, 1.4, -0.9, -1.4, 0.4]) + 0.2 * rng.standard_normal(6)
    q2 = np.array([-0.5, -1.7, 1.9, -1.5, 1.2, -0.3]) + 0.2 * rng.standard_normal(6)
    base1 = _se3(_rot([0.2, 0.1, 1.0], 0.7), [0.1, -0.6, 0.2])
    if grasps is None:
        grasps = [
            _se3(_rot([0, 1, 0], np.pi / 2), [-0.15, 0.0, 0.02]),
            _se3(_rot([1, 0, 0], np.pi) @ _rot([0, 1, 0], np.pi / 2), [0.15, 0.01, -0.02]),
        ]
    if obj is None:
        obj = RigidStandIn(
            mass=3.0,
            com=np.array([0.02, -0.01, 0.03]),
            inertia=_rot([1, 2, 3], 0.4) @ np.diag([0.05, 0.08, 0.1]) @ _rot([1, 2, 3], 0.4).T,
        )
    qe, dqe = np.asarray(qe, dtype=float), np.asarray(dqe, dtype=float)
    phis = ref.object_model(obj, grasps, nodal=nodal).grasp_phi
    local = [ref.grasp_pose(np.eye(4), G, phi, qe) for G, phi in zip(grasps, phis, strict=True)]  # in p
    arm1 = ArmStandIn(ur5, base1, "tool0")
    pose = ref.arm_joint_space(arm1, q1, q1 * 0, GRAVITY_Z).pose @ np.linalg.inv(local[0])
    tool2 = ref.arm_joint_space(ArmStandIn(ur5, np.eye(4), "tool0"), q2, q2 * 0, GRAVITY_Z).pose
    arm2 = ArmStandIn(ur5, pose @ local[1] @ np.linalg.inv(tool2), "tool0")
    twist = 0.5 * rng.standard_normal(6)
    dqs = []
    for arm, q, G, phi in zip((arm1, arm2), (q1, q2), grasps, phis, strict=True):
        J = ref.arm_joint_space(arm, q, q * 0, GRAVITY_Z).J
        mp = ref.material_point(pose[:3, :3], twist[:3], twist[3:], G[:3, 3], phi[:3], phi[3:], qe, dqe)
        dqs.append(np.linalg.solve(J, np.concatenate([mp.v, mp.w])))
    taus = [20.0 * rng.standard_normal(6), 20.0 * rng.standard_normal(6)]
    return [arm1, arm2], [q1, q2], dqs, taus, obj, pose, twist, grasps


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_ur5_pair_matches_pinocchio_constraint_dynamics(seed):
    rng = np.random.default_rng(seed)
    arms, qs, dqs, taus, box, pose, twist, grasps = _ur5_scene(rng)
    S = [np.eye(6), np.eye(6)]
    closure = ref.closure_residuals(arms, qs, dqs, box, pose, twist, [], [], grasps, S, motion="spatial")
    assert closure["max_position"] < 1e-12 and closure["max_velocity"] < 1e-12

    out = ref.closed_chain_accelerations(
        arms, qs, dqs, taus, box, pose, twist, [], [], grasps, S, GRAVITY_Z, motion="spatial"
    )
    assert out["kkt_residual"] < 1e-13

    inertia = pin.Inertia(box.mass, box.com, box.inertia)
    model, _, slices, cmodels = ref.pinocchio_closed_loop_model(
        pin.JointModelFreeFlyer(), inertia, arms, grasps, GRAVITY_Z
    )
    R = pose[:3, :3]
    q = np.concatenate([pin.SE3ToXYZQUAT(pin.SE3(pose)), *qs])
    v_loc, w_loc = R.T @ twist[:3], R.T @ twist[3:]
    v = np.concatenate([v_loc, w_loc, *dqs])
    tau = np.concatenate([np.zeros(6), *taus])
    ddq, data = _pinocchio_solve(model, cmodels, q, v, tau)
    # free-flyer ddq = d/dt of the body-frame velocity; classical world acceleration of the origin:
    dtwist_pin = np.concatenate([R @ (ddq[:3] + np.cross(w_loc, v_loc)), R @ ddq[3:6]])
    ref_all = np.concatenate([out["dtwist6"], *out["ddq"]])
    pin_all = np.concatenate([dtwist_pin, *[ddq[s] for s in slices]])
    err = _rel(ref_all, pin_all)
    print(f"UR5 pair seed {seed}: relative acceleration error vs pin.constraintDynamics = {err:.2e}")
    assert err < 1e-8

    # Pinocchio's λ is the wrench on the arm's tool (first joint of the constraint) in the contact frame:
    # the wrench of the arm on the object is its opposite, rotated to world axes.
    for i, (arm, q) in enumerate(zip(arms, qs, strict=True)):
        R_tool = ref.arm_joint_space(arm, q, q * 0, GRAVITY_Z).pose[:3, :3]
        lam = data.lambda_c[6 * i : 6 * i + 6]
        wrench_pin = -np.concatenate([R_tool @ lam[:3], R_tool @ lam[3:]])
        assert _rel(out["grasp_wrenches"][i], wrench_pin) < 1e-8


def test_ur5_pair_energy_balance():
    rng = np.random.default_rng(7)
    arms, qs, dqs, taus, box, pose, twist, grasps = _ur5_scene(rng)
    S = [np.eye(6), np.eye(6)]
    args = (arms, qs, dqs)
    out = ref.closed_chain_accelerations(*args, taus, box, pose, twist, [], [], grasps, S, GRAVITY_Z, "spatial")
    rate = ref.energy_rate(*args, box, pose, twist, [], [], GRAVITY_Z, out)
    power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True))
    print(f"UR5 pair: dE/dt = {rate:.12e}, Σ τ·q̇ = {power:.12e}, difference {abs(rate - power):.2e} W")
    assert abs(rate - power) < 1e-8 * max(1.0, abs(power))


# --------------------------------------------------------------------------------------- planar 3R arms

D_PARAMS = (0.0, 0.5, 0.5)
TOOL = 0.2
MASSES = (10.0, 5.0, 5.0)
ZZ = (5.0, 5.0, 4.0)


def planar_3r_model() -> pin.Model:
    """The paper's planar 3R arm (Table I, modified DH): frame j = frame j−1 moved d_j along x, turned θ_j about z.

    Link j: mass M_j, centre of mass on joint axis j, inertia ZZ_j about it; tool frame 0.2 along x_3.
    """
    model = pin.Model()
    parent = 0
    for j, (d, m, zz) in enumerate(zip(D_PARAMS, MASSES, ZZ, strict=True)):
        parent = model.addJoint(parent, pin.JointModelRZ(), pin.SE3(np.eye(3), np.array([d, 0, 0])), f"j{j + 1}")
        model.appendBodyToJoint(parent, pin.Inertia(m, np.zeros(3), np.diag([0.0, 0.0, zz])), pin.SE3.Identity())
        model.addBodyFrame(f"link{j + 1}", parent, pin.SE3.Identity(), len(model.frames) - 1)
    model.addFrame(
        pin.Frame("tool", parent, len(model.frames) - 1, pin.SE3(np.eye(3), np.array([TOOL, 0, 0])), pin.OP_FRAME)
    )
    return model


def planar_ik(base_xy, target_xy, phi, elbow_sign) -> np.ndarray:
    """Joint angles putting the tool of a planar 3R at ``target_xy`` with tool angle ``phi``; sign(q2) = elbow_sign."""
    w = np.asarray(target_xy) - np.asarray(base_xy) - TOOL * np.array([np.cos(phi), np.sin(phi)])
    l1, l2 = D_PARAMS[1], D_PARAMS[2]
    c2 = (w @ w - l1**2 - l2**2) / (2 * l1 * l2)
    q2 = elbow_sign * np.arccos(np.clip(c2, -1, 1))
    q1 = np.arctan2(w[1], w[0]) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return np.array([q1, q2, phi - q1 - q2])


PLANAR_BASES = (np.array([0.0, 0.0]), np.array([1.2, 0.0]))
PLANAR_GRASPS = (_se3(t=[-0.3, 0, 0]), _se3(_rot([0, 0, 1], np.pi), [0.3, 0, 0]))
PLANAR_BOX = dict(mass=2.0, com=np.zeros(3), inertia=np.diag([0.0, 0.0, 0.05]))


def planar_state(arms, grasps, xy, theta, twist3, obj=None, qe=(), dqe=(), nodal=False):
    """Closed planar state: object at (xy, θ), twist [vx, vy, ωz]; IK elbow-up (q2 < 0 arm 1, q2 > 0 arm 2).

    With an elastic ``obj`` the arms reach the *deformed* grasp frames (coordinates ``qe``, ``dqe``).
    Returns (pose (4, 4), twist (6,), q list, dq list).
    """
    pose = _se3(_rot([0, 0, 1], theta), [xy[0], xy[1], 0.0])
    twist = ref.PLANAR_BASIS @ np.asarray(twist3, dtype=float)
    qe, dqe = np.asarray(qe, dtype=float), np.asarray(dqe, dtype=float)
    if obj is None:
        phis = [np.zeros((6, 0))] * len(grasps)
    else:
        phis = ref.object_model(obj, grasps, nodal=nodal).grasp_phi
    qs, dqs = [], []
    for arm, G, phi, base_xy, sign in zip(arms, grasps, phis, PLANAR_BASES, (-1, 1), strict=True):
        T = ref.grasp_pose(pose, G, phi, qe)
        q = planar_ik(base_xy, T[:2, 3], np.arctan2(T[1, 0], T[0, 0]), sign)
        J = ref.arm_joint_space(arm, q, q * 0, GRAVITY_Y).J[[0, 1, 5]]
        mp = ref.material_point(pose[:3, :3], twist[:3], twist[3:], G[:3, 3], phi[:3], phi[3:], qe, dqe)
        qs.append(q)
        dqs.append(np.linalg.solve(J, np.concatenate([mp.v, mp.w])[[0, 1, 5]]))
    return pose, twist, qs, dqs


def planar_arms():
    model = planar_3r_model()
    return [ArmStandIn(model, _se3(t=[*b, 0.0]), "tool") for b in PLANAR_BASES]


@pytest.mark.parametrize("seed", [0, 1])
def test_planar_3r_matches_pinocchio_constraint_dynamics(seed):
    rng = np.random.default_rng(seed)
    arms = planar_arms()
    box = RigidStandIn(**PLANAR_BOX)
    xy = np.array([0.6, 0.7]) + 0.05 * rng.standard_normal(2)
    theta = 0.1 * rng.standard_normal()
    pose, twist, qs, dqs = planar_state(arms, PLANAR_GRASPS, xy, theta, rng.standard_normal(3))
    S = [ref.PLANAR_BASIS] * 2
    closure = ref.closure_residuals(arms, qs, dqs, box, pose, twist, [], [], PLANAR_GRASPS, S)
    assert closure["max_position"] < 1e-12 and closure["max_velocity"] < 1e-12
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    out = ref.closed_chain_accelerations(arms, qs, dqs, taus, box, pose, twist, [], [], PLANAR_GRASPS, S, GRAVITY_Y)
    assert out["kkt_residual"] < 1e-13
    assert np.allclose(out["dtwist6"][[2, 3, 4]], 0.0)

    # Pinocchio: box on a planar joint (q = [x, y, cos θ, sin θ], v = [vx, vy, ω] body axes), 6-D welds whose
    # out-of-plane rows vanish identically (redundant): the proximal solver handles them.
    inertia = pin.Inertia(box.mass, box.com, box.inertia)
    model, _, slices, cmodels = ref.pinocchio_closed_loop_model(
        pin.JointModelPlanar(), inertia, arms, PLANAR_GRASPS, GRAVITY_Y
    )
    R = pose[:3, :3]
    v_loc = R.T @ twist[:3]
    q = np.concatenate([[pose[0, 3], pose[1, 3], np.cos(theta), np.sin(theta)], *qs])
    v = np.concatenate([v_loc[:2], [twist[5]], *dqs])
    ddq, _ = _pinocchio_solve(model, cmodels, q, v, np.concatenate([np.zeros(3), *taus]), mu=1e-9)
    a_loc = np.array([ddq[0], ddq[1], 0.0]) + np.cross([0.0, 0.0, twist[5]], v_loc)
    dtwist_pin = np.concatenate([(R @ a_loc)[:2], [ddq[2]]])
    ref_all = np.concatenate([out["dtwist6"][[0, 1, 5]], *out["ddq"]])
    pin_all = np.concatenate([dtwist_pin, *[ddq[s] for s in slices]])
    err = _rel(ref_all, pin_all)
    print(f"planar 3R seed {seed}: relative acceleration error vs pin.constraintDynamics = {err:.2e}")
    assert err < 1e-8


@pytest.mark.parametrize("torque", [0.0, 30.0])
def test_planar_3r_energy_balance(torque):
    rng = np.random.default_rng(3)
    arms = planar_arms()
    box = RigidStandIn(**PLANAR_BOX)
    pose, twist, qs, dqs = planar_state(arms, PLANAR_GRASPS, [0.62, 0.68], 0.05, rng.standard_normal(3))
    taus = [torque * rng.standard_normal(3) for _ in arms]
    S = [ref.PLANAR_BASIS] * 2
    out = ref.closed_chain_accelerations(arms, qs, dqs, taus, box, pose, twist, [], [], PLANAR_GRASPS, S, GRAVITY_Y)
    rate = ref.energy_rate(arms, qs, dqs, box, pose, twist, [], [], GRAVITY_Y, out)
    power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True))
    print(f"planar 3R τ-scale {torque}: dE/dt − Σ τ·q̇ = {rate - power:.2e} W")
    assert abs(rate - power) < 1e-9 * max(1.0, abs(power))
    # the check can fail: a 1e-6 rad/s² error on one joint acceleration is seen
    wrong = dict(out, ddq=[out["ddq"][0] + np.array([1e-6, 0.0, 0.0]), out["ddq"][1]])
    wrong_rate = ref.energy_rate(arms, qs, dqs, box, pose, twist, [], [], GRAVITY_Y, wrong)
    assert abs(wrong_rate - power) > 1e3 * abs(rate - power)


def test_planar_consistent_with_spatial_solve():
    """A planar scene solved as spatial (6-D welds, B = I) gives the same in-plane accelerations."""
    rng = np.random.default_rng(5)
    arms = planar_arms()
    box = RigidStandIn(mass=2.0, com=np.zeros(3), inertia=np.diag([0.01, 0.02, 0.05]))
    pose, twist, qs, dqs = planar_state(arms, PLANAR_GRASPS, [0.6, 0.7], 0.0, rng.standard_normal(3))
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    common = (arms, qs, dqs, taus, box, pose, twist, [], [], PLANAR_GRASPS)
    planar = ref.closed_chain_accelerations(*common, [ref.PLANAR_BASIS] * 2, GRAVITY_Y)
    spatial = ref.closed_chain_accelerations(*common, [np.eye(6)] * 2, GRAVITY_Y, motion="spatial")
    assert _rel(spatial["dtwist6"], planar["dtwist6"]) < 1e-10
    for a, b in zip(spatial["ddq"], planar["ddq"], strict=True):
        assert np.allclose(a, b, rtol=0, atol=1e-10 * np.abs(b).max())


def test_closure_residuals_detect_inconsistency():
    """The closure helper is not blind: a perturbed q or q̇ shows up at the right level."""
    arms = planar_arms()
    box = RigidStandIn(**PLANAR_BOX)
    pose, twist, qs, dqs = planar_state(arms, PLANAR_GRASPS, [0.6, 0.7], 0.0, [0.1, -0.2, 0.3])
    S = [ref.PLANAR_BASIS] * 2
    bad_q = [qs[0] + np.array([1e-4, 0, 0]), qs[1]]
    res = ref.closure_residuals(arms, bad_q, dqs, box, pose, twist, [], [], PLANAR_GRASPS, S)
    assert res["max_position"] > 1e-5
    bad_dq = [dqs[0], dqs[1] + np.array([0, 1e-4, 0])]
    res = ref.closure_residuals(arms, qs, bad_dq, box, pose, twist, [], [], PLANAR_GRASPS, S)
    assert res["max_position"] < 1e-12 and res["max_velocity"] > 1e-5


# ------------------------------------------------------------------- with coopdyn's arms and objects


def test_planar_3r_urdf_arm_gives_same_reference():
    """coopdyn.Arm on models/planar_3r/planar_3r.urdf behaves like the arm built in code from Table I."""
    from coopdyn.arm import Arm

    urdf = pathlib.Path(__file__).resolve().parents[1] / "models" / "planar_3r" / "planar_3r.urdf"
    arms_code = planar_arms()
    arms_urdf = [Arm(urdf, "tool", base=a.base, gravity=GRAVITY_Y) for a in arms_code]
    rng = np.random.default_rng(11)
    box = RigidStandIn(**PLANAR_BOX)
    pose, twist, qs, dqs = planar_state(arms_code, PLANAR_GRASPS, [0.58, 0.72], -0.05, rng.standard_normal(3))
    taus = [30.0 * rng.standard_normal(3) for _ in arms_code]
    S = [ref.PLANAR_BASIS] * 2
    common = (qs, dqs, taus, box, pose, twist, [], [], PLANAR_GRASPS, S, GRAVITY_Y)
    a = ref.closed_chain_accelerations(arms_code, *common)
    b = ref.closed_chain_accelerations(arms_urdf, *common)
    err = _rel(np.concatenate([b["dtwist6"], *b["ddq"]]), np.concatenate([a["dtwist6"], *a["ddq"]]))
    print(f"planar 3R URDF (coopdyn.Arm) vs in-code model: relative difference {err:.2e}")
    assert err < 1e-12


# ------------------------------------------------------------- beam: nodal (mean axes) vs all modes


def paper_beam(n_elements=4, planar=True, n_modes=None, **kwargs):
    """The paper's aluminium beam (0.6 m, 5 mm in plane × 20 mm), centred on p along x; every elastic mode kept
    unless ``n_modes`` says otherwise."""
    from coopdyn.flexible.sections import rectangle
    from coopdyn.objects import BeamObject

    n_modes = (3 if planar else 6) * n_elements if n_modes is None else n_modes
    return BeamObject(
        0.6, 70e9, 2700.0, rectangle(0.005, 0.02), n_elements=n_elements, n_modes=n_modes, planar=planar, **kwargs
    )


def _modal_state(beam, rng):
    """Random modal coordinates and velocities: ~1 mm on the first mode, less on the stiffer ones."""
    w = np.sqrt(beam.omega2)
    amp = 4e-4 * (w[0] / w) ** 2
    return amp * rng.standard_normal(len(w)), 0.3 * amp * w * rng.standard_normal(len(w))


def _beam_state(beam, rng):
    """Random consistent state of the planar arms holding the beam at its ends (modal coordinates)."""
    qe, dqe = _modal_state(beam, rng)
    arms = planar_arms()
    pose, twist, qs, dqs = planar_state(
        arms, PLANAR_GRASPS, [0.61, 0.69], 0.04, rng.standard_normal(3), beam, qe, dqe, nodal=False
    )
    return arms, pose, twist, qs, dqs, qe, dqe


def test_beam_nodal_mass_points_reproduce_fe_mass():
    beam = paper_beam()
    pts = beam.nodal_mass_points()
    M = np.einsum("k,kai,kaj->ij", pts.mass, pts.phi_d, pts.phi_d)
    M += np.einsum("kai,kab,kbj->ij", pts.phi_r, pts.inertia, pts.phi_r)
    assert np.allclose(M, beam.fe.M, rtol=0, atol=1e-12 * np.abs(beam.fe.M).max())
    # elastic modes are M-orthogonal to the rigid ones: the modal floating frame is the mean-axis frame
    C = beam.fe.rigid_modes.T @ beam.fe.M
    assert np.abs(C @ beam.modal_matrix).max() < 1e-10


@pytest.mark.parametrize("rayleigh", [(0.0, 0.0), (2.0, 1e-5)])
def test_beam_energy_balance(rayleigh):
    rng = np.random.default_rng(22)
    beam = paper_beam(rayleigh=rayleigh)
    arms, pose, twist, qs, dqs, qe, dqe = _beam_state(beam, rng)
    P = beam.modal_matrix
    S = [ref.PLANAR_BASIS] * 2
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True)) - float(dqe @ beam.damping @ dqe)
    for nodal, (a, b) in ((False, (qe, dqe)), (True, (P @ qe, P @ dqe))):
        out = ref.closed_chain_accelerations(
            arms, qs, dqs, taus, beam, pose, twist, a, b, PLANAR_GRASPS, S, GRAVITY_Y, nodal=nodal
        )
        rate = ref.energy_rate(arms, qs, dqs, beam, pose, twist, a, b, GRAVITY_Y, out, nodal=nodal)
        print(f"beam ({'nodal' if nodal else 'modal'}), Rayleigh {rayleigh}: dE/dt − power = {rate - power:.2e} W")
        assert abs(rate - power) < 1e-9 * max(1.0, abs(power))


BEAM_GRASPS_3D = [
    _se3(_rot([0, 1, 0], np.pi / 2), [-0.3, 0.0, 0.0]),
    _se3(_rot([1, 0, 0], np.pi) @ _rot([0, 1, 0], np.pi / 2), [0.3, 0.0, 0.0]),
]


def test_spatial_beam_on_ur5_pair_nodal_matches_modal_and_conserves_energy():
    """Spatial beam (6 DOF per node, 6 mean-axis conditions) welded to two UR5s: nodal == all modes; energy."""
    rng = np.random.default_rng(31)
    beam = paper_beam(n_elements=3, planar=False)
    qe, dqe = _modal_state(beam, rng)
    arms, qs, dqs, taus, _, pose, twist, grasps = _ur5_scene(rng, beam, BEAM_GRASPS_3D, qe, dqe)
    P = beam.modal_matrix
    S = [np.eye(6)] * 2
    results = {}
    for nodal, (a, b) in ((False, (qe, dqe)), (True, (P @ qe, P @ dqe))):
        res = ref.closure_residuals(arms, qs, dqs, beam, pose, twist, a, b, grasps, S, "spatial", nodal)
        assert res["max_position"] < 1e-12 and res["max_velocity"] < 1e-12
        out = ref.closed_chain_accelerations(
            arms, qs, dqs, taus, beam, pose, twist, a, b, grasps, S, GRAVITY_Z, "spatial", nodal
        )
        assert out["kkt_residual"] < 1e-13
        rate = ref.energy_rate(arms, qs, dqs, beam, pose, twist, a, b, GRAVITY_Z, out, nodal=nodal)
        power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True))
        print(f"spatial beam ({'nodal' if nodal else 'modal'}): dE/dt − Σ τ·q̇ = {rate - power:.2e} W")
        assert abs(rate - power) < 1e-9 * max(1.0, abs(power))
        results[nodal] = out
    m, n = results[False], results[True]
    err_rigid = _rel(np.concatenate([n["dtwist6"], *n["ddq"]]), np.concatenate([m["dtwist6"], *m["ddq"]]))
    err_elastic = _rel(n["ddqe_modal"], m["ddqe"])
    print(f"spatial beam nodal vs all {len(qe)} modes: rigid/arms {err_rigid:.2e}, elastic {err_elastic:.2e}")
    assert err_rigid < 1e-9 and err_elastic < 1e-9


# --------------------------------------------------------------------- with coopdyn.objects itself


@pytest.mark.parametrize(
    "damping", [{}, {"rayleigh": (2.0, 1e-5)}, {"damping_ratio": 0.02}], ids=["undamped", "rayleigh", "ratio"]
)
def test_coopdyn_beam_nodal_mean_axes_matches_all_modes(damping):
    """coopdyn's BeamObject with every elastic mode retained: modal reference == nodal (mean-axis) reference."""
    beam = paper_beam(n_elements=6, **damping)
    rng = np.random.default_rng(41)
    arms, pose, twist, qs, dqs, qe, dqe = _beam_state(beam, rng)
    P = beam.modal_matrix
    S = [ref.PLANAR_BASIS] * 2
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    common = (arms, qs, dqs, taus, beam, pose, twist)
    modal = ref.closed_chain_accelerations(*common, qe, dqe, PLANAR_GRASPS, S, GRAVITY_Y)
    nodal = ref.closed_chain_accelerations(*common, P @ qe, P @ dqe, PLANAR_GRASPS, S, GRAVITY_Y, nodal=True)
    a = np.concatenate([modal["dtwist6"], *modal["ddq"], *modal["wrenches"]])
    b = np.concatenate([nodal["dtwist6"], *nodal["ddq"], *nodal["wrenches"]])
    err_rigid, err_elastic = _rel(b, a), _rel(nodal["ddqe_modal"], modal["ddqe"])
    print(f"coopdyn beam ({damping}) nodal vs all {len(qe)} modes: rigid {err_rigid:.2e}, elastic {err_elastic:.2e}")
    assert err_rigid < 1e-9 and err_elastic < 1e-9


def test_coopdyn_beam_truncated_modes_energy_balance():
    """coopdyn's default modal beam (4 modes, 20 elements), undamped: dE/dt = Σ τ·q̇ with the reference."""
    beam = paper_beam(n_elements=20, n_modes=4)
    rng = np.random.default_rng(42)
    arms, pose, twist, qs, dqs, qe, dqe = _beam_state(beam, rng)
    S = [ref.PLANAR_BASIS] * 2
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    out = ref.closed_chain_accelerations(arms, qs, dqs, taus, beam, pose, twist, qe, dqe, PLANAR_GRASPS, S, GRAVITY_Y)
    rate = ref.energy_rate(arms, qs, dqs, beam, pose, twist, qe, dqe, GRAVITY_Y, out)
    power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True))
    print(f"coopdyn beam, {beam.n_modes} modes: dE/dt − Σ τ·q̇ = {rate - power:.2e} W")
    assert abs(rate - power) < 1e-9 * max(1.0, abs(power))


def test_coopdyn_articulated_energy_balance():
    """Two rigid halves joined by a planar elastic joint (coopdyn's ArticulatedObject), undamped."""
    from coopdyn.objects import ArticulatedObject, RigidObject

    half = dict(mass=1.0, size=(0.3, 0.05, 0.02))
    part1 = RigidObject(**half, pose=_se3(t=[-0.15, 0, 0]))
    part2 = RigidObject(**half, pose=_se3(t=[0.15, 0, 0]))
    obj = ArticulatedObject(part1, part2, np.eye(4), np.diag([2e4, 2e4, 40.0]), planar=True)
    rng = np.random.default_rng(43)
    qe, dqe = 1e-3 * rng.standard_normal(3), 1e-2 * rng.standard_normal(3)
    arms = planar_arms()
    pose, twist, qs, dqs = planar_state(arms, PLANAR_GRASPS, [0.6, 0.7], 0.03, rng.standard_normal(3), obj, qe, dqe)
    S = [ref.PLANAR_BASIS] * 2
    res = ref.closure_residuals(arms, qs, dqs, obj, pose, twist, qe, dqe, PLANAR_GRASPS, S)
    assert res["max_position"] < 1e-12 and res["max_velocity"] < 1e-12
    taus = [30.0 * rng.standard_normal(3) for _ in arms]
    out = ref.closed_chain_accelerations(arms, qs, dqs, taus, obj, pose, twist, qe, dqe, PLANAR_GRASPS, S, GRAVITY_Y)
    assert out["kkt_residual"] < 1e-13
    rate = ref.energy_rate(arms, qs, dqs, obj, pose, twist, qe, dqe, GRAVITY_Y, out)
    power = sum(float(t @ dq) for t, dq in zip(taus, dqs, strict=True))
    print(f"coopdyn articulated: dE/dt − Σ τ·q̇ = {rate - power:.2e} W")
    assert abs(rate - power) < 1e-9 * max(1.0, abs(power))


def test_coopdyn_rigid_object_matches_stand_in():
    """coopdyn's RigidObject (one mass point) gives the same reference solution as the stand-in box."""
    from coopdyn.objects import RigidObject

    rng = np.random.default_rng(44)
    arms, qs, dqs, taus, box, pose, twist, grasps = _ur5_scene(rng)
    obj = RigidObject(box.mass, com=box.com, inertia=box.inertia)
    S = [np.eye(6)] * 2
    common = (arms, qs, dqs, taus)
    tail = (pose, twist, [], [], grasps, S, GRAVITY_Z, "spatial")
    a = ref.closed_chain_accelerations(*common, box, *tail)
    b = ref.closed_chain_accelerations(*common, obj, *tail)
    assert _rel(np.concatenate([b["dtwist6"], *b["ddq"]]), np.concatenate([a["dtwist6"], *a["ddq"]])) < 1e-13
