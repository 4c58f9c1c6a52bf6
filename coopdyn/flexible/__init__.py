"""FE-lite for the flexible object (paper §II): beam elements, assembly, free-free modes, sections.

Never imports ``coopdyn.coupling`` or ``coopdyn.system`` (data flows one way).
"""

from coopdyn.flexible.assembly import BeamFE, assemble_beam, quadrature_points, rigid_body_modes
from coopdyn.flexible.elements import (
    N_GAUSS,
    element_mass,
    element_stiffness,
    gauss_points,
    hermite,
    shape_functions,
)
from coopdyn.flexible.modes import free_free_modes, modal_damping, rayleigh_damping
from coopdyn.flexible.sections import (
    Section,
    circle,
    explicit,
    load_mesh,
    mesh_axis_frame,
    rectangle,
    rectangle_torsion_constant,
    slice_mesh,
    tube,
)

__all__ = [
    "N_GAUSS",
    "BeamFE",
    "Section",
    "assemble_beam",
    "circle",
    "element_mass",
    "element_stiffness",
    "explicit",
    "free_free_modes",
    "gauss_points",
    "hermite",
    "load_mesh",
    "mesh_axis_frame",
    "modal_damping",
    "quadrature_points",
    "rayleigh_damping",
    "rectangle",
    "rectangle_torsion_constant",
    "rigid_body_modes",
    "shape_functions",
    "slice_mesh",
    "tube",
]
