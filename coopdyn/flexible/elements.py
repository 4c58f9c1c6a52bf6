"""The 2-node 3D frame element: shape functions, Euler–Bernoulli stiffness, Rayleigh-beam consistent mass.

Element DOF (local axes, x along the element), 6 per node, node 1 then node 2::

    [ux, uy, uz, θx, θy, θz]

Interpolation along the element, ξ = s/ℓ ∈ [0, 1]:

- axial ux and torsion θx: linear (1 − ξ, ξ);
- bending in x–y: v = uy, cubic Hermite with θz = v';
- bending in x–z: w = uz, cubic Hermite with θy = −w'.

Stiffness: ``∫ EA ux'² + GJ θx'² + EIz v''² + EIy w''² ds``. Mass (Rayleigh beam): translational
``∫ ρA |u|² ds`` plus the sections' rotary inertia ``∫ ρ (Ip θx² + Iy θy² + Iz θz²) ds``. Both are built by
Gauss–Legendre quadrature of the shape functions (4 points integrate the cubic × cubic products exactly).
"""

from __future__ import annotations

import numpy as np

N_GAUSS = 4
"""Gauss points per element for the mass matrix and the mass points (exact for cubic × cubic)."""

PLANAR_DOF = np.array([0, 1, 5])
"""Within one node's 6 DOF, the in-plane ones of the x–y plane: [ux, uy, θz]."""


def gauss_points(n: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre points and weights on [0, 1]: (xi (n,), w (n,)), Σ w = 1."""
    x, w = np.polynomial.legendre.leggauss(n)
    return (x + 1) / 2, w / 2


def hermite(xi: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite functions [H1, H2, H3, H4] and their s-derivatives at ``xi`` (n,).

    ``f(s) = H1 f1 + H2 f1' + H3 f2 + H4 f2'``. Returns (H (n, 4), dH/ds (n, 4), d²H/ds² (n, 4)).
    """
    xi = np.asarray(xi, dtype=float)
    L = length
    h = np.stack(
        [1 - 3 * xi**2 + 2 * xi**3, L * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, L * (xi**3 - xi**2)], -1
    )
    dh = np.stack([(-6 * xi + 6 * xi**2) / L, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / L, 3 * xi**2 - 2 * xi], -1)
    ddh = np.stack([(-6 + 12 * xi) / L**2, (-4 + 6 * xi) / L, (6 - 12 * xi) / L**2, (6 * xi - 2) / L], -1)
    return h, dh, ddh


def shape_functions(xi: np.ndarray, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Displacement and rotation of the axis point at ``xi`` (n,) from the 12 element DOF (local axes).

    Returns (Nd (n, 3, 12), Nr (n, 3, 12)): ``[ux, uy, uz] = Nd @ d_e``, ``[θx, θy, θz] = Nr @ d_e``.
    """
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    h, dh, _ = hermite(xi, length)
    lin = np.stack([1 - xi, xi], -1)
    n = len(xi)
    Nd = np.zeros((n, 3, 12))
    Nr = np.zeros((n, 3, 12))
    a = [0, 6]  # ux / θx of nodes 1, 2 (offset 3 for θx)
    Nd[:, 0, a] = lin
    Nr[:, 0, [3, 9]] = lin
    # x–y plane: v = uy (DOF 1, 7), θz = v' (DOF 5, 11)
    vdof = [1, 5, 7, 11]
    Nd[:, 1, vdof] = h
    Nr[:, 2, vdof] = dh
    # x–z plane: w = uz (DOF 2, 8), θy = −w' (DOF 4, 10): w = H1 w1 − H2 θy1 + H3 w2 − H4 θy2
    wdof = [2, 4, 8, 10]
    sign = np.array([1.0, -1.0, 1.0, -1.0])
    Nd[:, 2, wdof] = h * sign
    Nr[:, 1, wdof] = -dh * sign
    return Nd, Nr


def strain_operator(xi: np.ndarray, length: float) -> np.ndarray:
    """Generalised strains [ux', θx', v'', w''] at ``xi`` (n,) from the 12 DOF: (n, 4, 12)."""
    xi = np.atleast_1d(np.asarray(xi, dtype=float))
    _, _, ddh = hermite(xi, length)
    B = np.zeros((len(xi), 4, 12))
    B[:, 0, [0, 6]] = [-1 / length, 1 / length]
    B[:, 1, [3, 9]] = [-1 / length, 1 / length]
    B[:, 2, [1, 5, 7, 11]] = ddh
    B[:, 3, [2, 4, 8, 10]] = ddh * np.array([1.0, -1.0, 1.0, -1.0])
    return B


def element_mass(length: float, rho: float, area: float, Iy: float, Iz: float, n_gauss: int = N_GAUSS) -> np.ndarray:
    """Consistent mass of a Rayleigh-beam element (12, 12), local axes, by Gauss quadrature.

    ``M = ∫ ρA Ndᵀ Nd + ρ Nrᵀ diag(Iy + Iz, Iy, Iz) Nr ds``.
    """
    xi, w = gauss_points(n_gauss)
    Nd, Nr = shape_functions(xi, length)
    ws = w * length
    rot = rho * np.array([Iy + Iz, Iy, Iz])
    return np.einsum("k,kai,kaj->ij", ws * rho * area, Nd, Nd) + np.einsum("k,a,kai,kaj->ij", ws, rot, Nr, Nr)


def element_stiffness(
    length: float, E: float, G: float, area: float, Iy: float, Iz: float, J: float, n_gauss: int = N_GAUSS
) -> np.ndarray:
    """Euler–Bernoulli stiffness of the element (12, 12), local axes, by Gauss quadrature of the strains."""
    xi, w = gauss_points(n_gauss)
    B = strain_operator(xi, length)
    D = np.array([E * area, G * J, E * Iz, E * Iy])
    return np.einsum("k,a,kai,kaj->ij", w * length, D, B, B)
