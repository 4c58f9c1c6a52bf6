"""Objects (coopdyn.objects): mass points, eq. (8) from one shared implementation, checked independently."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
import trimesh

from coopdyn.errors import ModelError, StateError
from coopdyn.flexible import sections
from coopdyn.objects import ArticulatedObject, BeamObject, MassPoints, ModalBody, RigidObject, box_inertia, skew

E, RHO, L = 70e9, 2700.0, 0.6
SEC = sections.rectangle(0.005, 0.02)  # paper beam: 5 mm in the plane (y), 20 mm out of plane (z)
RNG = np.random.default_rng(7)


def random_rotation(rng=RNG) -> np.ndarray:
    return scipy.linalg.expm(skew(rng.normal(size=3)))


def rot_z(a: float) -> np.ndarray:
    return np.array([[np.cos(a), -np.sin(a), 0], [np.sin(a), np.cos(a), 0], [0, 0, 1.0]])


@pytest.fixture(scope="module")
def beam3d() -> BeamObject:
    frame = np.eye(4)
    frame[:3, :3] = random_rotation(np.random.default_rng(1))
    frame[:3, 3] = [0.05, -0.02, 0.03]  # off-centre axis frame: com != 0, general orientation
    return BeamObject(L, E, RHO, SEC, n_elements=10, n_modes=8, frame=frame, damping_ratio=0.02)


@pytest.fixture(scope="module")
def beam_planar() -> BeamObject:
    return BeamObject(L, E, RHO, SEC, n_elements=20, n_modes=22, planar=True, damping_ratio=0.01)


def paper_articulated(planar=True, joint_pose=None) -> ArticulatedObject:
    parts = []
    for x in (-0.15, 0.15):
        pose = np.eye(4)
        pose[0, 3] = x
        parts.append(RigidObject(1.0, size=(0.3, 0.05, 0.02), pose=pose))
    k = np.diag([2e4, 2e4, 50.0]) if planar else np.diag([2e4, 2e4, 3e4, 40.0, 60.0, 50.0])
    joint = np.eye(4) if joint_pose is None else joint_pose
    return ArticulatedObject(parts[0], parts[1], joint, k, 1e-3 * k, planar=planar)


# ------------------------------------------------------------------------------- the plain per-point sum


def per_point_newton_euler(pts: MassPoints, R, w, q, dq, g, K, D):
    """Eq. (8) summed point by point exactly as derived (the reference for the invariant form)."""
    n = q.size
    k = len(pts.mass)
    rho = pts.position + pts.phi_d @ q
    r = rho @ R.T
    RPd = np.einsum("ab,kbn->kan", R, pts.phi_d)
    RPr = np.einsum("ab,kbn->kan", R, pts.phi_r)
    J = np.zeros((k, 3, 6 + n))
    J[:, :, :3] = np.eye(3)
    J[:, :, 3:6] = -np.array([skew(x) for x in r])
    J[:, :, 6:] = RPd
    drift = np.cross(w, np.cross(w, r)) + 2 * np.cross(w, RPd @ dq)
    M = np.einsum("k,kai,kaj->ij", pts.mass, J, J)
    c = np.einsum("k,kai,ka->i", pts.mass, J, drift)
    Ik = np.einsum("ab,kbc,dc->kad", R, pts.inertia, R)
    Jr = np.zeros((k, 3, 6 + n))
    Jr[:, :, 3:6] = np.eye(3)
    Jr[:, :, 6:] = RPr
    M += np.einsum("kai,kab,kbj->ij", Jr, Ik, Jr)
    wk = w + RPr @ dq
    c[3:6] += np.cross(w, np.einsum("kab,kb->ka", Ik, wk)).sum(axis=0)
    c -= M[:, :3] @ g
    c[6:] += K @ q + D @ dq
    return M, c


def random_state(n, scale_q=1e-3, rng=RNG):
    return random_rotation(rng), rng.normal(size=3), scale_q * rng.normal(size=n), rng.normal(size=n)


def test_invariant_form_equals_plain_per_point_sum(beam3d, beam_planar):
    objects = [
        beam3d,
        beam_planar,
        paper_articulated(False, _joint_pose()),
        RigidObject(2.0, (0.1, 0, 0.2), np.diag([1, 2, 2.5])),
    ]
    for obj in objects:
        for _ in range(3):
            R, w, q, dq = random_state(obj.n_modes, scale_q=0.05)
            g = RNG.normal(size=3)
            M, c = obj.newton_euler(R, w, q, dq, g)
            M_ref, c_ref = per_point_newton_euler(obj.mass_points, R, w, q, dq, g, obj.stiffness, obj.damping)
            assert np.allclose(M, M.T, rtol=0, atol=1e-14 * np.abs(M).max())
            assert np.max(np.abs(M - M_ref)) <= 1e-12 * np.abs(M_ref).max()
            assert np.max(np.abs(c - c_ref)) <= 1e-11 * np.abs(c_ref).max()


def _joint_pose():
    T = np.eye(4)
    T[:3, :3] = random_rotation(np.random.default_rng(3))
    T[:3, 3] = [0.01, 0.005, 0.0]
    return T


def test_newton_euler_rejects_bad_shapes(beam3d):
    with pytest.raises(StateError, match="qe"):
        beam3d.newton_euler(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(8), np.zeros(3))
    with pytest.raises(StateError, match="rotation"):
        beam3d.newton_euler(np.eye(4), np.zeros(3), np.zeros(8), np.zeros(8), np.zeros(3))


# ----------------------------------------------------------------------------------------- beam: masses


def test_mass_points_reproduce_the_fe_mass_matrix_exactly(beam3d, beam_planar):
    for beam in (beam3d, beam_planar):
        pts = beam.mass_points
        assert len(pts.mass) == beam.n_elements * 4
        mee = np.einsum("k,kan,kal->nl", pts.mass, pts.phi_d, pts.phi_d) + np.einsum(
            "kan,kab,kbl->nl", pts.phi_r, pts.inertia, pts.phi_r
        )
        assert np.max(np.abs(mee - np.eye(beam.n_modes))) < 1e-12
        nodal = beam.nodal_mass_points()
        m_nodal = np.einsum("k,kan,kal->nl", nodal.mass, nodal.phi_d, nodal.phi_d) + np.einsum(
            "kan,kab,kbl->nl", nodal.phi_r, nodal.inertia, nodal.phi_r
        )
        assert np.max(np.abs(m_nodal - beam.fe.M)) < 1e-12 * np.abs(beam.fe.M).max()
        # modal = nodal @ modal_matrix
        assert np.allclose(pts.phi_d, nodal.phi_d @ beam.modal_matrix, rtol=0, atol=1e-13)


def test_rigid_body_terms_of_a_uniform_beam_are_analytic():
    frame = np.eye(4)
    frame[:3, :3] = random_rotation(np.random.default_rng(5))
    frame[:3, 3] = c = np.array([0.1, -0.2, 0.05])
    for fr in (np.eye(4), frame):
        beam = BeamObject(L, E, RHO, SEC, n_elements=7, n_modes=3, frame=fr)
        M, _ = beam.newton_euler(np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
        m = RHO * SEC.area * L
        Rf, o = fr[:3, :3], fr[:3, 3]
        i_local = np.diag([RHO * SEC.Ip * L, m * L**2 / 12 + RHO * SEC.Iy * L, m * L**2 / 12 + RHO * SEC.Iz * L])
        i_p = Rf @ i_local @ Rf.T + m * (o @ o * np.eye(3) - np.outer(o, o))  # parallel axes
        assert abs(M[0, 0] / m - 1) < 1e-12 and abs(beam.mass / m - 1) < 1e-12
        assert np.max(np.abs(M[3:6, :3] - m * skew(o))) < 1e-12 * m * max(np.linalg.norm(o), L)
        assert np.max(np.abs(M[3:6, 3:6] - i_p)) < 1e-12 * np.abs(i_p).max()
        assert np.allclose(beam.com, o, rtol=0, atol=1e-14)
    del c


def test_generic_frequencies_equal_the_fe_modal_frequencies(beam3d, beam_planar):
    for beam in (beam3d, beam_planar):
        f_fe = np.sqrt(beam.omega2) / (2 * np.pi)
        assert np.max(np.abs(beam.frequencies_hz / f_fe - 1)) < 1e-10
    assert np.isclose(beam_planar.frequencies_hz[0], 72.683, rtol=1e-4)  # paper beam: 72.68 Hz first mode


def test_elastic_modes_are_orthogonal_to_rigid_motions(beam3d):
    M, _ = beam3d.newton_euler(np.eye(3), np.zeros(3), np.zeros(8), np.zeros(8), np.zeros(3))
    assert np.max(np.abs(M[:6, 6:])) < 1e-12 * np.sqrt(beam3d.mass)
    Rm = beam3d.fe.rigid_modes
    assert np.max(np.abs(Rm.T @ beam3d.fe.M @ beam3d.modal_matrix)) < 1e-12


# -------------------------------------------------------------------------------------- beam: kinematics


def test_shape_functions_at_any_material_point_reproduce_cubic_fields():
    beam = BeamObject(L, E, RHO, SEC, n_elements=5, n_modes=4)
    x = beam.fe.nodes[:, 0]
    cv, cw, ca, ct = RNG.normal(size=(4, 4))
    v, dv = np.polyval(cv, x), np.polyval(np.polyder(cv), x)
    w, dw = np.polyval(cw, x), np.polyval(np.polyder(cw), x)
    U = np.zeros((len(x), 6))
    U[:, 0] = np.polyval(ca[:2], x)  # linear axial and twist fields are exact for the linear functions
    U[:, 1], U[:, 5] = v, dv
    U[:, 2], U[:, 4] = w, -dw
    U[:, 3] = np.polyval(ct[:2], x)
    U = U.ravel()
    for s in (-0.3, -0.2345, 0.0, 0.111, 0.3):
        for yz in ((0.0, 0.0), (0.002, -0.008)):
            p = np.array([s, *yz])
            u = beam.nodal_displacement(p) @ U
            theta = np.array([np.polyval(ct[:2], s), -np.polyval(np.polyder(cw), s), np.polyval(np.polyder(cv), s)])
            axis_u = np.array([np.polyval(ca[:2], s), np.polyval(cv, s), np.polyval(cw, s)])
            assert np.allclose(u[3:], theta, atol=1e-12)
            assert np.allclose(u[:3], axis_u + np.cross(theta, [0.0, *yz]), atol=1e-12)  # rigid section
            assert np.allclose(beam.modes_at(p), beam.nodal_displacement(p) @ beam.modal_matrix)
            assert np.allclose(beam.displacement(p, np.arange(4.0)), beam.modes_at(p) @ np.arange(4.0))
    # at a node, Φ(i) is the modal matrix's rows of that node
    assert np.allclose(beam.modes_at(beam.fe.nodes[2]), beam.modal_matrix[12:18])


def test_points_outside_the_beam_are_rejected(beam_planar):
    for p in ((0.31, 0, 0), (0.0, 0.003, 0.0), (0.0, 0.0, 0.0101)):
        with pytest.raises(ModelError, match=r"outside the beam"):
            beam_planar.modes_at(p)
        assert not beam_planar.contains(p)
    assert beam_planar.contains((0.3, 0.0025, 0.01)) and beam_planar.contains((-0.3, 0, 0))


def test_static_compliance_converges_to_the_fe_value(beam_planar):
    """Compliance at the grasp point with N modes → E (EᵀKE)⁻¹ Eᵀ, E a basis of the M-orthogonal complement."""
    beam = BeamObject(L, E, RHO, SEC, n_elements=20, n_modes=60, planar=True)
    fe = beam.fe
    P = beam.nodal_displacement([0.3, 0.0, 0.0])[[0, 1, 5]]  # ux, uy, θz at the grasp
    Ebasis = scipy.linalg.null_space(fe.rigid_modes.T @ fe.M)
    C_full = P @ Ebasis @ np.linalg.solve(Ebasis.T @ fe.K @ Ebasis, Ebasis.T @ P.T)
    phi = beam.modes_at([0.3, 0.0, 0.0])[[0, 1, 5]]
    errors = []
    for n in (1, 2, 5, 10, 22, 40, 60):
        C_n = phi[:, :n] @ np.diag(1 / beam.omega2[:n]) @ phi[:, :n].T
        errors.append(np.abs(np.diag(C_n) / np.diag(C_full) - 1))
    errors = np.array(errors)  # rows: N; columns: ux, uy, θz
    # measured uy: 0.16, 0.050, 6.5e-3, 1.0e-3, 1.4e-4, 2.9e-5; θz: 0.54 ... 0.028 (~1/N); ux: 1 until the
    # first axial mode (N > 10), 0.17 at 22, 0.052 at 40
    assert np.all(np.diff(errors, axis=0) <= 1e-12), errors
    assert errors[3, 1] < 2e-3 and errors[4, 1] < 2e-4 and errors[5, 2] < 0.03
    assert np.all(errors[-1] < 1e-9), errors[-1]  # all 60 modes: the full FE compliance
    # the paper beam's 22 modes: transverse grasp compliance within 0.02 %
    t = beam_planar.modes_at([0.3, 0.0, 0.0])[1]
    assert abs(t @ (t / beam_planar.omega2) / C_full[1, 1] - 1) < 2e-4


# ------------------------------------------------------------------------------------- velocity terms


def test_spinning_undeformed_beam_gives_centrifugal_force(beam3d):
    R = random_rotation()
    w = np.array([3.0, -5.0, 7.0])
    z = np.zeros(8)
    M, c = beam3d.newton_euler(R, w, z, z, np.zeros(3))
    r_com = R @ beam3d.com
    assert np.linalg.norm(beam3d.com) > 0.04
    f_ref = beam3d.mass * np.cross(w, np.cross(w, r_com))
    assert np.allclose(c[:3], f_ref, rtol=1e-12, atol=1e-13 * np.linalg.norm(f_ref))
    assert np.allclose(c[3:6], np.cross(w, M[3:6, 3:6] @ w), rtol=1e-12)


def test_kinetic_energy_equals_the_fe_nodal_velocity_energy(beam3d, beam_planar):
    """q_e = 0: nodal velocity field = rigid field about p + Φ q̇ (body axes): ½ Vᵀ M_FE V = ½ νᵀ M ν."""
    for beam in (beam3d, beam_planar):
        n = beam.n_modes
        for _ in range(3):
            if beam.planar:
                R = rot_z(RNG.normal())
                v, w = np.r_[RNG.normal(size=2), 0.0], np.r_[0.0, 0.0, RNG.normal()]
                rigid_b = np.r_[(R.T @ v)[:2], (R.T @ w)[2]]
            else:
                R, v, w = random_rotation(), RNG.normal(size=3), RNG.normal(size=3)
                rigid_b = np.r_[R.T @ v, R.T @ w]
            dq = RNG.normal(size=n)
            V = beam.fe.rigid_modes @ rigid_b + beam.modal_matrix @ dq
            t_fe = 0.5 * V @ beam.fe.M @ V
            M, _ = beam.newton_euler(R, w, np.zeros(n), dq, np.zeros(3))
            nu = np.r_[v, w, dq]
            assert np.isclose(0.5 * nu @ M @ nu, t_fe, rtol=1e-12)


class _NodalBody(ModalBody):
    """A beam described by its nodal mass points (N = ndof): what tests/reference.py integrates."""

    def __init__(self, beam):
        self.mass_points = beam.nodal_mass_points()
        self.stiffness = beam.fe.K
        self.damping = np.zeros_like(beam.fe.K)
        self.planar = beam.planar


def test_modal_model_is_the_projection_of_the_nodal_model(beam3d):
    """For deformed states too: M_modal = Tᵀ M_nodal T and c_modal = Tᵀ c_nodal, T = blockdiag(I6, Φ)."""
    nodal = _NodalBody(beam3d)
    Phi = beam3d.modal_matrix
    T = scipy.linalg.block_diag(np.eye(6), Phi)
    for _ in range(3):
        R, w, q, dq = random_state(8, scale_q=0.05)
        g = RNG.normal(size=3)
        M, c = beam3d.newton_euler(R, w, q, dq, g)
        Mn, cn = nodal.newton_euler(R, w, Phi @ q, Phi @ dq, g)
        assert np.max(np.abs(M - T.T @ Mn @ T)) < 1e-10 * np.abs(M).max()
        c_n = T.T @ cn
        c_n[6:] += -Phi.T @ beam3d.fe.K @ Phi @ q + beam3d.stiffness @ q + beam3d.damping @ dq
        assert np.max(np.abs(c - c_n)) < 1e-9 * np.abs(c).max()
        # kinetic energy for a deformed state, against the direct sum over points (independent code)
        pts = beam3d.mass_points
        r = (pts.position + pts.phi_d @ q) @ R.T
        v = RNG.normal(size=3)
        vel = v + np.cross(w, r) + np.einsum("ab,kbn,n->ka", R, pts.phi_d, dq)
        wk = R.T @ w + pts.phi_r @ dq
        t_ref = 0.5 * pts.mass @ np.sum(vel**2, axis=1) + 0.5 * np.einsum("ka,kab,kb->", wk, pts.inertia, wk)
        nu = np.r_[v, w, dq]
        assert np.isclose(0.5 * nu @ M @ nu, t_ref, rtol=1e-12)


def test_power_balance_of_the_velocity_terms(beam3d, beam_planar):
    """νᵀ c_velocity = ½ νᵀ Ṁ ν, with Ṁ by central differences along the motion (R(t), q_e(t))."""
    art = paper_articulated(False, _joint_pose())
    for obj in (beam3d, beam_planar, art):
        n = obj.n_modes
        R, w, q, dq = random_state(n, scale_q=0.05)
        v = RNG.normal(size=3)
        M0, c = obj.newton_euler(R, w, q, dq, np.zeros(3))
        c_vel = c.copy()
        c_vel[6:] -= obj.stiffness @ q + obj.damping @ dq
        h = 1e-5
        Mp, _ = obj.newton_euler(scipy.linalg.expm(skew(w) * h) @ R, w, q + h * dq, dq, np.zeros(3))
        Mm, _ = obj.newton_euler(scipy.linalg.expm(-skew(w) * h) @ R, w, q - h * dq, dq, np.zeros(3))
        nu = np.r_[v, w, dq]
        lhs, rhs = nu @ c_vel, 0.5 * nu @ ((Mp - Mm) / (2 * h)) @ nu
        assert abs(lhs - rhs) < 1e-7 * (abs(rhs) + 1e-3 * nu @ M0 @ nu), (lhs, rhs)


# ----------------------------------------------------------------------------------------------- rigid


def test_rigid_object_equals_pinocchio_free_flyer_rnea():
    inertia = np.array([[0.04, 0.003, -0.002], [0.003, 0.05, 0.001], [-0.002, 0.001, 0.03]])
    com = np.array([0.1, -0.05, 0.02])
    body = RigidObject(2.0, com=com, inertia=inertia)
    model = pin.Model()
    jid = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "free")
    model.appendBodyToJoint(jid, pin.Inertia(2.0, com, inertia), pin.SE3.Identity())
    g = np.array([0.3, -9.81, 0.5])
    model.gravity = pin.Motion(g, np.zeros(3))
    data = model.createData()
    for _ in range(4):
        R, p = random_rotation(), RNG.normal(size=3)
        v, w, dv, dw = RNG.normal(size=(4, 3))
        q = pin.SE3ToXYZQUAT(pin.SE3(R, p))
        vb = np.r_[R.T @ v, R.T @ w]  # free-flyer velocity: LOCAL frame
        ab = np.r_[R.T @ dv - np.cross(R.T @ w, R.T @ v), R.T @ dw]  # d/dt of vb
        tau = pin.rnea(model, data, q, vb, ab)  # body wrench at p's origin, local axes
        wrench_world = np.r_[R @ tau[:3], R @ tau[3:]]
        M, c = body.newton_euler(R, w, np.zeros(0), np.zeros(0), g)
        assert np.allclose(M @ np.r_[dv, dw] + c, wrench_world, rtol=1e-12, atol=1e-12)
    assert body.frequencies_hz.shape == (0,) and body.modes_at(com).shape == (6, 0)


def test_rigid_object_from_mesh_equals_the_analytic_box(tmp_path):
    extents = np.array([0.3, 0.05, 0.02])
    mesh = trimesh.creation.box(extents=extents)
    mesh.apply_translation([0.01, 0.02, -0.03])
    path = tmp_path / "box.stl"
    mesh.export(path)
    m = 2700.0 * extents.prod()
    for source, rtol in ((mesh, 1e-12), (path, 1e-6)):  # STL stores float32 vertices
        body = RigidObject.from_mesh(source, 2700.0)
        assert np.isclose(body.mass, m, rtol=rtol)
        assert np.allclose(body.com, [0.01, 0.02, -0.03], rtol=0, atol=rtol * 0.1)
        assert np.allclose(body.inertia, box_inertia(m, extents), rtol=rtol, atol=rtol * 1e-4)
    assert body.contains([0.16, 0.02, -0.03]) and not body.contains([0.17, 0.02, -0.03])
    box = RigidObject(2.0, size=(0.3, 0.05, 0.02))
    assert np.allclose(box.inertia, box_inertia(2.0, (0.3, 0.05, 0.02)))
    assert box.contains((0.15, 0.025, 0.01)) and not box.contains((0.1501, 0, 0))
    with pytest.raises(ModelError, match="outside"):
        box.modes_at((0.2, 0, 0))


def test_beam_from_box_mesh_matches_the_rectangular_beam():
    box = trimesh.creation.box(extents=(0.6, 0.005, 0.02))
    from_mesh = BeamObject.from_mesh(box, E, RHO, n_elements=20, n_modes=3)
    analytic = BeamObject(L, E, RHO, SEC, n_elements=20, n_modes=3)
    rel = from_mesh.frequencies_hz / analytic.frequencies_hz - 1
    assert np.all(np.abs(rel) < 1e-2) and np.all(np.abs(rel) < 1e-9), rel  # sections are exact for a box
    assert np.isclose(from_mesh.length, L) and np.allclose(from_mesh.area, SEC.area)
    assert from_mesh.contains((0.3, 0.0025, 0.01)) and not from_mesh.contains((0.0, 0.003, 0.0))
    # torsion: J from Saint-Venant's estimate, +1.8 % on J -> +0.9 % on the torsion frequency
    tors_mesh = BeamObject.from_mesh(box, E, RHO, n_elements=20, n_modes=8)
    tors = BeamObject(L, E, RHO, SEC, n_elements=20, n_modes=8)
    ratio = tors_mesh.frequencies_hz[7] / tors.frequencies_hz[7] - 1
    assert 0.005 < ratio < 0.012, ratio
    with pytest.raises(ModelError, match="disagrees"):
        BeamObject.from_mesh(box, E, RHO, length=0.5)


def test_non_uniform_beam_from_a_stepped_mesh():
    thick = trimesh.creation.box(extents=(0.3, 0.01, 0.02))
    thick.apply_translation([-0.15, 0, 0])
    thin = trimesh.creation.box(extents=(0.3, 0.005, 0.02))
    thin.apply_translation([0.15, 0, 0])
    mesh = trimesh.boolean.union([thick, thin]) if trimesh.boolean.engines_available else None
    if mesh is None:
        pytest.skip("no boolean engine")
    beam = BeamObject.from_mesh(mesh, E, RHO, n_elements=10, n_modes=3)
    area = np.asarray(beam.area)
    assert area.shape == (10,)
    assert np.allclose(np.sort(area), np.r_[[0.005 * 0.02] * 5, [0.01 * 0.02] * 5], rtol=1e-9)
    assert np.isclose(beam.mass, mesh.volume * RHO, rtol=1e-9)
    assert np.allclose(beam.com, 0, atol=1e-12)  # frame p at the mesh's centre of mass


# ----------------------------------------------------------------------------------------- articulated


def test_articulated_frequencies_and_kinematics():
    art = paper_articulated()
    # independent: two free planar bodies (x, y, θ each) with the joint spring on their relative motion
    m, izz = 1.0, 1.0 / 12 * (0.3**2 + 0.05**2)
    c1, c2 = np.array([-0.15, 0.0]), np.array([0.15, 0.0])

    def joint_map(c):  # point at the joint (origin) of a body at c: (x + (−θ)(0 − c_y), y + θ (0 − c_x))
        return np.array([[1, 0, c[1]], [0, 1, -c[0]], [0, 0, 1.0]])

    B = np.hstack([-joint_map(c1), joint_map(c2)])
    K6 = B.T @ art.stiffness @ B
    M6 = np.diag([m, m, izz, m, m, izz])
    lam = scipy.linalg.eigh(K6, M6, eigvals_only=True)[3:]
    assert np.allclose(art.frequencies_hz, np.sqrt(lam) / (2 * np.pi), rtol=1e-10)
    assert np.isclose(np.sqrt(2e4 / 0.5) / (2 * np.pi), art.frequencies_hz, rtol=1e-10).any()  # 31.83 Hz axial
    # Φ of a part-2 point: the linearised motion of part 2 about the joint
    u = np.array([0.25, 0.02, 0.0])
    phi = art.modes_at(u)
    eps = 1e-7
    for i, (dx, dy, dth) in enumerate(np.eye(3) * eps):
        moved = np.array([dx, dy, 0]) + rot_z(dth) @ u
        assert np.allclose(phi[:3, i], (moved - u) / eps, atol=1e-6)
        assert np.allclose(phi[3:, i], [0, 0, dth / eps])
    assert np.allclose(art.modes_at((-0.25, 0.0, 0.0)), 0.0)
    with pytest.raises(ModelError, match="both parts"):
        art.modes_at((0.0, 0.0, 0.0))
    assert np.allclose(art.modes_at((0.0, 0.0, 0.0), part=1), 0)
    assert np.allclose(art.modes_at((0.0, 0.0, 0.0), part=2)[:3, :2], np.eye(3)[:, :2])
    with pytest.raises(ModelError, match="outside"):
        art.modes_at((0.31, 0.0, 0.0))
    assert art.mass == 2.0 and np.allclose(art.com, 0) and art.n_modes == 3


def test_spatial_articulated_joint_axes():
    T = _joint_pose()
    art = paper_articulated(False, T)
    u = np.array([0.2, 0.01, 0.005])
    phi = art.modes_at(u)
    Rj, o = T[:3, :3], T[:3, 3]
    for i in range(6):
        d, th = np.eye(6)[i, :3] * 1e-7, np.eye(6)[i, 3:] * 1e-7
        moved = o + Rj @ d + scipy.linalg.expm(skew(Rj @ th)) @ (u - o)
        assert np.allclose(phi[:3, i], (moved - u) / 1e-7, atol=1e-6)
        assert np.allclose(phi[3:, i], Rj @ th / 1e-7)
    assert art.frequencies_hz.shape == (6,) and np.all(art.frequencies_hz > 0)


# -------------------------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"E": 0.0}, r"E .*0\.0"),
        ({"E": -1.0}, r"E .*-1\.0"),
        ({"E": float("nan")}, r"E .*nan"),
        ({"rho": 0.0}, r"rho .*0\.0"),
        ({"rho": float("inf")}, r"rho .*inf"),
        ({"length": -0.6}, r"length .*-0\.6"),
        ({"n_elements": 0}, r"n_elements .*0"),
        ({"n_modes": 1000, "planar": True}, r"n_modes=1000 .*maximum n_modes=60"),
        ({"G": -3.0}, r"G .*-3\.0"),
        ({"nu": 0.7}, r"nu .*0\.7"),
        ({"section": None}, r"section is required"),
        ({"damping_ratio": -0.1}, r"damping_ratio .*-0\.1"),
    ],
)
def test_bad_beam_parameters(kwargs, match):
    args = {"length": L, "E": E, "rho": RHO, "section": SEC, "n_modes": 3} | kwargs
    with pytest.raises(ModelError, match=match):
        BeamObject(**args)


def test_bad_rigid_and_articulated_inputs(tmp_path):
    with pytest.raises(ModelError, match=r"mass .*-1"):
        RigidObject(-1.0, inertia=np.eye(3))
    with pytest.raises(ModelError, match="inertia must be symmetric"):
        RigidObject(1.0, inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]])
    with pytest.raises(ModelError, match="inertia is required"):
        RigidObject(1.0)
    with pytest.raises(ModelError, match=r"size\[1\] .*0"):
        RigidObject(1.0, size=(0.1, 0.0, 0.1))
    with pytest.raises(ModelError, match=r"not found: .*missing\.stl"):
        RigidObject.from_mesh(tmp_path / "missing.stl", 1000.0)
    (tmp_path / "empty.stl").write_bytes(b"")
    with pytest.raises(ModelError, match=r"empty\.stl.*empty"):
        RigidObject.from_mesh(tmp_path / "empty.stl", 1000.0)
    open_box = trimesh.creation.box(extents=(1, 1, 1))
    open_box.update_faces(np.arange(len(open_box.faces) - 1))
    open_box.export(tmp_path / "open.stl")
    with pytest.raises(ModelError, match=r"open\.stl.*not watertight"):
        RigidObject.from_mesh(tmp_path / "open.stl", 1000.0)
    with pytest.raises(ModelError, match=r"open\.stl.*not watertight"):
        BeamObject.from_mesh(tmp_path / "open.stl", E, RHO)
    with pytest.raises(ModelError, match=r"density .*0"):
        RigidObject.from_mesh(trimesh.creation.box(), 0.0)
    part = RigidObject(1.0, size=(0.3, 0.05, 0.02))
    with pytest.raises(ModelError, match="stiffness must be a finite 3x3"):
        ArticulatedObject(part, part, np.eye(4), np.eye(6), planar=True)
    with pytest.raises(ModelError, match="stiffness must be positive semi-definite"):
        ArticulatedObject(part, part, np.eye(4), -np.eye(3), planar=True)
    tilted = np.eye(4)
    tilted[:3, :3] = random_rotation()
    with pytest.raises(ModelError, match="joint_pose must keep z"):
        ArticulatedObject(part, part, tilted, np.eye(3), planar=True)
    with pytest.raises(ModelError, match="joint_pose is not a rigid transform"):
        ArticulatedObject(part, part, 2 * np.eye(4), np.eye(3), planar=True)
