"""Cross-sections of a beam: area, second moments, torsion constant, and the outline used for containment.

Local section axes: the beam axis is x; y and z span the section. Naming follows the usual frame-element
convention:

- ``Iy = ∫ z² dA`` governs bending in the x–z plane (deflection w, rotation θy = −w'),
- ``Iz = ∫ y² dA`` governs bending in the x–y plane (deflection v, rotation θz = v'),
- ``Ip = Iy + Iz`` is the polar moment (rotary inertia of torsion), ``J`` the Saint-Venant torsion constant.

Also: :func:`mesh_axis_frame` and :func:`slice_mesh` cut a watertight trimesh along its principal (long)
axis to get the sections of a non-uniform beam.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import trimesh
from trimesh.path.polygons import second_moments

from coopdyn.errors import ModelError


def check_positive(name: str, value: float) -> float:
    """``float(value)`` if it is finite and > 0, else a :class:`ModelError` naming ``name`` and the value."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{name} must be a positive number, got {value!r}") from None
    if not math.isfinite(x) or x <= 0.0:
        raise ModelError(f"{name} must be finite and > 0, got {value!r}")
    return x


@dataclass(frozen=True)
class Section:
    """Properties of one cross-section (SI units, section axes y, z, origin at the centroid).

    ``kind`` and ``dims`` describe the outline for :meth:`contains`: ``"rectangle"`` (width_y, height_z),
    ``"circle"`` (d,), ``"tube"`` (d_out, d_in), ``"explicit"`` (equivalent rectangle with the same A, Iy, Iz),
    ``"mesh"`` (bounding box of the sliced polygon: y_min, y_max, z_min, z_max).
    """

    area: float
    Iy: float
    Iz: float
    J: float
    kind: str = "explicit"
    dims: tuple[float, ...] = field(default=())

    @property
    def Ip(self) -> float:
        """Polar second moment ``Iy + Iz`` (m⁴): rotary inertia of torsion per unit ρ and length."""
        return self.Iy + self.Iz

    def contains(self, y: float, z: float, tol: float = 1e-9) -> bool:
        """Whether the point (y, z) of the section plane (section axes, metres) lies in the section."""
        if self.kind in ("rectangle", "explicit"):
            wy, hz = self.dims if self.kind == "rectangle" else _equivalent_rectangle(self)
            return abs(y) <= wy / 2 + tol and abs(z) <= hz / 2 + tol
        if self.kind in ("circle", "tube"):
            r = math.hypot(y, z)
            r_in = self.dims[1] / 2 if self.kind == "tube" else 0.0
            return r_in - tol <= r <= self.dims[0] / 2 + tol
        y0, y1, z0, z1 = self.dims  # "mesh": bounding box (the mesh itself is the exact test)
        return y0 - tol <= y <= y1 + tol and z0 - tol <= z <= z1 + tol


def _equivalent_rectangle(section: Section) -> tuple[float, float]:
    """(width_y, height_z) of the rectangle with the same A, Iy and Iz as ``section``."""
    return math.sqrt(12 * section.Iz / section.area), math.sqrt(12 * section.Iy / section.area)


def rectangle_torsion_constant(a: float, b: float, terms: int = 50) -> float:
    """Saint-Venant torsion constant of a solid a × b rectangle (m⁴), by the classical series.

    ``J = a b³/3 [1 − (192/π⁵)(b/a) Σ_{n odd} tanh(nπa/(2b))/n⁵]`` with a ≥ b (Timoshenko & Goodier);
    50 terms are far beyond double precision.
    """
    a, b = max(a, b), min(a, b)
    n = np.arange(1, 2 * terms, 2, dtype=float)
    series = np.sum(np.tanh(n * np.pi * a / (2 * b)) / n**5)
    return a * b**3 / 3 * (1 - 192 / np.pi**5 * (b / a) * series)


def rectangle(width_y: float, height_z: float) -> Section:
    """Solid rectangle ``width_y`` (along section y) × ``height_z`` (along section z), metres.

    The paper's beam: 5 mm in the plane (y) × 20 mm out of plane (z): ``rectangle(0.005, 0.02)``,
    ``Iz = 0.02·0.005³/12``.
    """
    wy = check_positive("width_y", width_y)
    hz = check_positive("height_z", height_z)
    return Section(
        area=wy * hz,
        Iy=wy * hz**3 / 12,
        Iz=hz * wy**3 / 12,
        J=rectangle_torsion_constant(wy, hz),
        kind="rectangle",
        dims=(wy, hz),
    )


def circle(d: float) -> Section:
    """Solid circle of diameter ``d`` (m); ``J = Ip = π d⁴/32``."""
    d = check_positive("d", d)
    i = math.pi * d**4 / 64
    return Section(area=math.pi * d**2 / 4, Iy=i, Iz=i, J=2 * i, kind="circle", dims=(d,))


def tube(d_out: float, d_in: float) -> Section:
    """Circular tube, outer/inner diameters (m), ``0 <= d_in < d_out``; ``J = Ip`` (exact for a tube)."""
    d_out = check_positive("d_out", d_out)
    try:
        d_in_f = float(d_in)
    except (TypeError, ValueError):
        raise ModelError(f"d_in must be a number, got {d_in!r}") from None
    if not math.isfinite(d_in_f) or d_in_f < 0 or d_in_f >= d_out:
        raise ModelError(f"d_in must satisfy 0 <= d_in < d_out = {d_out}, got {d_in!r}")
    i = math.pi * (d_out**4 - d_in_f**4) / 64
    area = math.pi * (d_out**2 - d_in_f**2) / 4
    return Section(area=area, Iy=i, Iz=i, J=2 * i, kind="tube", dims=(d_out, d_in_f))


def explicit(area: float, Iy: float, Iz: float, J: float) -> Section:
    """A section given by its properties (m², m⁴); its outline is the equivalent rectangle."""
    return Section(
        area=check_positive("area", area),
        Iy=check_positive("Iy", Iy),
        Iz=check_positive("Iz", Iz),
        J=check_positive("J", J),
        kind="explicit",
    )


# ----------------------------------------------------------------------------------------------- meshes


def load_mesh(path) -> trimesh.Trimesh:
    """Read a watertight, non-empty triangle mesh, or raise :class:`ModelError` naming the file."""
    from pathlib import Path

    p = Path(path)
    if not p.is_file():
        raise ModelError(f"mesh file not found: {str(p)!r}")
    try:
        mesh = trimesh.load(p, force="mesh")
    except Exception as exc:  # trimesh raises many types for unreadable files
        raise ModelError(f"cannot read mesh {str(p)!r}: {exc}") from exc
    return check_mesh(mesh, name=str(p))


def check_mesh(mesh, name: str = "mesh") -> trimesh.Trimesh:
    """``mesh`` if it is a non-empty watertight ``trimesh.Trimesh`` with positive volume, else ModelError."""
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ModelError(f"mesh {name!r} is empty (no triangles)")
    if not mesh.is_watertight:
        raise ModelError(f"mesh {name!r} is not watertight; its volume and inertia are undefined")
    if not mesh.volume > 0:
        raise ModelError(f"mesh {name!r} has non-positive volume {mesh.volume!r} (inverted normals?)")
    return mesh


def mesh_axis_frame(mesh: trimesh.Trimesh) -> tuple[np.ndarray, np.ndarray]:
    """Principal frame of a mesh: (origin (3,) = centre of mass, axes (3, 3) columns x, y, z), mesh coords.

    x is the principal inertia axis of least moment (the long axis). y is the remaining principal axis most
    aligned with the mesh's own y, z = x × y; signs are chosen to be closest to the mesh axes, so a mesh already
    aligned with its principal axes keeps its axes.
    """
    comps = np.asarray(mesh.principal_inertia_components, dtype=float)
    vecs = np.asarray(mesh.principal_inertia_vectors, dtype=float)  # rows
    order = np.argsort(comps)
    x = vecs[order[0]]
    x = x * np.sign(x[np.argmax(np.abs(x))])
    rest = vecs[order[1:]]
    y = rest[np.argmax(np.abs(rest[:, 1]))]
    y = y - x * (x @ y)
    y /= np.linalg.norm(y)
    if y[1] < 0:
        y = -y
    z = np.cross(x, y)
    return np.asarray(mesh.center_mass, dtype=float), np.column_stack([x, y, z])


def slice_mesh(mesh: trimesh.Trimesh, origin: np.ndarray, axes: np.ndarray, stations: np.ndarray) -> list:
    """Sections of ``mesh`` cut by the planes ``x = s`` of the frame (origin, axes) for each s in ``stations``.

    Each cut is a planar polygon set (``mesh.section`` → ``Path3D.to_2D`` in section coordinates (y, z));
    area and second moments about the section centroid (``trimesh.path.polygons.second_moments``) are summed
    over its polygons. The product moment Iyz is not kept (the frame is principal for the whole body; a warning
    is issued when a section's principal axes deviate noticeably).

    Torsion constant: Saint-Venant's estimate ``J ≈ A⁴ / (4π² Ip)``. It is exact for a solid circle or
    ellipse, ~2 % high for a 4:1 solid rectangle, ~8 % high for a square, and wrong for thin-walled sections
    (tubes, open profiles); give an explicit section where torsion matters.

    Returns a list of :class:`Section` (kind ``"mesh"``, dims = bounding box of the cut in (y, z)).
    """
    to_2d = np.eye(4)
    rot = np.vstack([axes[:, 1], axes[:, 2], axes[:, 0]])  # mesh coords -> (y, z, x)
    out = []
    for s in np.asarray(stations, dtype=float):
        point = origin + s * axes[:, 0]
        cut = mesh.section(plane_normal=axes[:, 0], plane_origin=point)
        if cut is None:
            raise ModelError(f"mesh slice at axis coordinate s={s:.6g} m is empty (the body is not a bar?)")
        to_2d[:3, :3] = rot
        to_2d[:3, 3] = -rot @ point
        planar, _ = cut.to_2D(to_2D=to_2d, check=False)
        polys = planar.polygons_full
        if len(polys) == 0:
            raise ModelError(f"mesh slice at axis coordinate s={s:.6g} m has no closed polygon")
        area = sum(p.area for p in polys)
        cy = sum(p.area * p.centroid.x for p in polys) / area
        cz = sum(p.area * p.centroid.y for p in polys) / area
        # second moments about the origin of the section plane, then shifted to the centroid
        mom = np.sum([second_moments(p) for p in polys], axis=0)  # [∫z², ∫y², ∫yz]
        iy = mom[0] - area * cz**2
        iz = mom[1] - area * cy**2
        iyz = mom[2] - area * cy * cz
        if abs(iyz) > 1e-3 * math.sqrt(iy * iz):
            warnings.warn(
                f"section at s={s:.6g} m: product moment Iyz={iyz:.3g} m⁴ ignored (principal axes differ)",
                stacklevel=2,
            )
        j = area**4 / (4 * math.pi**2 * (iy + iz))
        bounds = planar.bounds
        dims = (bounds[0][0], bounds[1][0], bounds[0][1], bounds[1][1])
        out.append(Section(area=area, Iy=iy, Iz=iz, J=j, kind="mesh", dims=tuple(float(d) for d in dims)))
    return out
