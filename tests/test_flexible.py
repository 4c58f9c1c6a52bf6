"""FE-lite (coopdyn.flexible): element matrices, free-free modes against analytic beams, sections, mesh slicing."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.optimize
import trimesh

from coopdyn.errors import ModelError
from coopdyn.flexible import (
    assemble_beam,
    element_mass,
    element_stiffness,
    free_free_modes,
    gauss_points,
    modal_damping,
    rayleigh_damping,
    sections,
    shape_functions,
)
from coopdyn.objects import BeamObject

E, RHO, L = 70e9, 2700.0, 0.6
G = E / (2 * 1.33)
BETA_L = np.array([4.730040745, 7.853204624, 10.99560784])  # free-free Euler–Bernoulli roots


# ---------------------------------------------------------------------------------------------- textbook


def textbook_element(length, area, Iy, Iz, J, e=E, g=G, rho=RHO):
    """Closed-form 12×12 stiffness and consistent mass (with rotary inertia) of the Hermite frame element.

    Przemieniecki, *Theory of Matrix Structural Analysis*, §5.6 and §11.5; DOF [u, v, w, θx, θy, θz] × 2.
    """
    Lh = length
    K = np.zeros((12, 12))
    M = np.zeros((12, 12))
    bar = np.array([[1.0, -1.0], [-1.0, 1.0]])
    cons = np.array([[2.0, 1.0], [1.0, 2.0]])
    K[np.ix_([0, 6], [0, 6])] = e * area / Lh * bar
    K[np.ix_([3, 9], [3, 9])] = g * J / Lh * bar
    M[np.ix_([0, 6], [0, 6])] = rho * area * Lh / 6 * cons
    M[np.ix_([3, 9], [3, 9])] = rho * (Iy + Iz) * Lh / 6 * cons
    kb = np.array(
        [
            [12, 6 * Lh, -12, 6 * Lh],
            [6 * Lh, 4 * Lh**2, -6 * Lh, 2 * Lh**2],
            [-12, -6 * Lh, 12, -6 * Lh],
            [6 * Lh, 2 * Lh**2, -6 * Lh, 4 * Lh**2],
        ]
    )
    mb = np.array(
        [
            [156, 22 * Lh, 54, -13 * Lh],
            [22 * Lh, 4 * Lh**2, 13 * Lh, -3 * Lh**2],
            [54, 13 * Lh, 156, -22 * Lh],
            [-13 * Lh, -3 * Lh**2, -22 * Lh, 4 * Lh**2],
        ]
    )
    mr = np.array(
        [
            [36, 3 * Lh, -36, 3 * Lh],
            [3 * Lh, 4 * Lh**2, -3 * Lh, -(Lh**2)],
            [-36, -3 * Lh, 36, -3 * Lh],
            [3 * Lh, -(Lh**2), -3 * Lh, 4 * Lh**2],
        ]
    )
    S = np.diag([1.0, -1.0, 1.0, -1.0])  # x–z plane: θy = −w'
    v, w = [1, 5, 7, 11], [2, 4, 8, 10]
    K[np.ix_(v, v)] = e * Iz / Lh**3 * kb
    K[np.ix_(w, w)] = e * Iy / Lh**3 * S @ kb @ S
    M[np.ix_(v, v)] = rho * area * Lh / 420 * mb + rho * Iz / (30 * Lh) * mr
    M[np.ix_(w, w)] = rho * area * Lh / 420 * S @ mb @ S + rho * Iy / (30 * Lh) * S @ mr @ S
    return K, M


def test_element_matrices_equal_the_textbook_closed_form():
    sec = sections.rectangle(0.005, 0.02)
    for length in (0.03, 0.7):
        K_ref, M_ref = textbook_element(length, sec.area, sec.Iy, sec.Iz, sec.J)
        K = element_stiffness(length, E, G, sec.area, sec.Iy, sec.Iz, sec.J)
        M = element_mass(length, RHO, sec.area, sec.Iy, sec.Iz)
        assert np.max(np.abs(K - K_ref)) <= 1e-12 * np.max(np.abs(K_ref))
        assert np.max(np.abs(M - M_ref)) <= 1e-12 * np.max(np.abs(M_ref))
    # 3 Gauss points do not integrate the cubic x cubic products exactly: the test can fail
    M3 = element_mass(0.7, RHO, sec.area, sec.Iy, sec.Iz, n_gauss=3)
    assert np.max(np.abs(M3 - M_ref)) > 1e-6 * np.max(np.abs(M_ref))


def test_shape_functions_interpolate_nodes_and_slopes():
    length = 0.3
    Nd, Nr = shape_functions(np.array([0.0, 1.0]), length)
    eye = np.eye(12)
    assert np.allclose(Nd[0], eye[0:3]) and np.allclose(Nr[0], eye[3:6])
    assert np.allclose(Nd[1], eye[6:9]) and np.allclose(Nr[1], eye[9:12])
    # θz = dv/ds and θy = −dw/ds everywhere (finite difference along the element)
    rng = np.random.default_rng(0)
    d = rng.normal(size=12)
    xi, h = 0.37, 1e-6
    Np, _ = shape_functions(np.array([xi + h]), length)
    Nm, _ = shape_functions(np.array([xi - h]), length)
    _, N0 = shape_functions(np.array([xi]), length)
    slope = (Np[0] - Nm[0]) @ d / (2 * h * length)
    assert np.isclose(N0[0, 2] @ d, slope[1], rtol=1e-7)
    assert np.isclose(N0[0, 1] @ d, -slope[2], rtol=1e-7)
    xg, wg = gauss_points()
    assert np.isclose(wg.sum(), 1.0) and np.all((xg > 0) & (xg < 1))


# ------------------------------------------------------------------------------------------- analytic beams


def rayleigh_beam_roots(EI, rhoA, rhoI, length, guesses):
    """Exact free-free frequencies (rad/s) of a uniform Rayleigh beam (rotary inertia, no shear), near guesses.

    ``EI w'''' − ρI ω² ... : EI λ⁴ + ρI ω² λ² − ρA ω² = 0``; free ends ``w'' = 0`` and ``EI w''' + ρI ω² w' = 0``;
    symmetric (cosh, cos) and antisymmetric (sinh, sin) modes about the centre.
    """
    h = length / 2

    def det(omega, sym):
        w2 = omega**2
        disc = np.sqrt((rhoI * w2) ** 2 + 4 * EI * rhoA * w2)
        a = np.sqrt((-rhoI * w2 + disc) / (2 * EI))
        b = np.sqrt((rhoI * w2 + disc) / (2 * EI))
        if sym:  # w = A cosh(ax) + B cos(bx)
            d1 = [a * np.sinh(a * h), -b * np.sin(b * h)]
            d2 = [a**2 * np.cosh(a * h), -(b**2) * np.cos(b * h)]
            d3 = [a**3 * np.sinh(a * h), b**3 * np.sin(b * h)]
        else:  # w = A sinh(ax) + B sin(bx)
            d1 = [a * np.cosh(a * h), b * np.cos(b * h)]
            d2 = [a**2 * np.sinh(a * h), -(b**2) * np.sin(b * h)]
            d3 = [a**3 * np.cosh(a * h), -(b**3) * np.cos(b * h)]
        row2 = [EI * d3[i] + rhoI * w2 * d1[i] for i in range(2)]
        m = np.array([d2, row2])
        return np.linalg.det(m / np.abs(m).max(axis=1, keepdims=True))

    roots = []
    for i, g in enumerate(guesses):
        sym = i % 2 == 0  # free-free modes alternate symmetric / antisymmetric
        roots.append(scipy.optimize.brentq(det, 0.97 * g, 1.03 * g, args=(sym,), xtol=1e-14 * g, rtol=1e-15))
    return np.array(roots)


def bending_frequencies(beam: BeamObject) -> np.ndarray:
    return beam.frequencies_hz * 2 * np.pi


def test_planar_bending_matches_euler_bernoulli_and_rayleigh_beams():
    """Paper beam (5 mm in plane): FE vs Euler–Bernoulli βL (0.1 %) and vs the exact Rayleigh beam."""
    sec = sections.rectangle(0.005, 0.02)
    EI, rhoA, rhoI = E * sec.Iz, RHO * sec.area, RHO * sec.Iz
    omega_eb = BETA_L**2 * np.sqrt(EI / (rhoA * L**4))
    omega_ray = rayleigh_beam_roots(EI, rhoA, rhoI, L, omega_eb)
    # the physical rotary-inertia shift of this slender beam: 0.014 %, 0.031 %, 0.054 %
    shift = omega_ray / omega_eb - 1
    assert np.all((shift < 0) & (shift > -6e-4))
    errors = {}
    for n in (5, 10, 20, 40):
        beam = BeamObject(L, E, RHO, sec, n_elements=n, n_modes=3, planar=True)
        omega = bending_frequencies(beam)
        errors[n] = omega / omega_ray - 1
        if n == 20:
            assert np.all(np.abs(omega / omega_eb - 1) < 1e-3), omega / omega_eb - 1
    # O(h^4): halving the element divides the error by ~16 (5 elements are pre-asymptotic for mode 3)
    for a, b in ((10, 20), (20, 40)):  # measured 15.6 15.3 14.8, then 15.9 15.8 15.7
        ratio = errors[a] / errors[b]
        assert np.all((ratio > 14) & (ratio < 17)), ratio
    # consistent mass: an upper bound; measured 2.2e-6, 1.6e-5, 6.2e-5 at 20 elements
    assert np.all(errors[20] > 0) and np.all(errors[20] < 1e-4), errors[20]


def test_convergence_rate_against_euler_bernoulli_for_a_slender_section():
    """A very slender section makes the Rayleigh correction negligible (1e-10): the error vs βL is the FE's."""
    sec = sections.explicit(area=1e-4, Iy=1e-14, Iz=1e-14, J=2e-14)  # r/L = 1.7e-5
    omega_eb = BETA_L**2 * np.sqrt(E * sec.Iz / (RHO * sec.area * L**4))
    err = {}
    # finer meshes hit round-off: K is conditioned like (L/r)²(L/h)² ~ 1e11 here
    for n in (4, 8, 16):
        beam = BeamObject(L, E, RHO, sec, n_elements=n, n_modes=3, planar=True)
        err[n] = bending_frequencies(beam) / omega_eb - 1
    ratio = err[8] / err[16]  # measured 16.6, 14.9, 14.2 (4 -> 8: 13.5, 10.7, 3.7: pre-asymptotic)
    assert np.all((ratio > 13.5) & (ratio < 17.5)), ratio
    assert np.all((err[16] > 0) & (err[16] < 2e-4)), err[16]


def _family(beam: BeamObject, split_bending: bool = True) -> list[str]:
    """Classify each mode by the DOF group carrying its kinetic energy: axial, torsion, bend_v, bend_w (or bend)."""
    M = beam.fe.M
    groups = {"axial": [0], "torsion": [3]}
    groups |= {"bend_v": [1, 5], "bend_w": [2, 4]} if split_bending else {"bend": [1, 2, 4, 5]}
    out = []
    for phi in beam.modal_matrix.T:
        share = {k: sum(phi[i::6] @ (M @ phi)[i::6] for i in dofs) for k, dofs in groups.items()}
        name = max(share, key=share.get)
        assert share[name] > 1 - 1e-9
        out.append(name)
    return out


def test_spatial_beam_all_families_against_analytic():
    """Both bending planes (θz = v', θy = −w'), axial and torsion of a spatial beam, 20 elements."""
    sec = sections.rectangle(0.005, 0.02)
    beam = BeamObject(L, E, RHO, sec, G=G, n_elements=20, n_modes=34)  # up to the second axial mode
    fam = np.array(_family(beam))
    omega = np.sqrt(beam.omega2)
    ray_v = rayleigh_beam_roots(
        E * sec.Iz, RHO * sec.area, RHO * sec.Iz, L, BETA_L**2 * np.sqrt(E * sec.Iz / (RHO * sec.area * L**4))
    )
    ray_w = rayleigh_beam_roots(
        E * sec.Iy, RHO * sec.area, RHO * sec.Iy, L, BETA_L**2 * np.sqrt(E * sec.Iy / (RHO * sec.area * L**4))
    )
    assert np.allclose(omega[fam == "bend_v"][:3], ray_v, rtol=1e-4)  # as the planar beam: 2e-6 .. 6e-5
    assert np.allclose(omega[fam == "bend_w"][:3], ray_w, rtol=1e-4)
    n = np.arange(1, 3)
    axial = n * np.pi / L * np.sqrt(E / RHO)
    torsion = n * np.pi / L * np.sqrt(G * sec.J / (RHO * sec.Ip))
    # linear elements with consistent mass: ω² is (nπh/L)²/12 high, ω (nπh/L)²/24 — 0.10 % and 0.41 % here
    expected = (n * np.pi / 20) ** 2 / 24
    for found, exact in ((omega[fam == "axial"][:2], axial), (omega[fam == "torsion"][:2], torsion)):
        rel = found / exact - 1
        assert np.all(np.abs(rel - expected) < 0.05 * expected), (rel, expected)


def test_axial_and_torsion_converge_at_second_order():
    sec = sections.circle(0.01)
    err = {}
    for n in (10, 20, 40):
        beam = BeamObject(L, E, RHO, sec, G=G, n_elements=n, max_frequency_hz=9000)
        fam = np.array(_family(beam, split_bending=False))  # circle: the two planes are degenerate
        omega = np.sqrt(beam.omega2)
        err[n] = (
            omega[fam == "axial"][0] / (np.pi / L * np.sqrt(E / RHO)) - 1,
            omega[fam == "torsion"][0] / (np.pi / L * np.sqrt(G * sec.J / (RHO * sec.Ip))) - 1,
        )
    for a, b in ((10, 20), (20, 40)):
        ratio = np.array(err[a]) / np.array(err[b])
        assert np.all((ratio > 3.9) & (ratio < 4.1)), ratio
    assert np.all(np.array(err[40]) < 6e-4)


# ------------------------------------------------------------------------------------------------- modes


def test_free_free_modes_normalised_orthogonal_and_rigid_modes_removed():
    sec = sections.rectangle(0.005, 0.02)
    for planar, n_rigid in ((False, 6), (True, 3)):
        fe = assemble_beam(np.linspace(-0.3, 0.3, 21), [sec] * 20, E, G, RHO, planar=planar)
        lam_all = np.linalg.eigvalsh(
            np.linalg.solve(np.linalg.cholesky(fe.M), np.linalg.solve(np.linalg.cholesky(fe.M), fe.K).T)
        )
        assert np.all(np.abs(np.sort(lam_all)[:n_rigid]) < 1e-6 * np.sort(lam_all)[n_rigid])
        omega2, Phi = free_free_modes(fe.K, fe.M, n_rigid, n_modes=10)
        assert np.allclose(Phi.T @ fe.M @ Phi, np.eye(10), atol=1e-12)
        assert np.allclose(Phi.T @ fe.K @ Phi, np.diag(omega2), rtol=0, atol=1e-9 * omega2.max())
        # orthogonal to rigid motions (the rigid modes are exact zero-energy fields of K)
        Rm = fe.rigid_modes
        assert np.max(np.abs(fe.K @ Rm)) < 1e-6 * np.max(np.abs(fe.K))
        ortho = (Rm.T @ fe.M @ Phi) / np.sqrt(np.diag(Rm.T @ fe.M @ Rm))[:, None]
        assert np.max(np.abs(ortho)) < 1e-9
        assert np.all(np.diff(omega2) >= 0) and omega2[0] > 0


def test_frequency_cutoff_and_n_modes_limits():
    sec = sections.rectangle(0.005, 0.02)
    fe = assemble_beam(np.linspace(-0.3, 0.3, 6), [sec] * 5, E, G, RHO, planar=True)
    omega2, _ = free_free_modes(fe.K, fe.M, 3, max_frequency_hz=500.0)
    f = np.sqrt(omega2) / (2 * np.pi)
    assert len(f) == 3 and np.all(f < 500)  # 72.7, 201, 396 Hz; the 4th is 655 Hz
    with pytest.raises(ModelError, match=r"n_modes=16.*maximum n_modes=15"):  # 6 nodes x 3 DOF - 3
        free_free_modes(fe.K, fe.M, 3, n_modes=16)
    with pytest.raises(ModelError, match="rigid-body modes"):
        K = fe.K.copy()
        K[0, 0] += 1e9  # grounds node 0: no longer free-free
        free_free_modes(K, fe.M, 3, n_modes=2)
    with pytest.raises(ModelError, match="max_frequency_hz"):
        free_free_modes(fe.K, fe.M, 3, max_frequency_hz=-1.0)


def test_damping_models():
    omega2 = np.array([4.0, 9.0])
    assert np.allclose(modal_damping(omega2, 0.1), np.diag([0.4, 0.6]))
    assert np.allclose(modal_damping(omega2, [0.1, 0.2]), np.diag([0.4, 1.2]))
    with pytest.raises(ModelError, match="damping_ratio"):
        modal_damping(omega2, -0.1)
    with pytest.raises(ModelError, match="damping_ratio"):
        modal_damping(omega2, [0.1, 0.2, 0.3])
    beam = BeamObject(L, E, RHO, sections.rectangle(0.005, 0.02), n_modes=3, planar=True, rayleigh=(2.0, 1e-5))
    assert np.allclose(beam.damping, np.diag(2.0 + 1e-5 * beam.omega2), rtol=1e-10)
    D = rayleigh_damping(2.0, 1e-5, beam.modal_matrix, beam.fe.M, beam.fe.K)
    assert np.allclose(D, beam.damping)
    with pytest.raises(ModelError, match="rayleigh beta"):
        rayleigh_damping(0.0, float("nan"), beam.modal_matrix, beam.fe.M, beam.fe.K)


# ----------------------------------------------------------------------------------------------- sections


def test_sections_analytic():
    r = sections.rectangle(0.005, 0.02)
    assert np.isclose(r.Iz, 0.02 * 0.005**3 / 12) and np.isclose(r.Iy, 0.005 * 0.02**3 / 12)
    # Roark's β in J = β a b³ (a/b = 1, 2, 4, 10): 0.1406, 0.229, 0.281, 0.312
    for ratio, beta in ((1, 0.1406), (2, 0.2287), (4, 0.2808), (10, 0.3123)):
        assert np.isclose(sections.rectangle_torsion_constant(ratio, 1.0), beta * ratio, rtol=1e-3)
    c = sections.circle(0.02)
    assert np.isclose(c.J, np.pi * 0.02**4 / 32) and np.isclose(c.Ip, c.J)
    t = sections.tube(0.02, 0.016)
    assert np.isclose(t.area, np.pi / 4 * (0.02**2 - 0.016**2)) and np.isclose(t.J, np.pi / 32 * (0.02**4 - 0.016**4))
    assert r.contains(0.0025, -0.01) and not r.contains(0.003, 0.0)
    assert t.contains(0.009, 0.0) and not t.contains(0.0, 0.0)
    for bad in (lambda: sections.rectangle(0.0, 0.02), lambda: sections.rectangle(0.01, float("inf"))):
        with pytest.raises(ModelError, match=r"width_y|height_z"):
            bad()
    with pytest.raises(ModelError, match=r"d_in.*0.03"):
        sections.tube(0.02, 0.03)
    with pytest.raises(ModelError, match=r"Iy.*-1"):
        sections.explicit(1e-4, -1.0, 1e-9, 1e-9)


def test_slicing_a_box_and_a_cylinder_mesh():
    box = trimesh.creation.box(extents=(0.6, 0.005, 0.02))
    origin, axes = sections.mesh_axis_frame(box)
    assert np.allclose(axes, np.eye(3)) and np.allclose(origin, 0)
    (sec,) = sections.slice_mesh(box, origin, axes, [0.1])
    ref = sections.rectangle(0.005, 0.02)
    assert np.isclose(sec.area, ref.area, rtol=1e-12)
    assert np.isclose(sec.Iy, ref.Iy, rtol=1e-12) and np.isclose(sec.Iz, ref.Iz, rtol=1e-12)
    assert 0.01 < sec.J / ref.J - 1 < 0.03  # Saint-Venant's estimate: +1.8 % for a 4:1 rectangle
    # a rotated, shifted cylinder: the frame follows the mesh, J ≈ A⁴/(4π² Ip) is exact for a circle
    cyl = trimesh.creation.cylinder(radius=0.01, height=0.5, sections=256)
    T = trimesh.transformations.rotation_matrix(0.7, [1, 1, 0])
    T[:3, 3] = [0.1, -0.2, 0.3]
    cyl.apply_transform(T)
    origin, axes = sections.mesh_axis_frame(cyl)
    assert np.isclose(abs(axes[:, 0] @ T[:3, 2]), 1.0)
    (sec,) = sections.slice_mesh(cyl, origin, axes, [0.05])
    ref = sections.circle(0.02)
    # the 256-gon's area and moments differ from the circle's by ~1e-4 (polygon), J likewise
    for name in ("area", "Iy", "Iz", "J"):
        assert np.isclose(getattr(sec, name), getattr(ref, name), rtol=5e-4), name
    with pytest.raises(ModelError, match="empty"):
        sections.slice_mesh(box, np.zeros(3), np.eye(3), [0.5])
