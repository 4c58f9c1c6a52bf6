"""TOML system files -> validated :class:`~coopdyn.system.CooperativeSystem` (schema: ``docs/schema.md``).

Two stages, so that every problem is reported against the file and the dotted key that caused it:

1. :func:`read_spec` parses the file with :mod:`tomllib` and validates every key (type, range, finiteness,
   unknown keys with a did-you-mean hint, missing keys, planar consistency, missing files) into a plain
   :class:`SystemSpec`. It needs neither Pinocchio nor the object models.
2. :func:`build` constructs the arms, the object and the system from a :class:`SystemSpec`, checks what only the
   built models know (q_guess lengths, grasps inside the object, available modes) and closes the loops once
   (``system.initial_state()``) so that an unreachable initial pose is reported at load time.

Every error is a :class:`coopdyn.errors.ConfigError` with a one-line message
``<file>: <dotted.key>: <problem> (got <value>; expected <what>)``. Array items are indexed from 0:
``arms[1]`` is the second ``[[arms]]`` table. Errors raised by the models while building (``ModelError``,
``KinematicsError``, or anything else) are re-raised as ``ConfigError`` with the file and key prepended; the
original exception is kept as ``__cause__``.
"""

from __future__ import annotations

import difflib
import math
import re
import tomllib
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import numpy as np

from coopdyn.errors import ConfigError, CoopdynError

if TYPE_CHECKING:  # pragma: no cover - typing only
    from coopdyn.system import CooperativeSystem

__all__ = [
    "ArmSpec",
    "ArticulatedSpec",
    "BeamSpec",
    "InitialData",
    "RigidSpec",
    "SectionSpec",
    "SystemSpec",
    "build",
    "load",
    "read_spec",
]

T = TypeVar("T")

#: prefix of URDF names resolved by :func:`coopdyn.robots.robot_urdf` instead of the file system
ROBOT_PREFIX = "example-robot-data:"
#: tolerance of the planar checks (z translation, rotation axis) and of symmetry checks
PLANAR_TOL = 1e-9
#: plausibility limits (SI units); they only exist to reject typos and values that overflow downstream
MAX_LENGTH = 1e3  # m, positions and sizes
MAX_MASS = 1e6  # kg
MAX_INERTIA = 1e6  # kg m^2
MAX_MODULUS = 1e13  # Pa (diamond: ~1.2e12)
MAX_DENSITY = 1e5  # kg/m^3 (osmium: 2.26e4)
MAX_GRAVITY = 1e3  # m/s^2
MAX_SPEED = 1e3  # m/s, rad/s, per elastic coordinate
MAX_STIFFNESS = 1e12  # N/m, N m/rad
MAX_ANGLE = 1e3  # rad
MAX_ELEMENTS = 2000
MAX_MODES = 1000


#: every key name of the schema (a given key among them is never taken for a misspelling of a missing one)
SCHEMA_KEYS = frozenset(
    "name motion gravity object arms initial type mass com inertia izz size mesh density pose length E rho nu G "
    "section shape width height d d_out d_in A Iy Iz J n_elements n_modes max_frequency_hz damping_ratio rayleigh "
    "part1 part2 joint_pose stiffness damping urdf ee_frame base grasp constraint passive joints q_guess part xyz "
    "rpy twist qe dqe".split()
)

# --------------------------------------------------------------------------------------------------------------
# error reporting
# --------------------------------------------------------------------------------------------------------------


def _show(value: Any, limit: int = 80) -> str:
    """One-line, bounded representation of a TOML (or numpy) value for an error message."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    text = " ".join(repr(value).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _one_line(text: str) -> str:
    """Collapse whitespace so that a nested message stays on one line."""
    return " ".join(str(text).split())


@dataclass(frozen=True)
class _Ctx:
    """Where we are: the file as the user named it and the folder relative paths start from."""

    file: str
    folder: Path

    def fail(self, key: str, problem: str, got: Any, expected: str, *, raw: bool = False) -> NoReturn:
        """Raise the one-line :class:`ConfigError` ``<file>: <key>: <problem> (got <value>; expected <what>)``.

        ``raw`` prints ``got`` as is (already formatted) instead of through :func:`_show`.
        """
        shown = got if raw else _show(got)
        raise ConfigError(_one_line(f"{self.file}: {key}: {problem} (got {shown}; expected {expected})"))

    @contextmanager
    def blame(self, key: str, got: Any, expected: str) -> Iterator[None]:
        """Re-raise anything a model raises while building as a :class:`ConfigError` naming ``key``."""
        try:
            yield
        except ConfigError:
            raise
        except CoopdynError as exc:
            self.fail(key, f"{type(exc).__name__}: {exc}", got, expected)
        except Exception as exc:  # numpy / pinocchio / scipy / trimesh must not leak a bare traceback
            self.fail(key, f"{type(exc).__name__} while building: {exc}", got, expected)


def _did_you_mean(word: str, options: Sequence[str]) -> str:
    """``"; did you mean 'x'?"`` for the closest option, or an empty string."""
    close = difflib.get_close_matches(word, list(options), n=1, cutoff=0.6)
    if not close:
        close = [o for o in options if o.lower() == word.lower()]
    return f"; did you mean '{close[0]}'?" if close else ""


# --------------------------------------------------------------------------------------------------------------
# value parsers: (ctx, key, value) -> python value; each knows how to describe what it expects
# --------------------------------------------------------------------------------------------------------------


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Real:
    """A finite real number in ``[lo, hi]`` (bounds open when ``lo_open`` / ``hi_open``)."""

    lo: float | None = None
    hi: float | None = None
    lo_open: bool = False
    hi_open: bool = False
    unit: str = ""

    @property
    def expected(self) -> str:
        parts = []
        if self.lo is not None:
            parts.append(f"{'>' if self.lo_open else '>='} {self.lo:g}")
        if self.hi is not None:
            parts.append(f"{'<' if self.hi_open else '<='} {self.hi:g}")
        unit = f" {self.unit}" if self.unit else ""
        return "a finite number" + (" " + " and ".join(parts) if parts else "") + unit

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> float:
        if not _is_number(value):
            ctx.fail(key, f"wrong type {type(value).__name__}", value, self.expected)
        x = float(value)
        if not math.isfinite(x):
            ctx.fail(key, "not finite", value, self.expected)
        low = self.lo is not None and (x <= self.lo if self.lo_open else x < self.lo)
        high = self.hi is not None and (x >= self.hi if self.hi_open else x > self.hi)
        if low or high:
            ctx.fail(key, "out of range", value, self.expected)
        return x


@dataclass(frozen=True)
class Integer:
    """An integer (not a float, not a bool) in ``[lo, hi]``."""

    lo: int | None = None
    hi: int | None = None

    @property
    def expected(self) -> str:
        if self.lo is not None and self.hi is not None:
            return f"an integer in [{self.lo}, {self.hi}]"
        if self.lo is not None:
            return f"an integer >= {self.lo}"
        return "an integer"

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> int:
        if not isinstance(value, int) or isinstance(value, bool):
            ctx.fail(key, f"wrong type {type(value).__name__}", value, self.expected)
        if (self.lo is not None and value < self.lo) or (self.hi is not None and value > self.hi):
            ctx.fail(key, "out of range", value, self.expected)
        return int(value)


@dataclass(frozen=True)
class Text:
    """A non-empty string, optionally one of ``choices``."""

    choices: tuple[str, ...] = ()

    @property
    def expected(self) -> str:
        return "one of " + " | ".join(f'"{c}"' for c in self.choices) if self.choices else "a non-empty string"

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> str:
        if not isinstance(value, str):
            ctx.fail(key, f"wrong type {type(value).__name__}", value, self.expected)
        if not value.strip():
            ctx.fail(key, "empty string", value, self.expected)
        if self.choices and value not in self.choices:
            ctx.fail(key, "unknown value" + _did_you_mean(value, self.choices), value, self.expected)
        return value


@dataclass(frozen=True)
class Vector:
    """A list of ``n`` items (any length when ``n`` is None) each parsed by ``item``; numbers give an array."""

    n: int | None
    item: Callable[[_Ctx, str, Any], Any] = field(default_factory=Real)
    min_len: int = 0

    @property
    def expected(self) -> str:
        count = f"{self.n} " if self.n is not None else (f"at least {self.min_len} " if self.min_len else "")
        return f"a list of {count}values, each {getattr(self.item, 'expected', 'a value')}"

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> Any:
        if not isinstance(value, list):
            ctx.fail(key, f"wrong type {type(value).__name__}", value, self.expected)
        if (self.n is not None and len(value) != self.n) or len(value) < self.min_len:
            ctx.fail(key, f"wrong length {len(value)}", value, self.expected)
        items = [self.item(ctx, f"{key}[{k}]", v) for k, v in enumerate(value)]
        if isinstance(self.item, Real):
            return np.array(items, dtype=float)
        return tuple(items)


@dataclass(frozen=True)
class Matrix:
    """A list of ``rows`` lists of ``cols`` finite numbers (``None``: any, but rectangular)."""

    rows: int | None
    cols: int | None
    item: Real = field(default_factory=Real)

    @property
    def expected(self) -> str:
        r = self.rows if self.rows is not None else "r"
        c = self.cols if self.cols is not None else "c"
        return f"a {r}x{c} matrix (list of rows) of {self.item.expected}"

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> np.ndarray:
        if not isinstance(value, list) or not value or not all(isinstance(r, list) for r in value):
            ctx.fail(key, "not a matrix", value, self.expected)
        widths = {len(r) for r in value}
        shape_ok = (self.rows is None or len(value) == self.rows) and len(widths) == 1
        if not shape_ok or (self.cols is not None and widths != {self.cols}) or widths == {0}:
            ctx.fail(key, f"wrong shape {len(value)}x{'/'.join(map(str, sorted(widths)))}", value, self.expected)
        return np.array(
            [[self.item(ctx, f"{key}[{i}][{j}]", x) for j, x in enumerate(r)] for i, r in enumerate(value)],
            dtype=float,
        )


# --------------------------------------------------------------------------------------------------------------
# tables: track used keys, report missing and unknown ones
# --------------------------------------------------------------------------------------------------------------

_MISSING: Any = object()


class _Table:
    """A TOML table being validated: every key must be taken exactly once or it is reported as unknown."""

    def __init__(self, ctx: _Ctx, key: str, value: Any, expected: str = "a table") -> None:
        if not isinstance(value, dict):
            ctx.fail(key or "(top level)", f"wrong type {type(value).__name__}", value, expected)
        self.ctx, self.key, self.data = ctx, key, value
        self.allowed: list[str] = []

    def sub(self, name: str) -> str:
        """Dotted key of a child."""
        return f"{self.key}.{name}" if self.key else name

    def _allow(self, name: str) -> None:
        if name not in self.allowed:
            self.allowed.append(name)

    def missing(self, names: Sequence[str], expected: str, what: str = "key") -> NoReturn:
        """Report missing required ``names`` -- or, if a given key looks like a misspelling of one, that key."""
        for given in self.data:
            if given not in names and given not in self.allowed and given not in SCHEMA_KEYS:
                hint = _did_you_mean(given, names)
                if hint:
                    self.ctx.fail(self.sub(given), "unknown key" + hint, self.data[given], expected)
        self.ctx.fail(self.sub(names[0]), f"missing required {what}", "nothing", expected, raw=True)

    def take(self, name: str, parse: Callable[[_Ctx, str, Any], T], default: Any = _MISSING) -> T:
        """Parse key ``name`` (required unless ``default`` is given; a ``None`` default is returned as is)."""
        self._allow(name)
        if name not in self.data:
            if default is _MISSING:
                self.missing([name], getattr(parse, "expected", "a value"))
            return default
        return parse(self.ctx, self.sub(name), self.data[name])

    def table(self, name: str, expected: str = "a table", required: bool = True) -> _Table | None:
        """Child table ``name`` (``None`` when absent and not required)."""
        self._allow(name)
        if name not in self.data:
            if required:
                self.missing([name], expected, "table")
            return None
        return _Table(self.ctx, self.sub(name), self.data[name], expected)

    def exclusive(self, *names: str, required: bool = False) -> str | None:
        """The one of ``names`` present (at most one may be given; exactly one when ``required``)."""
        for n in names:
            self._allow(n)
        present = [n for n in names if n in self.data]
        if len(present) > 1:
            got = ", ".join(f"{n} = {_show(self.data[n])}" for n in present)
            self.ctx.fail(
                self.sub(present[1]),
                f"conflicts with {self.sub(present[0])}",
                got,
                "only one of " + ", ".join(names),
                raw=True,
            )
        if required and not present:
            self.missing(names, "one of " + ", ".join(self.sub(n) for n in names))
        return present[0] if present else None

    def forbid(self, name: str, reason: str) -> None:
        """Reject key ``name`` if present, explaining why it does not apply here."""
        if name in self.data:
            self.ctx.fail(self.sub(name), f"not allowed {reason}", self.data[name], "no such key here")

    def finish(self) -> None:
        """Report the first key that no parser took, with a did-you-mean hint."""
        for name, value in self.data.items():
            if name not in self.allowed:
                self.ctx.fail(
                    self.sub(name),
                    "unknown key" + _did_you_mean(name, self.allowed),
                    value,
                    "one of " + ", ".join(self.allowed) if self.allowed else "no keys",
                )


@dataclass(frozen=True)
class _Raw:
    """Parser that returns the value unchecked (the caller checks it), with a description for messages."""

    expected: str

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> Any:
        return value


def _array_of_tables(ctx: _Ctx, top: _Table, name: str, min_count: int) -> list[_Table]:
    """The ``[[name]]`` tables of ``top`` (at least ``min_count``)."""
    expected = f"at least {min_count} [[{name}]] tables"
    value = top.take(name, _Raw(expected), _MISSING if min_count else [])
    if not isinstance(value, list):
        ctx.fail(name, f"wrong type {type(value).__name__}", value, expected)
    if len(value) < min_count:
        ctx.fail(name, f"too few ({len(value)})", f"{len(value)} tables", expected, raw=True)
    return [_Table(ctx, f"{name}[{k}]", v, "a table") for k, v in enumerate(value)]


# --------------------------------------------------------------------------------------------------------------
# geometry: poses, planar checks, inertia
# --------------------------------------------------------------------------------------------------------------


def rpy_matrix(rpy: Sequence[float]) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


_XYZ = Vector(3, Real(-MAX_LENGTH, MAX_LENGTH, unit="m"))
_RPY = Vector(3, Real(-MAX_ANGLE, MAX_ANGLE, unit="rad"))
POSE_EXPECTED = "an inline table { xyz = [x, y, z], rpy = [roll, pitch, yaw] } (both optional, default 0)"


def _is_planar(pose: np.ndarray) -> bool:
    """True when ``pose`` maps the x–y plane onto itself: rotation about z only and zero z translation."""
    return abs(pose[2, 3]) <= PLANAR_TOL and abs(pose[2, 2] - 1.0) <= PLANAR_TOL


def parse_pose(ctx: _Ctx, key: str, value: Any, planar: bool) -> np.ndarray:
    """4x4 pose of ``{xyz, rpy}``; in a planar system it must be a rotation about z with z = 0."""
    table = _Table(ctx, key, value, POSE_EXPECTED)
    xyz = table.take("xyz", _XYZ, np.zeros(3))
    rpy = table.take("rpy", _RPY, np.zeros(3))
    table.finish()
    pose = np.eye(4)
    pose[:3, :3] = rpy_matrix(rpy)
    pose[:3, 3] = xyz
    if planar and not _is_planar(pose):
        ctx.fail(
            key,
            "not in the x-y plane of a planar system",
            value,
            "z = 0 and a rotation about z only (rpy = [0, 0, yaw])",
        )
    return pose


@dataclass(frozen=True)
class Pose:
    """Parser of a pose key (see :func:`parse_pose`)."""

    planar: bool
    expected: str = POSE_EXPECTED

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> np.ndarray:
        return parse_pose(ctx, key, value, self.planar)


def check_spd(ctx: _Ctx, key: str, m: np.ndarray, *, semi: bool = False, what: str = "matrix") -> np.ndarray:
    """Require a symmetric positive definite (``semi``: semi-definite) matrix; returns its eigenvalues."""
    kind = "positive semi-definite" if semi else "positive definite"
    scale = max(float(np.max(np.abs(m))), 1e-300)
    if not np.allclose(m, m.T, rtol=0.0, atol=PLANAR_TOL * scale):
        ctx.fail(key, f"{what} not symmetric", m, f"a symmetric {kind} {what}")
    eig = np.linalg.eigvalsh(0.5 * (m + m.T))
    if (eig.min() < -1e-12 * scale) if semi else (eig.min() <= 1e-12 * scale):
        ctx.fail(key, f"{what} not {kind} (eigenvalues {_show(eig)})", m, f"a symmetric {kind} {what}")
    return eig


def check_inertia(ctx: _Ctx, key: str, inertia: np.ndarray) -> None:
    """A physical inertia tensor: symmetric positive definite and principal moments obeying I1 <= I2 + I3."""
    eig = check_spd(ctx, key, inertia, what="inertia")
    if eig.max() > eig.sum() - eig.max() + 1e-9 * eig.sum():
        ctx.fail(
            key,
            f"principal moments {_show(eig)} violate the triangle inequality",
            inertia,
            "I1 <= I2 + I3 for every ordering of the principal moments",
        )


def box_inertia(mass: float, size: np.ndarray) -> np.ndarray:
    """Inertia about the centre of a uniform solid box of extents ``size`` (x, y, z)."""
    a, b, c = np.asarray(size, dtype=float) ** 2
    return mass / 12.0 * np.diag([b + c, a + c, a + b])


# --------------------------------------------------------------------------------------------------------------
# the validated specification
# --------------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RigidSpec:
    """A rigid body (the object, or a part of an articulated object with ``pose`` in p)."""

    key: str
    mass: float | None  # None with a mesh (mass from density)
    com: np.ndarray | None
    inertia: np.ndarray | None
    size: np.ndarray | None
    mesh: Path | None
    density: float | None
    pose: np.ndarray | None  # parts only


@dataclass(frozen=True)
class SectionSpec:
    """A beam cross-section: shape and its dimensions (m, or m^2 / m^4 for ``explicit``)."""

    shape: str
    dims: dict[str, float]


@dataclass(frozen=True)
class BeamSpec:
    """A straight beam along x of p (see :class:`coopdyn.objects.BeamObject`)."""

    key: str
    length: float | None
    E: float
    rho: float
    nu: float | None
    G: float | None
    section: SectionSpec | None
    n_elements: int | None
    n_modes: int | None
    max_frequency_hz: float | None
    damping_ratio: float | None
    rayleigh: tuple[float, float] | None
    mesh: Path | None


@dataclass(frozen=True)
class ArticulatedSpec:
    """Two rigid parts joined by an elastic joint (``stiffness``/``damping`` in the joint frame)."""

    key: str
    part1: RigidSpec
    part2: RigidSpec
    joint_pose: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray


ObjectSpec = RigidSpec | BeamSpec | ArticulatedSpec


@dataclass(frozen=True)
class ArmSpec:
    """One ``[[arms]]`` table."""

    key: str
    name: str
    urdf: str  # as written
    urdf_path: Path | None  # resolved file, None for example-robot-data names (resolved at build)
    ee_frame: str
    base: np.ndarray
    grasp: np.ndarray
    constraint: str | np.ndarray
    passive: tuple[str, ...]
    joints: tuple[str, ...] | None
    q_guess: np.ndarray | None
    part: int | None


@dataclass(frozen=True)
class InitialData:
    """The ``[initial]`` table (qe/dqe lengths are checked once the object is built)."""

    pose: np.ndarray
    twist: np.ndarray | None
    qe: np.ndarray | None
    dqe: np.ndarray | None


@dataclass(frozen=True)
class SystemSpec:
    """A validated system file."""

    file: str
    source: Path
    name: str
    motion: str
    gravity: np.ndarray
    object: ObjectSpec
    arms: tuple[ArmSpec, ...]
    initial: InitialData

    @property
    def planar(self) -> bool:
        return self.motion == "planar"

    @property
    def dim(self) -> int:
        return 3 if self.planar else 6


# --------------------------------------------------------------------------------------------------------------
# parsing: TOML -> SystemSpec
# --------------------------------------------------------------------------------------------------------------

_POS = Real(0.0, None, lo_open=True)
_LENGTH = Real(0.0, MAX_LENGTH, lo_open=True, unit="m")
_MASS = Real(0.0, MAX_MASS, lo_open=True, unit="kg")
_MODULUS = Real(0.0, MAX_MODULUS, lo_open=True, unit="Pa")
_DENSITY = Real(0.0, MAX_DENSITY, lo_open=True, unit="kg/m^3")
_NU = Real(-1.0, 0.5, lo_open=True, hi_open=True, unit="(Poisson's ratio)")
_ZETA = Real(0.0, 1.0, hi_open=True, unit="(modal damping ratio)")
_RAYLEIGH = Vector(2, Real(0.0, 1e6, unit="([alpha 1/s, beta s])"))
_INERTIA = Matrix(3, 3, Real(-MAX_INERTIA, MAX_INERTIA, unit="kg m^2"))
_IZZ = Real(0.0, MAX_INERTIA, lo_open=True, unit="kg m^2")
_SIZE = Vector(3, _LENGTH)
_COM = _XYZ
_NAME = Text()
_NAMES = Vector(None, Text())
_CONSTRAINTS = ("weld", "planar", "point")
_PLANAR_ROWS = (0, 1, 5)  # vx, vy, wz of the 6-D twist [v; w]

#: section shapes -> their keys (all lengths in m; explicit: A m^2, Iy Iz J m^4)
SECTION_KEYS: dict[str, tuple[str, ...]] = {
    "rectangle": ("width", "height"),
    "circle": ("d",),
    "tube": ("d_out", "d_in"),
    "explicit": ("A", "Iy", "Iz", "J"),
}
_SECTION_VALUE = {
    "d_in": Real(0.0, MAX_LENGTH, unit="m"),
    "A": Real(0.0, 1.0, lo_open=True, unit="m^2"),
    **dict.fromkeys(("Iy", "Iz", "J"), Real(0.0, 1.0, lo_open=True, unit="m^4")),
}


@dataclass(frozen=True)
class _FilePath:
    """A path relative to the TOML file that must exist (``kind``: "mesh", "URDF" ...)."""

    kind: str

    @property
    def expected(self) -> str:
        return f"an existing {self.kind} file, relative to the TOML file or absolute"

    def __call__(self, ctx: _Ctx, key: str, value: Any) -> Path:
        text = Text()(ctx, key, value)
        path = (ctx.folder / text).resolve()
        if not path.is_file():
            ctx.fail(key, f"{self.kind} file not found: {path}", value, self.expected)
        return path


def _parse_rigid(table: _Table, planar: bool, part: bool) -> RigidSpec:
    """A rigid object or part table: mass/inertia (or izz, or size) or mesh + density."""
    ctx = table.ctx
    pose = table.take("pose", Pose(planar)) if part else None
    source = table.exclusive("mass", "mesh", required=True)
    size = table.take("size", _SIZE, None)
    if source == "mesh":
        mesh = table.take("mesh", _FilePath("mesh"))
        density = table.take("density", _DENSITY)
        for k in ("com", "inertia", "izz"):
            table.forbid(k, "with a mesh (mass properties come from the mesh and density)")
        table.finish()
        return RigidSpec(table.key, None, None, None, size, mesh, density, pose)
    table.forbid("density", "without a mesh (give mass, or mesh + density)")
    mass = table.take("mass", _MASS)
    com = table.take("com", _COM, np.zeros(3))
    which = table.exclusive("inertia", "izz")
    if which == "inertia":
        inertia = table.take("inertia", _INERTIA)
    elif which == "izz":
        if not planar:
            table.forbid("izz", "in a spatial system (give the full 3x3 inertia)")
        izz = table.take("izz", _IZZ)
        inertia = np.diag([0.5 * izz, 0.5 * izz, izz])  # thin lamina in the x-y plane: Ixx + Iyy = Izz
    elif size is not None:
        inertia = box_inertia(mass, size)
    else:
        table.missing(["inertia", "izz", "size"], "inertia (3x3 about com), izz (planar), or size (uniform box)")
    check_inertia(ctx, table.sub(which or "size"), inertia)
    table.finish()
    return RigidSpec(table.key, mass, com, inertia, size, None, None, pose)


def _parse_section(table: _Table) -> SectionSpec:
    """``{ shape = "rectangle" | "circle" | "tube" | "explicit", ...dimensions }``."""
    shape = table.take("shape", Text(tuple(SECTION_KEYS)))
    dims = {k: table.take(k, _SECTION_VALUE.get(k, _LENGTH)) for k in SECTION_KEYS[shape]}
    if shape == "tube" and dims["d_in"] >= dims["d_out"]:
        table.ctx.fail(
            table.sub("d_in"),
            "inner diameter not smaller than outer",
            dims["d_in"],
            f"d_in < d_out = {dims['d_out']:g}",
        )
    if shape == "explicit" and dims["Iy"] + dims["Iz"] < dims["J"] * (1 - 1e-9):
        table.ctx.fail(
            table.sub("J"), "polar moment exceeds Iy + Iz", dims["J"], f"J <= Iy + Iz = {dims['Iy'] + dims['Iz']:g}"
        )
    table.finish()
    return SectionSpec(shape, dims)


def _parse_beam(table: _Table, planar: bool) -> BeamSpec:
    """A beam table: material, section (or mesh), discretisation, modes and damping."""
    geometry = table.exclusive("section", "mesh", required=True)
    E = table.take("E", _MODULUS)
    rho = table.take("rho", _DENSITY)
    elastic = table.exclusive("nu", "G")
    nu = table.take("nu", _NU) if elastic == "nu" else None
    G = table.take("G", _MODULUS) if elastic == "G" else None
    n_elements = table.take("n_elements", Integer(1, MAX_ELEMENTS), None)
    count = table.exclusive("n_modes", "max_frequency_hz")
    n_modes = table.take("n_modes", Integer(1, MAX_MODES)) if count == "n_modes" else None
    f_max = (
        table.take("max_frequency_hz", Real(0.0, 1e9, lo_open=True, unit="Hz")) if count == "max_frequency_hz" else None
    )
    damp = table.exclusive("damping_ratio", "rayleigh")
    zeta = table.take("damping_ratio", _ZETA) if damp == "damping_ratio" else None
    rayleigh = tuple(table.take("rayleigh", _RAYLEIGH)) if damp == "rayleigh" else None
    if geometry == "mesh":
        mesh = table.take("mesh", _FilePath("mesh"))
        length = table.take("length", _LENGTH, None)
        section = None
    else:
        mesh = None
        length = table.take("length", _LENGTH)
        section_table = table.table("section", "an inline table { shape = ..., dimensions }")
        assert section_table is not None
        section = _parse_section(section_table)
    table.finish()
    return BeamSpec(table.key, length, E, rho, nu, G, section, n_elements, n_modes, f_max, zeta, rayleigh, mesh)


def _parse_square(n: int, semi: bool, limit: float, what: str) -> Callable[[_Ctx, str, Any], np.ndarray]:
    """Parser of an n x n symmetric matrix given as a diagonal list or a full matrix."""
    item = Real(-limit, limit)
    diagonal, full = Vector(n, item), Matrix(n, n, item)

    def parse(ctx: _Ctx, key: str, value: Any) -> np.ndarray:
        is_full = isinstance(value, list) and bool(value) and isinstance(value[0], list)
        m = full(ctx, key, value) if is_full else np.diag(diagonal(ctx, key, value))
        check_spd(ctx, key, m, semi=semi, what=what)
        return m

    parse.expected = f"a diagonal list of {n} or an {n}x{n} symmetric matrix"  # type: ignore[attr-defined]
    return parse


def _parse_articulated(table: _Table, planar: bool) -> ArticulatedSpec:
    """Two rigid parts (``[object.part1]``, ``[object.part2]``) and the elastic joint between them."""
    n = 3 if planar else 6
    parts = []
    for name in ("part1", "part2"):
        sub = table.table(name)
        assert sub is not None
        parts.append(_parse_rigid(sub, planar, part=True))
    joint_pose = table.take("joint_pose", Pose(planar))
    stiffness = table.take("stiffness", _parse_square(n, False, MAX_STIFFNESS, "stiffness"))
    damping = table.take("damping", _parse_square(n, True, MAX_STIFFNESS, "damping"))
    table.finish()
    return ArticulatedSpec(table.key, parts[0], parts[1], joint_pose, stiffness, damping)


def _parse_object(top: _Table, planar: bool) -> ObjectSpec:
    table = top.table("object")
    assert table is not None
    kind = table.take("type", Text(("rigid", "beam", "articulated")))
    if kind == "rigid":
        return _parse_rigid(table, planar, part=False)
    if kind == "beam":
        return _parse_beam(table, planar)
    return _parse_articulated(table, planar)


def _parse_constraint(planar: bool) -> Callable[[_Ctx, str, Any], str | np.ndarray]:
    """``"weld" | "planar" | "point"`` or a 6 x c selection matrix L (full column rank)."""
    names = ("planar",) if planar else _CONSTRAINTS
    expected = (
        '"planar" (planar system)' if planar else " | ".join(f'"{c}"' for c in names)
    ) + " or a 6xc selection matrix"

    def parse(ctx: _Ctx, key: str, value: Any) -> str | np.ndarray:
        if isinstance(value, str):
            if planar and value in _CONSTRAINTS and value != "planar":
                ctx.fail(key, f'"{value}" constrains out-of-plane motion of a planar system', value, expected)
            return Text(names)(ctx, key, value)
        if not isinstance(value, list):
            ctx.fail(key, f"wrong type {type(value).__name__}", value, expected)
        L = Matrix(6, None, Real(-1e6, 1e6))(ctx, key, value)
        if np.linalg.matrix_rank(L) < L.shape[1] or L.shape[1] > 6:
            ctx.fail(key, "selection matrix without full column rank", value, expected)
        if planar and np.any(np.abs(np.delete(L, _PLANAR_ROWS, axis=0)) > PLANAR_TOL):
            ctx.fail(
                key,
                "selection matrix with out-of-plane rows (vz, wx, wy) in a planar system",
                value,
                "rows 2, 3, 4 zero",
            )
        return L

    parse.expected = expected  # type: ignore[attr-defined]
    return parse


def _parse_urdf(ctx: _Ctx, key: str, value: Any) -> tuple[str, Path | None]:
    """A URDF path relative to the TOML file, or ``example-robot-data:<name>`` (resolved when building)."""
    text = Text()(ctx, key, value)
    if text.startswith(ROBOT_PREFIX):
        if not text[len(ROBOT_PREFIX) :].strip():
            ctx.fail(key, "robot name missing", value, f"{ROBOT_PREFIX}<name>, e.g. {ROBOT_PREFIX}ur5")
        return text, None
    return text, _FilePath("URDF")(ctx, key, value)


def _parse_arm(table: _Table, index: int, planar: bool, articulated: bool) -> ArmSpec:
    name = table.take("name", _NAME, f"arm{index + 1}")
    urdf, urdf_path = table.take("urdf", _parse_urdf)
    ee_frame = table.take("ee_frame", _NAME)
    base = table.take("base", Pose(planar), np.eye(4))
    grasp = table.take("grasp", Pose(planar))
    constraint = table.take("constraint", _parse_constraint(planar), "planar" if planar else "weld")
    passive = table.take("passive", _NAMES, ())
    joints = table.take("joints", _NAMES, None)
    q_guess = table.take("q_guess", Vector(None, Real(-MAX_ANGLE, MAX_ANGLE), min_len=1), None)
    if articulated:
        part = table.take("part", Integer(1, 2))
    else:
        table.forbid("part", "unless the object is articulated")
        part = None
    for what, names in (("passive", passive), ("joints", joints or ())):
        dup = [n for k, n in enumerate(names) if n in names[:k]]
        if dup:
            table.ctx.fail(table.sub(what), f"joint '{dup[0]}' listed twice", list(names), "distinct names")
    table.finish()
    return ArmSpec(table.key, name, urdf, urdf_path, ee_frame, base, grasp, constraint, passive, joints, q_guess, part)


def _parse_initial(top: _Table, planar: bool, dim: int) -> InitialData:
    table = top.table("initial")
    assert table is not None
    pose = table.take("pose", Pose(planar))
    twist = table.take("twist", Vector(dim, Real(-MAX_SPEED, MAX_SPEED)), None)
    elastic = Vector(None, Real(-MAX_SPEED, MAX_SPEED))
    qe = table.take("qe", elastic, None)
    dqe = table.take("dqe", elastic, None)
    table.finish()
    return InitialData(pose, twist, qe, dqe)


def _parse_gravity(planar: bool) -> Callable[[_Ctx, str, Any], np.ndarray]:
    vector = Vector(3, Real(-MAX_GRAVITY, MAX_GRAVITY, unit="m/s^2"))

    def parse(ctx: _Ctx, key: str, value: Any) -> np.ndarray:
        g = vector(ctx, key, value)
        if planar and abs(g[2]) > PLANAR_TOL:
            ctx.fail(key, "out of the x-y plane of a planar system", value, "[gx, gy, 0]")
        return g

    parse.expected = vector.expected  # type: ignore[attr-defined]
    return parse


def _read_toml(path: Path, shown: str) -> dict[str, Any]:
    """Read and decode the file; syntax errors become ConfigError with line and column."""
    try:
        text = path.read_bytes().decode("utf-8")
    except FileNotFoundError:
        raise ConfigError(
            f"{shown}: (file): not found: {path.resolve()} (got {shown!r}; expected an existing TOML file)"
        ) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(
            _one_line(f"{shown}: (file): unreadable: {exc} (got {shown!r}; expected a UTF-8 TOML file)")
        ) from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        where = re.search(r"\(at line (\d+), column (\d+)\)", message)
        if where:
            line, col = int(where.group(1)), int(where.group(2))
            problem = message[: where.start()].strip()
            lines = text.splitlines()
            got = lines[line - 1].strip() if 0 < line <= len(lines) else ""
        else:
            line, col, problem, got = 0, 0, message, ""
        raise ConfigError(
            _one_line(
                f"{shown}:{line}:{col}: (syntax): invalid TOML at line {line}, column "
                f"{col}: {problem} (got {_show(got)}; expected TOML 1.0)"
            )
        ) from None


def read_spec(path: str | Path) -> SystemSpec:
    """Parse and validate the system file at ``path`` into a :class:`SystemSpec` (no model is built).

    Raises :class:`ConfigError` (one line, naming the file and the dotted key) on any problem.
    """
    path = Path(path)
    ctx = _Ctx(str(path), path.resolve().parent)
    top = _Table(ctx, "", _read_toml(path, str(path)))
    name = top.take("name", _NAME, path.stem)
    motion = top.take("motion", Text(("planar", "spatial")))
    planar = motion == "planar"
    gravity = top.take("gravity", _parse_gravity(planar), np.array([0.0, -9.81, 0.0] if planar else [0, 0, -9.81]))
    obj = _parse_object(top, planar)
    arms = tuple(
        _parse_arm(t, k, planar, isinstance(obj, ArticulatedSpec))
        for k, t in enumerate(_array_of_tables(ctx, top, "arms", 2))
    )
    names = [a.name for a in arms]
    for k, n in enumerate(names):
        if n in names[:k]:
            ctx.fail(f"arms[{k}].name", "duplicate arm name", n, "a name distinct from the other arms")
    initial = _parse_initial(top, planar, 3 if planar else 6)
    top.finish()
    return SystemSpec(str(path), path.resolve(), name, motion, gravity, obj, arms, initial)


# --------------------------------------------------------------------------------------------------------------
# building: SystemSpec -> CooperativeSystem
# --------------------------------------------------------------------------------------------------------------


def _urdf_names(ctx: _Ctx, arm: ArmSpec, path: Path) -> tuple[list[str], list[str]]:
    """Frame names (links and joints) and movable joint names of a URDF, for early did-you-mean checks."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        ctx.fail(f"{arm.key}.urdf", f"unreadable URDF {path}: {exc}", arm.urdf, "a valid URDF (XML) file")
    links = [e.get("name", "") for e in root.findall("link")]
    joints = [e.get("name", "") for e in root.findall("joint")]
    movable = [e.get("name", "") for e in root.findall("joint") if e.get("type") not in ("fixed", None)]
    return links + joints, movable


def _check_names(ctx: _Ctx, key: str, names: Sequence[str], options: Sequence[str], what: str) -> None:
    """Every name must be one of ``options`` (with a did-you-mean hint)."""
    for k, n in enumerate(names):
        if n not in options:
            ctx.fail(
                f"{key}[{k}]",
                f"no {what} '{n}' in the URDF" + _did_you_mean(n, options),
                n,
                f"one of {', '.join(options)}",
            )


def _build_arm(ctx: _Ctx, spec: ArmSpec, gravity: np.ndarray) -> Any:
    from coopdyn.arm import Arm

    path = spec.urdf_path
    if path is None:
        from coopdyn.robots import robot_urdf

        with ctx.blame(f"{spec.key}.urdf", spec.urdf, f"{ROBOT_PREFIX}<name> of a known robot"):
            path = Path(robot_urdf(spec.urdf[len(ROBOT_PREFIX) :].strip()))
    frames, movable = _urdf_names(ctx, spec, path)
    if spec.ee_frame not in frames:
        ctx.fail(
            f"{spec.key}.ee_frame",
            "no such link or joint in the URDF" + _did_you_mean(spec.ee_frame, frames),
            spec.ee_frame,
            f"a link of {path.name}",
        )
    _check_names(ctx, f"{spec.key}.passive", spec.passive, movable, "movable joint")
    _check_names(ctx, f"{spec.key}.joints", spec.joints or (), movable, "movable joint")
    with ctx.blame(spec.key, spec.urdf, "an arm that Pinocchio can build from these keys"):
        arm = Arm(
            path,
            spec.ee_frame,
            base=spec.base,
            passive=spec.passive,
            joints=spec.joints,
            gravity=gravity,
            name=spec.name,
        )
    if spec.q_guess is not None and len(spec.q_guess) != arm.nq:
        ctx.fail(
            f"{spec.key}.q_guess",
            f"wrong length {len(spec.q_guess)}",
            spec.q_guess,
            f"{arm.nq} joint values ({', '.join(arm.joint_names)})",
        )
    return arm


def _build_rigid(ctx: _Ctx, spec: RigidSpec) -> Any:
    from coopdyn.objects import RigidObject

    extra = {} if spec.pose is None else {"pose": spec.pose}
    if spec.mesh is not None:
        with ctx.blame(f"{spec.key}.mesh", str(spec.mesh), "a closed (watertight) mesh"):
            return RigidObject.from_mesh(spec.mesh, spec.density, **extra)
    with ctx.blame(spec.key, spec.mass, "a rigid body the object model accepts"):
        return RigidObject(spec.mass, com=spec.com, inertia=spec.inertia, size=spec.size, **extra)


def _build_section(ctx: _Ctx, key: str, spec: SectionSpec) -> Any:
    from coopdyn.flexible import sections

    d = spec.dims
    with ctx.blame(key, spec.dims, "a valid cross-section"):
        if spec.shape == "rectangle":
            return sections.rectangle(d["width"], d["height"])
        if spec.shape == "circle":
            return sections.circle(d["d"])
        if spec.shape == "tube":
            return sections.tube(d["d_out"], d["d_in"])
        return sections.explicit(d["A"], d["Iy"], d["Iz"], d["J"])


def _build_beam(ctx: _Ctx, spec: BeamSpec, planar: bool) -> Any:
    from coopdyn.objects import BeamObject

    kwargs: dict[str, Any] = {"planar": planar}
    for name in ("G", "nu", "n_elements", "n_modes", "max_frequency_hz", "damping_ratio"):
        if getattr(spec, name) is not None:
            kwargs[name] = getattr(spec, name)
    if spec.rayleigh is not None:
        kwargs["rayleigh"] = spec.rayleigh
    if spec.mesh is not None and spec.length is not None:
        kwargs["length"] = spec.length
    section = None if spec.section is None else _build_section(ctx, f"{spec.key}.section", spec.section)
    try:
        if spec.mesh is not None:
            obj = BeamObject.from_mesh(spec.mesh, spec.E, spec.rho, **kwargs)
        else:
            obj = BeamObject(spec.length, spec.E, spec.rho, section=section, **kwargs)
    except CoopdynError as exc:
        if spec.n_modes is not None and "n_modes" in str(exc):  # the model's "n_modes=... exceeds ..." error
            ctx.fail(f"{spec.key}.n_modes", _one_line(str(exc)), spec.n_modes,
                     "at most the number of elastic modes of the discretised beam (or more elements)")  # fmt: skip
        where = f"{spec.key}.mesh" if spec.mesh is not None else spec.key
        ctx.fail(where, f"{type(exc).__name__}: {exc}", str(spec.mesh or spec.length), "a beam the model accepts")
    except Exception as exc:  # numpy / scipy must not leak a bare traceback
        ctx.fail(spec.key, f"{type(exc).__name__} while building the beam: {exc}", spec.length, "a valid beam")
    return _mode_check(ctx, spec, obj)


def _mode_check(ctx: _Ctx, spec: BeamSpec, obj: Any) -> Any:
    """The built beam must have the requested number of modes."""
    if spec.n_modes is not None and obj.n_modes != spec.n_modes:
        ctx.fail(
            f"{spec.key}.n_modes",
            f"the beam model provides {obj.n_modes} modes",
            spec.n_modes,
            f"at most {obj.n_modes}",
        )
    return obj


def _build_object(ctx: _Ctx, spec: ObjectSpec, planar: bool) -> Any:
    if isinstance(spec, RigidSpec):
        return _build_rigid(ctx, spec)
    if isinstance(spec, BeamSpec):
        return _build_beam(ctx, spec, planar)
    from coopdyn.objects import ArticulatedObject

    parts = [_build_rigid(ctx, spec.part1), _build_rigid(ctx, spec.part2)]
    with ctx.blame(spec.key, "two parts", "an articulated object the model accepts"):
        return ArticulatedObject(parts[0], parts[1], spec.joint_pose, spec.stiffness, spec.damping, planar=planar)


def _check_grasp(ctx: _Ctx, spec: ArmSpec, obj: Any) -> None:
    """The grasp point must lie on the object (on its part, for an articulated object)."""
    point = spec.grasp[:3, 3]
    target, where = obj, "the object"
    if spec.part is not None:
        part = obj.parts[spec.part - 1]
        target, where = part, f"part {spec.part}"
        point = np.linalg.solve(part.pose, np.append(point, 1.0))[:3]  # part.contains works in the part frame
    with ctx.blame(f"{spec.key}.grasp", spec.grasp[:3, 3], f"a point on {where}"):
        inside = bool(target.contains(point, tol=1e-9))
    if not inside:
        ctx.fail(
            f"{spec.key}.grasp",
            f"grasp point outside {where}",
            spec.grasp[:3, 3],
            f"a point on {where} (object frame p, undeformed)",
        )


def _elastic(ctx: _Ctx, key: str, value: np.ndarray | None, n: int) -> np.ndarray | None:
    if value is not None and len(value) != n:
        ctx.fail(key, f"wrong length {len(value)}", value, f"{n} values (the object's elastic coordinates)")
    return value


def build(spec: SystemSpec) -> CooperativeSystem:
    """Construct the arms, the object and the system of a validated :class:`SystemSpec`.

    Closes the loops once (``initial_state()``) so that an unreachable initial pose is reported here.
    """
    from coopdyn.system import CooperativeSystem, InitialSpec

    ctx = _Ctx(spec.file, spec.source.parent)
    obj = _build_object(ctx, spec.object, spec.planar)
    arms = [_build_arm(ctx, a, spec.gravity) for a in spec.arms]
    for a in spec.arms:
        _check_grasp(ctx, a, obj)
    n = int(obj.n_modes)
    initial = InitialSpec(
        pose=spec.initial.pose,
        twist=spec.initial.twist,
        qe=_elastic(ctx, "initial.qe", spec.initial.qe, n),
        dqe=_elastic(ctx, "initial.dqe", spec.initial.dqe, n),
        q_guess=None if all(a.q_guess is None for a in spec.arms) else [a.q_guess for a in spec.arms],
    )
    with ctx.blame("arms", [a.name for a in spec.arms], "a consistent cooperative system"):
        system = CooperativeSystem(
            arms,
            obj,
            grasps=[a.grasp for a in spec.arms],
            selections=[a.constraint for a in spec.arms],
            gravity=spec.gravity,
            motion=spec.motion,
            initial=initial,
            name=spec.name,
            source=spec.source,
        )
    with ctx.blame("initial.pose", spec.initial.pose[:3, 3], "a pose every arm reaches (with arms[*].q_guess)"):
        system.initial_state()
    return system


def load(path: str | Path) -> CooperativeSystem:
    """Read, validate and build the cooperative system described by the TOML file at ``path``.

    Relative paths inside the file (URDFs, meshes) are relative to the file's folder. Raises
    :class:`coopdyn.errors.ConfigError` with a one-line message
    ``<file>: <dotted.key>: <problem> (got <value>; expected <what>)`` on any problem.
    """
    return build(read_spec(path))
