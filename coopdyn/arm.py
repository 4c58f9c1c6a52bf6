r"""One serial arm: the joint-space and operational-space terms of paper §III.A, eqs. (10)–(13).

An :class:`Arm` is one serial chain read from a URDF and computed by Pinocchio. For arm i, at the joint state
``(q, dq)`` (both ``(m,)``, ``m = nv``), :meth:`Arm.terms` gives

* ``A`` ``(m, m)`` — joint-space inertia (CRBA, symmetrised),
* ``c`` ``(m,)`` — Coriolis, centrifugal and gravity torques (``nonLinearEffects``),
* ``J`` ``(6, m)`` — Jacobian of the grasp-frame origin, ``V = J q̇ = [v; ω]`` in **world** axes (eq. (10)),
* ``drift`` ``(6,)`` — ``J̇ q̇``, the classical acceleration of the grasp-frame origin at ``q̈ = 0``, world axes,
* ``pose`` ``(4, 4)`` — world pose of the grasp frame.

The arm transmits a wrench of dimension ``c`` through the selection ``L`` ``(6, c)`` (paper eq. (18)); the
grasp-space quantities use ``J_L = Lᵀ J`` ``(c, m)``, ``J̇_L q̇ = Lᵀ J̇ q̇`` and ``F`` ``(c,)``, the components
``Lᵀ [f; n]`` of the wrench the arm applies to the object at the grasp-frame origin. The joint-space equation is

    A q̈ + c = Γ − J_Lᵀ F,        Γ = S τ,                                                  (12)

where ``S`` ``(m, a)`` injects the ``a`` actuated torques ``τ`` (passive joints have zero torque).
:func:`operational_terms` turns this into eq. (13), ``F = J̄ᵀ_a τ − A_x V̇ − c_x`` with ``V̇ = J_L q̈ + J̇_L q̇``:

* **square** ``J_L`` (``c = m``): eq. (11) verbatim,
  ``A_x = J_L⁻ᵀ A J_L⁻¹``, ``c_x = J_L⁻ᵀ c − A_x J̇_L q̇``, ``J̄ᵀ = J_L⁻ᵀ``;
* **wide** ``J_L`` (``c < m``, a redundant arm): ``J_L⁻ᵀ`` is replaced by the dynamically consistent generalised
  inverse transpose (Khatib), ``A_x = (J_L A⁻¹ J_Lᵀ)⁻¹``, ``J̄ᵀ = A_x J_L A⁻¹``,
  ``c_x = J̄ᵀ c − A_x J̇_L q̇``. Because ``J̄ᵀ J_Lᵀ = I_c`` and ``J̄ᵀ A = A_x J_L``, multiplying (12) by ``J̄ᵀ`` gives
  eq. (13) *exactly* for every ``q̈`` that satisfies (12); it is the grasp-space projection of (12), the
  ``m − c`` null-space (self-motion) equations being left out. In the square case both forms coincide.

In both cases ``J̄ᵀ_a`` ``(c, a)`` are the columns of ``J̄ᵀ`` of the actuated joints (eq. (13)).
A singular ``J_L`` raises :class:`~coopdyn.errors.KinematicsError` with its condition number; ``c > m`` (the grasp
constrains more directions than the arm has joints) is refused.

Frames. ``base`` is the world pose of the arm's root (the URDF root link). Pinocchio works in the root frame; every
output here is rotated to world axes: ``J = blockdiag(R_b, R_b) J_LWA``, the same for the drift, and
``pose = base @ oMf``. Gravity is given in world axes and stored in the root frame, ``model.gravity = R_bᵀ g``.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import pathlib
from collections.abc import Iterable, Sequence

import numpy as np
import pinocchio as pin
import scipy.linalg

from coopdyn.errors import ConfigError, DynamicsError, KinematicsError, ModelError, StateError

__all__ = ["Arm", "ArmTerms", "OperationalTerms", "operational_terms", "selection_matrix"]

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_ONE_DOF_JOINTS = {
    "JointModelRX": "revolute",
    "JointModelRY": "revolute",
    "JointModelRZ": "revolute",
    "JointModelRevoluteUnaligned": "revolute",
    "JointModelPX": "prismatic",
    "JointModelPY": "prismatic",
    "JointModelPZ": "prismatic",
    "JointModelPrismaticUnaligned": "prismatic",
}
_ORTHONORMAL_TOL = 1e-9  # on LᵀL − I and on RᵀR − I
_SELECTION_KINDS = ("weld", "planar", "point", "hinge")
_BACKTRACKING = tuple(0.5**k for k in range(30))  # line-search step fractions of the inverse kinematics
# LAPACK Cholesky for the inverse kinematics' small SPD steps (np.linalg.solve costs ~4 µs of checks).
_POSV = scipy.linalg.lapack.get_lapack_funcs("posv", (np.empty((1, 1)),))


# --------------------------------------------------------------------------------------------------------------
# Result types
# --------------------------------------------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class ArmTerms:
    """Joint-space terms of one arm at one state (paper eqs. (10)–(11)); arrays are read-only.

    Attributes:
        A: ``(m, m)`` joint-space inertia matrix, symmetric positive definite.
        c: ``(m,)`` Coriolis, centrifugal and gravity torques, ``A q̈ + c = Γ`` for the free arm.
        J: ``(6, m)`` Jacobian of the grasp-frame origin: ``[v; ω] = J q̇``, world axes.
        drift: ``(6,)`` ``J̇ q̇``: classical acceleration ``[a; α]`` of the grasp-frame origin at ``q̈ = 0``, world axes.
        pose: ``(4, 4)`` world pose of the grasp frame.
    """

    A: np.ndarray
    c: np.ndarray
    J: np.ndarray
    drift: np.ndarray
    pose: np.ndarray


@dataclasses.dataclass(frozen=True)
class OperationalTerms:
    """Grasp-space terms of one arm, for ``J_L = Lᵀ J`` (paper eqs. (11), (13)); arrays are read-only.

    Attributes:
        A_x: ``(c, c)`` operational-space inertia at the grasp point (symmetric).
        c_x: ``(c,)`` Coriolis, centrifugal and gravity wrench at the grasp point, ``J̄ᵀ c − A_x J̇_L q̇``.
        J_inv_T: ``(c, m)`` ``J̄ᵀ``: ``J_L⁻ᵀ`` if square, else the dynamically consistent ``A_x J_L A⁻¹``.
        J_a_inv_T: ``(c, a)`` columns of ``J_inv_T`` of the actuated joints (``J_a⁻ᵀ`` of eq. (13)).
        J_L: ``(c, m)`` ``Lᵀ J``, world axes.
        drift_L: ``(c,)`` ``Lᵀ J̇ q̇``, world axes.
    """

    A_x: np.ndarray
    c_x: np.ndarray
    J_inv_T: np.ndarray
    J_a_inv_T: np.ndarray
    J_L: np.ndarray
    drift_L: np.ndarray


def _read_only(*arrays: np.ndarray) -> None:
    for x in arrays:
        x.flags.writeable = False


def _pose_error(pose: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World pose error ``[p* − p; log3(R* Rᵀ)]`` (6,) of ``pose`` (4, 4) from ``target`` (4, 4), and ``R* Rᵀ``."""
    R_err = target[:3, :3] @ pose[:3, :3].T
    error = np.empty(6)
    error[:3] = target[:3, 3] - pose[:3, 3]
    error[3:] = pin.log3(R_err)
    return error, R_err


# --------------------------------------------------------------------------------------------------------------
# Selection matrices L_i (paper eq. (18))
# --------------------------------------------------------------------------------------------------------------


def selection_matrix(kind: str | np.ndarray, axis: Sequence[float] | None = None) -> np.ndarray:
    """Selection ``L`` ``(6, c)`` of the wrench / twist components an arm transmits to the object (eq. (18)).

    Columns are orthonormal directions of ``[v; ω]`` (world axes); ``Lᵀ V`` are the constrained velocity components
    and ``L F`` the wrench.

    Args:
        kind: ``"weld"`` (``I_6``, c = 6); ``"planar"`` (``vx, vy, ωz``: columns e1, e2, e6, c = 3); ``"point"``
            (the three translations, c = 3: a spherical grasp); ``"hinge"`` (three translations and the two
            rotations orthogonal to ``axis``, c = 5: a revolute grasp about ``axis``); or an explicit ``(6, c)``
            array with orthonormal columns, ``1 <= c <= 6``, returned as a float copy.
        axis: ``(3,)`` hinge axis in world axes (normalised here), only for ``"hinge"``.

    Raises:
        ConfigError: unknown kind, missing or misplaced axis, or an array that is not ``(6, c)`` with orthonormal
            columns.
    """
    if isinstance(kind, str):
        if axis is not None and kind != "hinge":
            raise ConfigError(f"selection {kind!r} takes no axis (got axis={axis!r}); only 'hinge' does")
        eye = np.eye(6)
        if kind == "weld":
            return eye
        if kind == "planar":
            return eye[:, [0, 1, 5]]
        if kind == "point":
            return eye[:, :3]
        if kind == "hinge":
            return _hinge_selection(axis)
        close = difflib.get_close_matches(kind, _SELECTION_KINDS, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(
            f"unknown selection kind {kind!r}{hint}; expected one of {', '.join(_SELECTION_KINDS)} "
            "or a (6, c) array with orthonormal columns"
        )
    if axis is not None:
        raise ConfigError(f"an explicit selection matrix takes no axis (got axis={axis!r})")
    return _check_selection(kind)


def _hinge_selection(axis: Sequence[float] | None) -> np.ndarray:
    if axis is None:
        raise ConfigError("selection 'hinge' needs axis=(x, y, z), the hinge axis in world axes")
    try:
        u = np.asarray(axis, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"hinge axis must be 3 numbers, got {axis!r}") from exc
    norm = np.linalg.norm(u) if u.shape == (3,) and np.all(np.isfinite(u)) else 0.0
    if not norm > 1e-12:
        raise ConfigError(f"hinge axis must be a finite, non-zero 3-vector, got {axis!r}")
    u = u / norm
    # Orthonormal complement of u: the last two left-singular vectors of u (3 x 1).
    basis = np.linalg.svd(u[:, None])[0]
    L = np.zeros((6, 5))
    L[:3, :3] = np.eye(3)
    L[3:, 3:] = basis[:, 1:]
    return L


def _check_selection(L: object) -> np.ndarray:
    try:
        L = np.array(L, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"selection matrix must be a (6, c) float array, got {L!r}") from exc
    if L.ndim != 2 or L.shape[0] != 6 or not 1 <= L.shape[1] <= 6:
        raise ConfigError(f"selection matrix must have shape (6, c) with 1 <= c <= 6, got shape {L.shape}")
    if not np.all(np.isfinite(L)):
        raise ConfigError(f"selection matrix has non-finite entries:\n{L}")
    gram_error = np.abs(L.T @ L - np.eye(L.shape[1])).max()
    if gram_error > _ORTHONORMAL_TOL:
        raise ConfigError(
            f"selection matrix columns must be orthonormal (max |LᵀL − I| = {gram_error:.2e} > "
            f"{_ORTHONORMAL_TOL:.0e}):\n{L}"
        )
    return L


def _as_selection(selection: str | np.ndarray) -> np.ndarray:
    return selection_matrix(selection) if isinstance(selection, str) else _check_selection(selection)


# --------------------------------------------------------------------------------------------------------------
# Operational-space terms (paper eqs. (11), (13))
# --------------------------------------------------------------------------------------------------------------


def operational_terms(
    terms: ArmTerms,
    selection: str | np.ndarray,
    actuated: Iterable[int],
    arm_name: str = "arm",
    max_condition: float = 1e9,
) -> OperationalTerms:
    """Grasp-space inertia, bias wrench and generalised inverse of ``J_L = Lᵀ J`` (eqs. (11), (13)).

    See the module docstring for the square (eq. (11)) and wide (dynamically consistent) formulas.

    Args:
        terms: joint-space terms of the arm at its current state (:meth:`Arm.terms`).
        selection: ``L`` ``(6, c)`` or a kind accepted by :func:`selection_matrix`.
        actuated: ``(a,)`` indices into v of the actuated joints (``Arm.actuated``).
        arm_name: used in error messages.
        max_condition: ``J_L`` with a larger 2-norm condition number is treated as singular.

    Returns:
        :class:`OperationalTerms`; all quantities in world axes, at the grasp-frame origin.

    Raises:
        KinematicsError: ``c > m`` (over-constrained grasp) or ``J_L`` singular (names the arm and the condition
            number).
        DynamicsError: ``A`` is singular (wide case).
        ConfigError: invalid selection or actuated indices.
    """
    L = _as_selection(selection)
    act = _check_actuated(actuated, terms.A.shape[0], arm_name)
    return _operational_terms(terms, L, act, arm_name, max_condition)


def _operational_terms(
    terms: ArmTerms, L: np.ndarray, act: np.ndarray, arm_name: str, max_condition: float = 1e9
) -> OperationalTerms:
    """:func:`operational_terms` for an already validated ``L`` ``(6, c)`` and ``act`` ``(a,)`` (the hot path).

    Square ``J_L``: one LU inverse, and the conditioning is bounded by the Frobenius norms,
    ``κ₂(J_L) <= ‖J_L‖_F ‖J_L⁻¹‖_F``; only when that bound exceeds ``max_condition`` (or the LU fails) is the exact
    2-norm condition number computed by SVD, so the decision is the exact ``κ₂ <= max_condition`` either way.
    """
    m = terms.A.shape[0]
    J_L = L.T @ terms.J  # (c, m)
    drift_L = L.T @ terms.drift  # J̇_L q̇, (c,)
    c_dim = J_L.shape[0]
    if c_dim > m:
        raise KinematicsError(
            f"arm {arm_name!r}: the grasp selects c = {c_dim} wrench components but the arm has only m = {m} "
            f"joints, so J_L = LᵀJ ({c_dim}x{m}) cannot be inverted (over-constrained grasp); use a selection "
            f"with at most {m} columns"
        )
    if c_dim == m:
        # eq. (11): A_x = J⁻ᵀ A J⁻¹.
        try:
            J_inv_T = np.linalg.inv(J_L.T)
            bound = math.sqrt(np.vdot(J_L, J_L) * np.vdot(J_inv_T, J_inv_T))  # >= κ₂(J_L)
        except np.linalg.LinAlgError:
            J_inv_T, bound = None, math.inf
        if not bound <= max_condition:
            _check_conditioning(J_L, arm_name, max_condition)
            if J_inv_T is None:  # pragma: no cover - an exactly singular LU has an infinite condition number
                raise KinematicsError(f"arm {arm_name!r}: J_L = LᵀJ ({c_dim}x{m}) is singular at this configuration")
        A_x = J_inv_T @ terms.A @ J_inv_T.T
    else:
        _check_conditioning(J_L, arm_name, max_condition)
        # Dynamically consistent: A_x = (J A⁻¹ Jᵀ)⁻¹, J̄ᵀ = A_x J A⁻¹.
        try:
            A_inv_Jt = np.linalg.solve(terms.A, J_L.T)  # A⁻¹ J_Lᵀ, (m, c)
        except np.linalg.LinAlgError as exc:
            raise DynamicsError(
                f"arm {arm_name!r}: the joint-space inertia A is singular "
                f"(eigenvalues {np.linalg.eigvalsh(terms.A)}); does every moving link have mass?"
            ) from exc
        A_x = np.linalg.inv(J_L @ A_inv_Jt)
        J_inv_T = A_x @ A_inv_Jt.T
    A_x = 0.5 * (A_x + A_x.T)
    c_x = J_inv_T @ terms.c - A_x @ drift_L  # eq. (11)
    J_a_inv_T = J_inv_T[:, act]  # eq. (13): actuated columns
    _read_only(A_x, c_x, J_inv_T, J_a_inv_T, J_L, drift_L)  # all fresh arrays
    return OperationalTerms(A_x=A_x, c_x=c_x, J_inv_T=J_inv_T, J_a_inv_T=J_a_inv_T, J_L=J_L, drift_L=drift_L)


def _check_conditioning(J_L: np.ndarray, arm_name: str, max_condition: float) -> None:
    """Raise :class:`KinematicsError` when the 2-norm condition number of ``J_L`` ``(c, m)`` exceeds the limit."""
    sv = np.linalg.svd(J_L, compute_uv=False)
    cond = sv[0] / sv[-1] if sv[-1] > 0.0 else np.inf
    if not cond <= max_condition:
        c_dim, m = J_L.shape
        raise KinematicsError(
            f"arm {arm_name!r}: J_L = LᵀJ ({c_dim}x{m}) is singular at this configuration: condition number "
            f"{cond:.3e} > {max_condition:.1e} (smallest singular value {sv[-1]:.3e})"
        )


def _check_actuated(actuated: Iterable[int], m: int, arm_name: str) -> np.ndarray:
    act = np.asarray(list(actuated))
    if act.size == 0:
        raise ConfigError(f"arm {arm_name!r}: no actuated joint")
    if act.ndim != 1 or not np.issubdtype(act.dtype, np.integer):
        raise ConfigError(f"arm {arm_name!r}: actuated must be a list of joint indices, got {act!r}")
    if act.min() < 0 or act.max() >= m or len(set(act.tolist())) != act.size:
        raise ConfigError(f"arm {arm_name!r}: actuated indices {act.tolist()} must be distinct and in [0, {m})")
    return act


# --------------------------------------------------------------------------------------------------------------
# URDF checks (before Pinocchio, so that errors name the file, the line and the element)
# --------------------------------------------------------------------------------------------------------------


def _did_you_mean(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.5)
    return f" (did you mean {' or '.join(repr(c) for c in close)}?)" if close else ""


def _check_urdf(path: pathlib.Path) -> None:
    """Parse and check ``path`` with yourdfpy; raise ModelError naming the file, line and element."""
    import yourdfpy  # heavy import, needed only here
    from lxml import etree  # a yourdfpy dependency

    if not path.is_file():
        raise ModelError(f"{path}: URDF file not found")
    # yourdfpy silently recovers from malformed XML; parse strictly first to report the line.
    try:
        root = etree.parse(str(path), parser=etree.XMLParser(remove_blank_text=True)).getroot()
    except etree.XMLSyntaxError as exc:
        line = f":{exc.lineno}" if getattr(exc, "lineno", None) else ""
        raise ModelError(f"{path}{line}: malformed XML: {exc.msg}") from exc
    except OSError as exc:
        raise ModelError(f"{path}: cannot read URDF: {exc}") from exc
    if root.tag != "robot":
        raise ModelError(f"{path}:{root.sourceline}: root element is <{root.tag}>, expected <robot>")
    line_of = {("joint", e.get("name")): e.sourceline for e in root.iter("joint")}
    line_of |= {("link", e.get("name")): e.sourceline for e in root.iter("link")}

    def where(kind: str, name: str | None) -> str:
        line = line_of.get((kind, name))
        return f"{path}:{line}" if line else str(path)

    try:
        urdf = yourdfpy.URDF.load(
            str(path),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises bare AttributeError/ValueError on missing elements
        raise ModelError(f"{path}: invalid URDF (yourdfpy: {type(exc).__name__}: {exc})") from exc
    errors: list = []
    urdf.validate(validation_fn=lambda errs: errors.extend(errs) or not errs)
    if errors:
        raise ModelError(f"{path}: invalid URDF: " + "; ".join(str(e) for e in errors))

    links = [link.name for link in urdf.robot.links]
    joints = urdf.robot.joints
    for kind, names in (("link", links), ("joint", [j.name for j in joints])):
        seen: set[str] = set()
        for name in names:
            if name in seen:
                raise ModelError(f"{where(kind, name)}: {kind} {name!r} is defined more than once")
            seen.add(name)
    link_set = set(links)
    parent_of: dict[str, str] = {}
    for joint in joints:
        for role in ("parent", "child"):
            ref = getattr(joint, role)
            if ref not in link_set:
                raise ModelError(
                    f"{where('joint', joint.name)}: joint {joint.name!r} refers to {role} link {ref!r}, which is "
                    f"not defined{_did_you_mean(ref, links)}"
                )
        if joint.child in parent_of:
            raise ModelError(
                f"{where('joint', joint.name)}: link {joint.child!r} is the child of two joints "
                f"({parent_of[joint.child]!r} and {joint.name!r}); a URDF must be a tree"
            )
        parent_of[joint.child] = joint.name
        if joint.mimic is not None and joint.mimic.joint not in {j.name for j in joints}:
            raise ModelError(
                f"{where('joint', joint.name)}: joint {joint.name!r} mimics undefined joint {joint.mimic.joint!r}"
            )
    roots = [name for name in links if name not in parent_of]
    if len(roots) != 1:
        raise ModelError(f"{path}: a URDF needs exactly one root link, found {len(roots)}: {roots}")


def _check_pose(T: object, what: str, error: type[Exception]) -> np.ndarray:
    try:
        T = np.array(T, dtype=float)
    except (TypeError, ValueError) as exc:
        raise error(f"{what} must be a 4x4 homogeneous matrix, got {T!r}") from exc
    if T.shape != (4, 4) or not np.all(np.isfinite(T)):
        raise error(f"{what} must be a finite 4x4 homogeneous matrix, got shape {T.shape}:\n{T}")
    R = T[:3, :3]
    if (
        np.abs(R.T @ R - np.eye(3)).max() > _ORTHONORMAL_TOL
        or np.linalg.det(R) < 0
        or np.any(T[3] != [0.0, 0.0, 0.0, 1.0])
    ):
        raise error(
            f"{what} is not a rigid transform (rotation block must be orthonormal, det +1; last row 0 0 0 1):\n{T}"
        )
    return T


# --------------------------------------------------------------------------------------------------------------
# Arm
# --------------------------------------------------------------------------------------------------------------


class Arm:
    """One serial arm from a URDF, reduced to the joints that move its grasp frame (paper §III.A).

    Args:
        urdf: path of the URDF file. It is checked with yourdfpy (XML, link/joint references) before Pinocchio
            builds it; meshes are not needed.
        ee_frame: name of the grasp (tool) frame: any Pinocchio frame of the URDF (link, joint or fixed joint).
        base: ``(4, 4)`` world pose of the arm's root (the URDF root link).
        passive: names of passive joints (zero torque), among the kept joints.
        joints: names of the joints to keep (others are locked at their neutral position). Default: the joints on
            the path from the root to ``ee_frame`` (e.g. one 7-joint arm of Baxter; the Panda without fingers).
        gravity: ``(3,)`` gravity acceleration in world axes.
        name: used in messages; default ``"<robot>:<ee_frame>"``.

    Raises:
        ModelError: unreadable or invalid URDF, unknown frame or joint (with a suggestion), a kept joint that is not
            a 1-DOF revolute/prismatic joint, or no actuated joint left.
        ConfigError: invalid base or gravity.

    Attributes:
        model: the reduced ``pin.Model`` (its world frame is the arm's root frame).
        data: the one ``pin.Data`` reused by every computation.
        urdf_path: absolute path of the URDF.
        name, ee_frame: see Args.
        ee_frame_id: index of ``ee_frame`` in ``model.frames``.
        nq, nv: number of kept joints (equal: revolute/prismatic only).
        joint_names: ``list[str]`` of the kept joints, in v order.
        actuated: ``(a,)`` int indices into v of the actuated joints.
        passive: ``(m − a,)`` int indices into v of the passive joints.
    """

    def __init__(
        self,
        urdf: str | pathlib.Path,
        ee_frame: str,
        base: np.ndarray = np.eye(4),  # noqa: B008 (read-only, copied)
        passive: Iterable[str] = (),
        joints: Iterable[str] | None = None,
        gravity: Sequence[float] = (0.0, 0.0, -9.81),
        name: str | None = None,
    ) -> None:
        path = pathlib.Path(urdf).expanduser().absolute()
        _check_urdf(path)
        try:
            full = pin.buildModelFromUrdf(str(path))
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{path}: Pinocchio cannot build the model: {exc}") from exc

        if not isinstance(ee_frame, str) or not full.existFrame(ee_frame):
            frames = [f.name for f in full.frames if f.name != "universe"]
            raise ModelError(f"{path}: no frame named {ee_frame!r}{_did_you_mean(str(ee_frame), frames)}")
        all_joints = list(full.names)[1:]
        if joints is None:
            ee_joint = full.frames[full.getFrameId(ee_frame)].parentJoint
            kept = list(full.supports[ee_joint])[1:]
            if not kept:
                raise ModelError(f"{path}: frame {ee_frame!r} is fixed to the root link; no joint moves it")
        else:
            kept = sorted({self._joint_id(full, path, j, all_joints) for j in joints})
            if not kept:
                raise ModelError(f"{path}: joints=[] keeps no joint")
        for j in kept:
            jm = full.joints[j]
            if jm.shortname() not in _ONE_DOF_JOINTS or jm.nq != 1 or jm.nv != 1:
                raise ModelError(
                    f"{path}: joint {full.names[j]!r} is a {jm.shortname()} (nq = {jm.nq}, nv = {jm.nv}); "
                    "coopdyn arms support only 1-DOF revolute and prismatic joints (a URDF 'continuous' joint "
                    "must be declared 'revolute' with limits)"
                )
        locked = [j for j in range(1, full.njoints) if j not in kept]
        model = pin.buildReducedModel(full, locked, pin.neutral(full)) if locked else full

        self.model: pin.Model = model
        self.data: pin.Data = model.createData()
        self.urdf_path: pathlib.Path = path
        self.ee_frame: str = ee_frame
        self.name: str = name if name is not None else f"{full.name}:{ee_frame}"
        self.nq: int = model.nq
        self.nv: int = model.nv
        self.joint_names: list[str] = [model.names[j] for j in range(1, model.njoints)]
        self.ee_frame_id: int = model.getFrameId(ee_frame)
        self._eye = np.eye(model.nv)

        passive_names = [passive] if isinstance(passive, str) else list(passive)
        is_passive = np.zeros(self.nv, dtype=bool)
        for p in passive_names:
            if p not in self.joint_names:
                why = (
                    "is locked (not one of the arm's joints"
                    if p in all_joints
                    else f"does not exist{_did_you_mean(str(p), all_joints)} (arm joints"
                )
                raise ModelError(f"{path}: passive joint {p!r} {why}: {', '.join(self.joint_names)})")
            is_passive[model.joints[model.getJointId(p)].idx_v] = True
        if is_passive.all():
            raise ModelError(
                f"{path}: arm {self.name!r}: every joint is passive ({', '.join(self.joint_names)}); at least one "
                "must be actuated"
            )
        self.actuated: np.ndarray = np.flatnonzero(~is_passive)
        self.passive: np.ndarray = np.flatnonzero(is_passive)

        self._set_base(base)
        self._gravity = np.zeros(3)
        self.set_gravity(gravity)

    @staticmethod
    def _joint_id(model: pin.Model, path: pathlib.Path, name: str, names: list[str]) -> int:
        if not isinstance(name, str) or not model.existJointName(name) or name == "universe":
            raise ModelError(f"{path}: no joint named {name!r}{_did_you_mean(str(name), names)}")
        return model.getJointId(name)

    def __repr__(self) -> str:
        return (
            f"Arm({self.name!r}, urdf={str(self.urdf_path)!r}, ee_frame={self.ee_frame!r}, "
            f"joints={self.joint_names}, passive={[self.joint_names[i] for i in self.passive]})"
        )

    # ---- frames and gravity ----------------------------------------------------------------------------------

    @property
    def base(self) -> np.ndarray:
        """``(4, 4)`` world pose of the arm's root (a copy). Setting it re-expresses gravity in the new root."""
        return self._base.copy()

    @base.setter
    def base(self, value: np.ndarray) -> None:
        self._set_base(value)
        self.set_gravity(self._gravity)

    def _set_base(self, value: np.ndarray) -> None:
        self._base = _check_pose(value, f"arm {self.name!r}: base", ConfigError)
        self._base_inverse = np.linalg.inv(self._base)
        self._R6 = scipy.linalg.block_diag(self._base[:3, :3], self._base[:3, :3])

    @property
    def gravity(self) -> np.ndarray:
        """``(3,)`` gravity in world axes (a copy)."""
        return self._gravity.copy()

    def set_gravity(self, g_world: Sequence[float]) -> None:
        """Set gravity ``(3,)`` (world axes); stored in the root frame as ``model.gravity.linear = R_bᵀ g``."""
        try:
            g = np.array(g_world, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"arm {self.name!r}: gravity must be 3 numbers, got {g_world!r}") from exc
        if g.shape != (3,) or not np.all(np.isfinite(g)):
            raise ConfigError(f"arm {self.name!r}: gravity must be a finite 3-vector, got {g_world!r}")
        self._gravity = g
        self.model.gravity.linear = self._base[:3, :3].T @ g

    # ---- state checks ----------------------------------------------------------------------------------------

    def _vector(self, value: object, arg: str) -> np.ndarray:
        try:
            x = np.array(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise StateError(f"arm {self.name!r}: {arg} must be {self.nv} numbers, got {value!r}") from exc
        if x.shape != (self.nv,):
            raise StateError(
                f"arm {self.name!r}: {arg} has shape {x.shape}, expected ({self.nv},) for joints "
                f"{', '.join(self.joint_names)}"
            )
        if not np.isfinite(x).all():
            bad = np.flatnonzero(~np.isfinite(x))
            raise StateError(
                f"arm {self.name!r}: {arg} is not finite at {', '.join(self.joint_names[i] for i in bad)}: {x}"
            )
        return x

    # ---- kinematics and dynamics -----------------------------------------------------------------------------

    def forward_kinematics(self, q: np.ndarray) -> np.ndarray:
        """World pose ``(4, 4)`` of the grasp frame at ``q`` ``(nv,)``."""
        q = self._vector(q, "q")
        pin.framesForwardKinematics(self.model, self.data, q)
        return self._base @ self.data.oMf[self.ee_frame_id].homogeneous

    def terms(self, q: np.ndarray, dq: np.ndarray) -> ArmTerms:
        """Joint-space terms ``A, c, J, J̇q̇, pose`` at ``(q, dq)`` (both ``(nv,)``), world axes (eqs. (10)–(11)).

        Raises:
            StateError: q or dq of the wrong shape or not finite (names the arm, the argument and the joints).
        """
        return self._terms(self._vector(q, "q"), self._vector(dq, "dq"))

    def _terms(self, q: np.ndarray, dq: np.ndarray) -> ArmTerms:
        """:meth:`terms` for already checked float ``(nv,)`` vectors."""
        A, c, drift, J, pose = self._joint_space(q, dq)
        terms = ArmTerms(A=A.copy(), c=c.copy(), J=self._R6 @ J, drift=self._R6 @ drift, pose=self._base @ pose)
        _read_only(terms.A, terms.c, terms.J, terms.drift, terms.pose)  # all fresh arrays, none a view of pin.Data
        return terms

    def _joint_space(
        self, q: np.ndarray, dq: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The hot path of :meth:`terms`, in the axes of the arm's **root** (rotate by :attr:`base` for the world):
        ``A`` (m, m), ``c`` (m,), ``J̇ q̇`` (6,), ``J`` (6, m) and the grasp pose (4, 4), for checked ``q``, ``dq``.

        ``A`` and ``c`` are views of ``pin.Data``, valid until the next Pinocchio call on this arm. One
        ``computeAllTerms`` pass gives A (both triangles), c, the joint Jacobians and the accelerations at q̈ = 0,
        from which the frame's Jacobian and classical acceleration (the drift, eq. (10)) are read.
        """
        model, data, f = self.model, self.data, self.ee_frame_id
        pin.computeAllTerms(model, data, q, dq)
        pose = pin.updateFramePlacement(model, data, f).homogeneous  # its return: 2 µs less than data.oMf[f]
        drift = pin.getFrameClassicalAcceleration(model, data, f, _LWA).vector
        J = pin.getFrameJacobian(model, data, f, _LWA)
        return data.M, data.nle, drift, J, pose

    def operational_terms(self, terms: ArmTerms, selection: str | np.ndarray) -> OperationalTerms:
        """:func:`operational_terms` of this arm (its actuated joints and name)."""
        return operational_terms(terms, selection, self.actuated, arm_name=self.name)

    # ---- inverse kinematics ----------------------------------------------------------------------------------

    def _error_and_jacobian(self, q: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Pose error ``e`` (6,) (:func:`_pose_error`), ``E`` (6, nv) with ``de/dq = −E``, and the grasp-frame
        Jacobian ``J`` (6, nv) at ``q``, all in the axes of the arm's **root**, for a ``target`` (4, 4) given in
        the root frame (``base⁻¹ @ world target``). Rotated by the base, they are the world ones: the base's
        rotation carries ``[Δp; log3(R* Rᵀ)]``, ``J`` and ``Jlog3(R* Rᵀ) J_ω`` alike."""
        model, data, f = self.model, self.data, self.ee_frame_id
        pin.computeJointJacobians(model, data, q)
        pose = pin.updateFramePlacement(model, data, f).homogeneous
        J = pin.getFrameJacobian(model, data, f, _LWA)
        e, R_err = _pose_error(pose, target)
        # d/dt R_err = R_err (−ω)^, so d log3(R_err) = −Jlog3(R_err) ω.
        E = J.copy()
        E[3:] = pin.Jlog3(R_err) @ J[3:]
        return e, E, J

    def pose_error(self, q: np.ndarray, target: np.ndarray, selection: str | np.ndarray) -> np.ndarray:
        """Selected pose error ``Lᵀ [p* − p; log3(R* Rᵀ)]`` ``(c,)``, world axes, for a world ``target`` (4, 4)."""
        pose = self.forward_kinematics(q)
        target = _check_pose(target, f"arm {self.name!r}: target pose", StateError)
        return _as_selection(selection).T @ _pose_error(pose, target)[0]

    def inverse_kinematics(
        self,
        target: np.ndarray,
        q_guess: np.ndarray,
        selection: str | np.ndarray = np.eye(6),  # noqa: B008 (read-only)
        tol: float = 1e-12,
        max_iter: int = 100,
    ) -> np.ndarray:
        """Joint positions ``(nv,)`` that bring the selected components of the grasp pose to ``target``.

        Damped least squares (Levenberg–Marquardt with damping ``λ² = 1e-3 |e_L|``, so Newton's quadratic
        convergence near the solution) with a backtracking line search, on ``e_L = Lᵀ [p* − p; log3(R* Rᵀ)]``
        (world axes). The branch found is the one nearest ``q_guess``; joint limits are not enforced.

        Args:
            target: ``(4, 4)`` world pose of the grasp frame; only its selected components matter.
            q_guess: ``(nv,)`` start configuration.
            selection: ``L`` ``(6, c)`` or a kind of :func:`selection_matrix`.
            tol: convergence when ``|e_L|₂ <= tol``.
            max_iter: Newton iterations before giving up.

        Raises:
            KinematicsError: no convergence (the message gives the residual reached; the target is typically
                unreachable).
        """
        q = self._vector(q_guess, "q_guess")
        target = _check_pose(target, f"arm {self.name!r}: target pose", StateError)
        return self._inverse_kinematics(target, q, _as_selection(selection), tol, max_iter)[0]

    def _inverse_kinematics(
        self, target: np.ndarray, q: np.ndarray, L: np.ndarray, tol: float = 1e-12, max_iter: int = 100
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """:meth:`inverse_kinematics` for checked inputs; returns ``q`` (nv,), the grasp Jacobian ``J`` (6, nv)
        (world axes) at it, which closing the loops needs next, and the residual reached, ``max |Lᵀ e|`` (m, rad)."""
        # Newton in the root's axes, on the world-selected error Lᵀ R6 e_root (one product fewer per evaluation).
        target = self._base_inverse @ target
        selection = L.T @ self._R6
        e, E, J = self._error_and_jacobian(q, target)
        e_L = selection @ e
        r = math.sqrt(e_L @ e_L)
        iterations = 0
        while r > tol and iterations < max_iter:
            iterations += 1
            E_L = selection @ E
            H = E_L.T @ E_L + 1e-3 * r * self._eye  # (Eᵀ E + λ² I) dq = Eᵀ e, λ² = 1e-3 |e_L|
            _, step, info = _POSV(H, E_L.T @ e_L, lower=False, overwrite_a=True)
            if info != 0:  # pragma: no cover - H is SPD by construction (λ² > 0 while r > tol)
                break
            for alpha in _BACKTRACKING:  # accept the first step that lowers |e_L|
                q_new = pin.integrate(self.model, q, alpha * step)
                e_new, E_new, J_new = self._error_and_jacobian(q_new, target)
                e_L_new = selection @ e_new
                r_new = math.sqrt(e_L_new @ e_L_new)
                if r_new < r:
                    break
            else:
                break  # no descent: a (local) minimum of |e_L| above tol
            q, e_L, E, J, r = q_new, e_L_new, E_new, J_new, r_new
        if r <= tol:
            return q, self._R6 @ J, float(np.abs(e_L).max())
        raise KinematicsError(
            f"arm {self.name!r}: inverse kinematics failed after {iterations} iterations: residual "
            f"|Lᵀ e| = {r:.3e} > tol = {tol:.1e} "
            f"(target position {np.array2string(target[:3, 3], precision=4)} is probably unreachable for the "
            f"selected components, or q_guess is too far from a solution)"
        )
