"""Assembly of a straight beam of frame elements, in the axes of the object frame p.

The beam axis is the x axis of its *axis frame* (rotation ``rotation`` (3, 3) and origin ``origin`` (3,) in p);
node j sits at ``origin + s_j · rotation[:, 0]`` with axis coordinates ``s_nodes`` (n_nodes,). Nodal DOF are
expressed in p axes, 6 per node ``[ux, uy, uz, θx, θy, θz]``; a planar beam keeps ``[ux, uy, θz]`` per node
(the x–y plane of p, which must contain the beam and its section's y axis).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coopdyn.flexible.elements import (
    N_GAUSS,
    PLANAR_DOF,
    element_mass,
    element_stiffness,
    gauss_points,
    shape_functions,
)
from coopdyn.flexible.sections import Section


@dataclass(frozen=True)
class BeamFE:
    """Finite-element model of a free beam (nodal DOF in p axes).

    Attributes: ``K``, ``M`` (ndof, ndof); ``rigid_modes`` (ndof, 6) — columns are the translations x, y, z
    and rotations about x, y, z **about p's origin** (planar: (ndof, 3), [x, y, θz]); ``nodes``
    (n_nodes, 3) positions in p; ``s_nodes`` (n_nodes,) axis coordinates; ``rotation``, ``origin`` the axis
    frame in p; ``dofs`` (ndof,) indices of the kept DOF among the 6 n_nodes spatial ones.
    """

    K: np.ndarray
    M: np.ndarray
    rigid_modes: np.ndarray
    nodes: np.ndarray
    s_nodes: np.ndarray
    rotation: np.ndarray
    origin: np.ndarray
    planar: bool
    dofs: np.ndarray

    @property
    def ndof(self) -> int:
        return self.K.shape[0]

    @property
    def n_elements(self) -> int:
        return len(self.s_nodes) - 1

    def element_of(self, s: float) -> tuple[int, float]:
        """(element index, ξ ∈ [0, 1]) of axis coordinate ``s`` (clipped to the beam's ends)."""
        e = int(np.clip(np.searchsorted(self.s_nodes, s, side="right") - 1, 0, self.n_elements - 1))
        s0, s1 = self.s_nodes[e], self.s_nodes[e + 1]
        return e, float(np.clip((s - s0) / (s1 - s0), 0.0, 1.0))

    def axis_interpolation(self, e: np.ndarray, xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Displacement and rotation (p axes) of axis points (element ``e`` (n,), ``xi`` (n,)) from nodal DOF.

        Returns (Nd (n, 3, ndof), Nr (n, 3, ndof)).
        """
        e = np.atleast_1d(e)
        xi = np.atleast_1d(xi)
        n = len(e)
        lengths = np.diff(self.s_nodes)
        Nd_full = np.zeros((n, 3, 6 * len(self.s_nodes)))
        Nr_full = np.zeros_like(Nd_full)
        T = _element_rotation(self.rotation)
        for i in range(n):  # few points (grasps, quadrature built once): a loop over them is not hot
            nd, nr = shape_functions(xi[i : i + 1], lengths[e[i]])
            cols = slice(6 * e[i], 6 * e[i] + 12)
            Nd_full[i, :, cols] = self.rotation @ nd[0] @ T
            Nr_full[i, :, cols] = self.rotation @ nr[0] @ T
        return Nd_full[:, :, self.dofs], Nr_full[:, :, self.dofs]


def _element_rotation(rotation: np.ndarray) -> np.ndarray:
    """Transformation (12, 12) from element DOF in p axes to local (axis-frame) axes."""
    return np.kron(np.eye(4), rotation.T)


def assemble_beam(
    s_nodes: np.ndarray,
    sections: list[Section],
    E: float,
    G: float,
    rho: float,
    rotation: np.ndarray | None = None,
    origin: np.ndarray | None = None,
    planar: bool = False,
    n_gauss: int = N_GAUSS,
) -> BeamFE:
    """Assemble K and M of a straight beam with one section per element (non-uniform beams allowed).

    ``s_nodes`` (n_elements + 1,) increasing axis coordinates; ``sections`` one per element; ``rotation``
    (3, 3) and ``origin`` (3,) the axis frame in p (default: p itself).
    """
    rotation = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float)
    origin = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
    s_nodes = np.asarray(s_nodes, dtype=float)
    n_nodes = len(s_nodes)
    ndof_full = 6 * n_nodes
    K = np.zeros((ndof_full, ndof_full))
    M = np.zeros((ndof_full, ndof_full))
    T = _element_rotation(rotation)
    for e, sec in enumerate(sections):
        length = s_nodes[e + 1] - s_nodes[e]
        ke = element_stiffness(length, E, G, sec.area, sec.Iy, sec.Iz, sec.J, n_gauss)
        me = element_mass(length, rho, sec.area, sec.Iy, sec.Iz, n_gauss)
        idx = slice(6 * e, 6 * e + 12)
        K[idx, idx] += T.T @ ke @ T
        M[idx, idx] += T.T @ me @ T
    nodes = origin + s_nodes[:, None] * rotation[:, 0]
    rigid = rigid_body_modes(nodes)
    if planar:
        dofs = (6 * np.arange(n_nodes)[:, None] + PLANAR_DOF).ravel()
        rigid = rigid[np.ix_(dofs, [0, 1, 5])]
    else:
        dofs = np.arange(ndof_full)
    K = K[np.ix_(dofs, dofs)]
    M = M[np.ix_(dofs, dofs)]
    return BeamFE(
        K=0.5 * (K + K.T),
        M=0.5 * (M + M.T),
        rigid_modes=rigid,
        nodes=nodes,
        s_nodes=s_nodes,
        rotation=np.array(rotation, dtype=float),
        origin=np.array(origin, dtype=float),
        planar=planar,
        dofs=dofs,
    )


def rigid_body_modes(nodes: np.ndarray) -> np.ndarray:
    """Nodal DOF (6 n_nodes, 6) of unit rigid motions about p's origin: [tx, ty, tz, rx, ry, rz].

    Node at x: translation ``t + θ × x``, rotation ``θ``.
    """
    n = len(nodes)
    R = np.zeros((n, 6, 6))
    R[:, :3, :3] = np.eye(3)
    R[:, 3:, 3:] = np.eye(3)
    x, y, z = nodes.T
    # θ × x = -x̂ θ: columns rx, ry, rz of the translation rows
    R[:, 0, 4], R[:, 0, 5] = z, -y
    R[:, 1, 3], R[:, 1, 5] = -z, x
    R[:, 2, 3], R[:, 2, 4] = y, -x
    return R.reshape(6 * n, 6)


def quadrature_points(fe: BeamFE, n_gauss: int = N_GAUSS) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Gauss points of every element: (element index (K,), ξ (K,), weight·length (K,)), K = n_el · n_gauss."""
    xi, w = gauss_points(n_gauss)
    lengths = np.diff(fe.s_nodes)
    e = np.repeat(np.arange(fe.n_elements), n_gauss)
    return e, np.tile(xi, fe.n_elements), (lengths[:, None] * w[None, :]).ravel()
