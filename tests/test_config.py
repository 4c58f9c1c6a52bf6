"""System files: the case files load, and every kind of bad input gives a one-line ConfigError naming file and key.

Bad inputs are made by mutating a parsed case file and writing it back (``_dumps``) into ``tmp_path``; relative
URDF paths are rewritten as absolute so that the copy still finds them. Cases that need the built models (arms,
objects, system) are skipped until those modules exist; parsing-stage cases run with :func:`read_spec` alone.
"""

from __future__ import annotations

import copy
import importlib.util
import json
import math
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coopdyn import config
from coopdyn.errors import ConfigError, CoopdynError

CASES_DIR = Path(__file__).resolve().parents[1] / "models" / "cases"
CASES = ("rigid", "flexible", "articulated", "spatial_ur5_beam")
MODULES = ("coopdyn.arm", "coopdyn.objects", "coopdyn.system", "coopdyn.robots", "coopdyn.flexible.sections")
HAVE_MODELS = all(importlib.util.find_spec(m) is not None for m in MODULES)
needs_models = pytest.mark.skipif(not HAVE_MODELS, reason="arm/objects/system modules not there yet")
DELETE = object()


# ------------------------------------------------------------------------------------------------ helpers


def _toml_value(v: Any) -> str:
    """TOML text of a value (inline tables and arrays only; enough for these files)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v == math.inf else "-inf" if v == -math.inf else repr(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)


def _dumps(data: dict[str, Any]) -> str:
    """A TOML document holding ``data`` (every top-level key as one inline value)."""
    return "".join(f"{json.dumps(k)} = {_toml_value(v)}\n" for k, v in data.items())


def _case(name: str) -> dict[str, Any]:
    """Parsed case file, with relative URDF paths made absolute."""
    data = tomllib.loads((CASES_DIR / f"{name}.toml").read_text())
    for arm in data.get("arms", []):
        if not arm["urdf"].startswith(config.ROBOT_PREFIX):
            arm["urdf"] = str((CASES_DIR / arm["urdf"]).resolve())
    return data


def _set(data: dict[str, Any], path: tuple, value: Any) -> None:
    """Set (or delete, with DELETE) the item at ``path`` in nested dicts/lists."""
    node = data
    for part in path[:-1]:
        node = node[part]
    if value is DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value


def _loader() -> Callable[[Path], Any]:
    return config.load if HAVE_MODELS else config.read_spec


def _write(tmp_path: Path, data: dict[str, Any], name: str = "bad_case.toml") -> Path:
    path = tmp_path / name
    path.write_text(_dumps(data))
    return path


def _assert_config_error(path: Path, key: str, load: Callable[[Path], Any]) -> ConfigError:
    with pytest.raises(ConfigError) as info:
        load(path)
    message = str(info.value)
    assert "\n" not in message, message
    assert message.startswith(f"{path}: "), message
    assert f": {key}" in message, f"expected key {key!r} in: {message}"
    assert "(got " in message and "expected " in message, message
    return info.value


# ------------------------------------------------------------------------------------------------ case files


@pytest.mark.parametrize("name", CASES)
def test_case_file_parses(name: str) -> None:
    spec = config.read_spec(CASES_DIR / f"{name}.toml")
    assert len(spec.arms) == 2
    assert spec.motion == ("spatial" if name.startswith("spatial") else "planar")
    assert spec.initial.pose.shape == (4, 4)


def test_paper_scene() -> None:
    """The three paper cases use exactly the scene of the design notes."""
    for name in CASES[:3]:
        spec = config.read_spec(CASES_DIR / f"{name}.toml")
        np.testing.assert_array_equal(spec.gravity, [0.0, -9.81, 0.0])
        np.testing.assert_array_equal(spec.arms[0].base, np.eye(4))
        np.testing.assert_array_equal(spec.arms[1].base[:3, 3], [1.2, 0.0, 0.0])
        np.testing.assert_array_equal(spec.arms[1].base[:3, :3], np.eye(3))
        np.testing.assert_array_equal(spec.initial.pose[:3, 3], [0.6, 0.7, 0.0])
        np.testing.assert_array_equal(spec.initial.pose[:3, :3], np.eye(3))
        np.testing.assert_allclose(spec.arms[0].grasp[:3, 3], [-0.3, 0.0, 0.0])
        np.testing.assert_allclose(spec.arms[0].grasp[:3, :3], np.eye(3))
        np.testing.assert_allclose(spec.arms[1].grasp[:3, 3], [0.3, 0.0, 0.0])
        np.testing.assert_allclose(spec.arms[1].grasp[:3, :3], np.diag([-1.0, -1.0, 1.0]), atol=1e-15)
        assert spec.arms[0].q_guess[1] < 0 < spec.arms[1].q_guess[1]  # elbow up
        assert all(a.constraint == "planar" and a.ee_frame == "tool" for a in spec.arms)


def test_paper_objects() -> None:
    rigid = config.read_spec(CASES_DIR / "rigid.toml").object
    assert rigid.mass == 2.0 and rigid.inertia[2, 2] == 0.05
    beam = config.read_spec(CASES_DIR / "flexible.toml")
    assert (beam.object.length, beam.object.E, beam.object.rho, beam.object.n_modes) == (0.6, 70e9, 2700.0, 22)
    assert beam.object.section.dims == {"width": 0.005, "height": 0.02}
    assert [a.passive for a in beam.arms] == [("joint3",), ("joint1", "joint3")]
    art = config.read_spec(CASES_DIR / "articulated.toml").object
    np.testing.assert_array_equal(np.diag(art.stiffness), [2e4, 2e4, 50.0])
    np.testing.assert_array_equal(np.diag(art.damping), [5.0, 5.0, 0.02])
    np.testing.assert_array_equal(art.part1.pose[:3, 3], [-0.15, 0, 0])
    np.testing.assert_array_equal(art.part2.pose[:3, 3], [0.15, 0, 0])


EXPECTED = {  # name -> (dim, n_modes, n_actuated, classification)
    "rigid": (3, 0, 6, "rigid"),
    "flexible": (3, 22, 3, "flexible"),
    "articulated": (3, 3, 6, "articulated"),
    "spatial_ur5_beam": (6, 20, 12, "flexible"),
}


@needs_models
@pytest.mark.parametrize("name", CASES)
def test_case_file_loads(name: str) -> None:
    system = config.load(CASES_DIR / f"{name}.toml")
    dim, n_modes, n_actuated, kind = EXPECTED[name]
    assert (system.dim, system.n_modes, system.n_actuated) == (dim, n_modes, n_actuated)
    state = system.initial_state()
    assert system.closure_residual(state) < 1e-9
    np.testing.assert_allclose(state.pose, config.read_spec(CASES_DIR / f"{name}.toml").initial.pose)
    assert system.classify(state) == kind
    assert system.source == (CASES_DIR / f"{name}.toml").resolve()


@needs_models
def test_paper_elbow_up_branches() -> None:
    """IK lands on the elbow-up branches the seeds select (q2 < 0 for arm 1, q2 > 0 for arm 2)."""
    system = config.load(CASES_DIR / "rigid.toml")
    q1, q2 = system.split_joints(system.initial_state().q)
    np.testing.assert_allclose(q1, [2.2142974, -np.pi / 2, -0.6435011], atol=1e-6)
    np.testing.assert_allclose(q2, [0.9272952, np.pi / 2, 0.6435011], atol=1e-6)


@needs_models
def test_flexible_case_actuation() -> None:
    system = config.load(CASES_DIR / "flexible.toml")
    assert [arm.joint_names[i] for arm in system.arms for i in arm.actuated] == ["joint1", "joint2", "joint2"]
    assert system.object.frequencies_hz.shape == (22,)


@needs_models
def test_spatial_case_far_from_singularities() -> None:
    system = config.load(CASES_DIR / "spatial_ur5_beam.toml")
    state = system.initial_state()
    for arm, q in zip(system.arms, system.split_joints(state.q), strict=True):
        s = np.linalg.svd(arm.terms(q, np.zeros(arm.nv)).J, compute_uv=False)
        assert s[-1] > 0.15, s


# ------------------------------------------------------------------------------------------------ bad inputs

R = "rigid"
F = "flexible"
A = "articulated"
S = "spatial_ur5_beam"
PI = math.pi
BOX_INERTIA = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 3.0]]

# (case, path, new value or DELETE, dotted key expected in the message)
PARSE_CASES: list[tuple[str, tuple, Any, str]] = [
    (R, ("object", "mass"), -1.0, "object.mass"),
    (R, ("object", "mass"), math.nan, "object.mass"),
    (R, ("object", "mass"), "2.0", "object.mass"),
    (R, ("object", "mass"), DELETE, "object.mass"),
    (R, ("object", "mass"), 1e300, "object.mass"),
    (R, ("object", "izz"), 0.0, "object.izz"),
    (R, ("object", "izz"), -0.05, "object.izz"),
    (R, ("object", "inertia"), BOX_INERTIA, "object.izz"),  # conflicts with izz
    (R, ("object", "type"), "rigd", "object.type"),
    (R, ("object", "type"), DELETE, "object.type"),
    (R, ("object", "com"), [0.0, 0.0, math.inf], "object.com[2]"),
    (R, ("object", "size"), [0.6, 0.05], "object.size"),
    (R, ("object", "size"), [0.6, -0.05, 0.02], "object.size[1]"),
    (R, ("object", "colour"), "red", "object.colour"),
    (R, ("object", "density"), 2700.0, "object.density"),
    (R, ("object", "mesh"), "no_such_mesh.stl", "object.mesh"),  # mass and mesh conflict
    (R, ("object",), DELETE, "object"),
    (R, ("object",), 3.0, "object"),
    (R, ("motion",), "plane", "motion"),
    (R, ("motion",), DELETE, "motion"),
    (R, ("gravity",), [0.0, -9.81, 1.0], "gravity"),
    (R, ("gravity",), [0.0, math.nan, 0.0], "gravity[1]"),
    (R, ("gravity",), [0.0, -9.81], "gravity"),
    (R, ("gravity",), "down", "gravity"),
    (R, ("gravty",), [0.0, -9.81, 0.0], "gravty"),
    (R, ("name",), 12, "name"),
    (R, ("arms",), DELETE, "arms"),
    (R, ("arms", 0, "urdf"), "missing.urdf", "arms[0].urdf"),
    (R, ("arms", 0, "urdf"), DELETE, "arms[0].urdf"),
    (R, ("arms", 0, "urdf"), "example-robot-data:", "arms[0].urdf"),
    (R, ("arms", 1, "ee_frame"), 3, "arms[1].ee_frame"),
    (R, ("arms", 1, "ee_frame"), "", "arms[1].ee_frame"),
    (R, ("arms", 0, "constraint"), "weld", "arms[0].constraint"),
    (R, ("arms", 1, "constraint"), "point", "arms[1].constraint"),
    (R, ("arms", 1, "constraint"), "hinge", "arms[1].constraint"),
    (R, ("arms", 0, "constraint"), [[1.0, 0.0, 0.0]] * 6, "arms[0].constraint"),  # rank 1, out of plane
    (R, ("arms", 0, "base"), {"xyz": [0.0, 0.0, 0.0], "rpy": [0.1, 0.0, 0.0]}, "arms[0].base"),
    (R, ("arms", 0, "base"), {"xyz": [0.0, 0.0, 0.1]}, "arms[0].base"),
    (R, ("arms", 0, "base"), [0.0, 0.0, 0.0], "arms[0].base"),
    (R, ("arms", 1, "grasp", "xyz"), [0.3, 0.0], "arms[1].grasp.xyz"),
    (R, ("arms", 1, "grasp", "xyz"), [math.nan, 0.0, 0.0], "arms[1].grasp.xyz[0]"),
    (R, ("arms", 1, "grasp", "rpy"), [0.0, PI / 2, PI], "arms[1].grasp"),
    (R, ("arms", 1, "grasp", "xzy"), [0.3, 0.0, 0.0], "arms[1].grasp.xzy"),
    (R, ("arms", 0, "grasp"), DELETE, "arms[0].grasp"),
    (R, ("arms", 0, "passive"), "joint3", "arms[0].passive"),
    (R, ("arms", 0, "passive"), ["joint3", "joint3"], "arms[0].passive"),
    (R, ("arms", 0, "passive"), [3], "arms[0].passive[0]"),
    (R, ("arms", 0, "q_guess"), [2.2, math.nan, -0.6], "arms[0].q_guess[1]"),
    (R, ("arms", 0, "q_guess"), [], "arms[0].q_guess"),
    (R, ("arms", 0, "part"), 1, "arms[0].part"),
    (R, ("arms", 1, "name"), "arm1", "arms[1].name"),
    (R, ("arms", 1, "elbow"), "up", "arms[1].elbow"),
    (R, ("initial",), DELETE, "initial"),
    (R, ("initial", "pose"), DELETE, "initial.pose"),
    (R, ("initial", "pose", "rpy"), [0.0, 0.2, 0.0], "initial.pose"),
    (R, ("initial", "twist"), [0.0] * 6, "initial.twist"),
    (R, ("initial", "twist"), [0.0, 0.0, 1e9], "initial.twist[2]"),
    (F, ("object", "E"), 0.0, "object.E"),
    (F, ("object", "E"), -70e9, "object.E"),
    (F, ("object", "E"), DELETE, "object.E"),
    (F, ("object", "rho"), -2700.0, "object.rho"),
    (F, ("object", "nu"), 0.7, "object.nu"),
    (F, ("object", "G"), 26e9, "object.G"),  # conflicts with nu
    (F, ("object", "length"), math.inf, "object.length"),
    (F, ("object", "length"), 0.0, "object.length"),
    (F, ("object", "section", "shape"), "square", "object.section.shape"),
    (F, ("object", "section", "width"), DELETE, "object.section.width"),
    (F, ("object", "section"), {"shape": "tube", "d_out": 0.02, "d_in": 0.03}, "object.section.d_in"),
    (F, ("object", "section"), {"shape": "circle", "diameter": 0.02}, "object.section.d"),
    (F, ("object", "section"), {"shape": "explicit", "A": 1e-4, "Iy": 1e-9, "Iz": 1e-9, "J": 5e-9}, "object.section.J"),
    (F, ("object", "n_elements"), 0, "object.n_elements"),
    (F, ("object", "n_elements"), 2.5, "object.n_elements"),
    (F, ("object", "n_modes"), True, "object.n_modes"),
    (F, ("object", "damping_ratio"), -0.1, "object.damping_ratio"),
    (F, ("object", "rayleigh"), [0.1, 1e-5], "object.rayleigh"),  # conflicts with damping_ratio
    (F, ("object", "izz"), 0.05, "object.izz"),
    (F, ("arms", 1, "passive"), ["joint1", 2], "arms[1].passive[1]"),
    (A, ("object", "stiffness"), [1.0, 1.0], "object.stiffness"),
    (A, ("object", "stiffness"), [2e4, -1.0, 50.0], "object.stiffness"),
    (A, ("object", "damping"), [[5.0, 1.0, 0.0], [0.0, 5.0, 0.0], [0.0, 0.0, 0.02]], "object.damping"),
    (A, ("object", "damping"), [5.0, 5.0, -0.02], "object.damping"),
    (A, ("object", "part1"), DELETE, "object.part1"),
    (A, ("object", "part2", "pose"), {"rpy": [0.0, 0.3, 0.0]}, "object.part2.pose"),
    (A, ("object", "part2", "mass"), 0.0, "object.part2.mass"),
    (A, ("object", "part1", "inertia"), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], "object.part1.inertia"),
    (A, ("object", "joint_pose"), DELETE, "object.joint_pose"),
    (A, ("arms", 1, "part"), 3, "arms[1].part"),
    (A, ("arms", 0, "part"), DELETE, "arms[0].part"),
    (S, ("arms", 0, "constraint"), "planer", "arms[0].constraint"),
    (S, ("initial", "twist"), [0.0, 0.0, 0.0], "initial.twist"),
    (S, ("object", "section", "height"), -0.01, "object.section.height"),
]

BUILD_CASES: list[tuple[str, tuple, Any, str]] = [
    (R, ("arms", 1, "grasp", "xyz"), [0.5, 0.0, 0.0], "arms[1].grasp"),
    (R, ("arms", 0, "grasp", "xyz"), [0.0, 0.2, 0.0], "arms[0].grasp"),
    (R, ("arms", 0, "q_guess"), [2.2, -1.6], "arms[0].q_guess"),
    (R, ("arms", 0, "ee_frame"), "tol", "arms[0].ee_frame"),
    (R, ("arms", 0, "passive"), ["joint4"], "arms[0].passive[0]"),
    (R, ("arms", 0, "passive"), ["joint1", "joint2", "joint3"], "arms[0]"),
    (R, ("arms", 0, "joints"), ["joint1", "jiont2"], "arms[0].joints[1]"),
    (R, ("initial", "pose", "xyz"), [5.0, 5.0, 0.0], "initial.pose"),
    (F, ("object", "n_modes"), 500, "object.n_modes"),
    (F, ("initial", "qe"), [0.0, 0.0, 0.0], "initial.qe"),
    (F, ("arms", 0, "grasp", "xyz"), [-0.4, 0.0, 0.0], "arms[0].grasp"),
    (A, ("arms", 0, "part"), 2, "arms[0].grasp"),  # (-0.3, 0) is not on part 2
    (A, ("initial", "dqe"), [0.0], "initial.dqe"),
    (S, ("arms", 0, "urdf"), "example-robot-data:ur55", "arms[0].urdf"),
    (S, ("arms", 1, "q_guess"), [0.0] * 7, "arms[1].q_guess"),
]


def _id(case: tuple[str, tuple, Any, str]) -> str:
    value = "DELETE" if case[2] is DELETE else _toml_value(case[2])
    return f"{case[0]}:{'.'.join(map(str, case[1]))}={value[:30]}"


@pytest.mark.parametrize("case", PARSE_CASES, ids=_id)
def test_bad_input_parse(case: tuple[str, tuple, Any, str], tmp_path: Path) -> None:
    name, path, value, key = case
    data = _case(name)
    _set(data, path, value)
    _assert_config_error(_write(tmp_path, data), key, _loader())


@needs_models
@pytest.mark.parametrize("case", BUILD_CASES, ids=_id)
def test_bad_input_build(case: tuple[str, tuple, Any, str], tmp_path: Path) -> None:
    name, path, value, key = case
    data = _case(name)
    _set(data, path, value)
    _assert_config_error(_write(tmp_path, data), key, config.load)


def test_fewer_than_two_arms(tmp_path: Path) -> None:
    data = _case(R)
    data["arms"] = data["arms"][:1]
    _assert_config_error(_write(tmp_path, data), "arms", config.read_spec)


def test_unknown_key_suggests(tmp_path: Path) -> None:
    data = _case(R)
    data["object"]["mas"] = data["object"].pop("mass")
    error = _assert_config_error(_write(tmp_path, data), "object.mas", config.read_spec)
    assert "did you mean 'mass'" in str(error)


def test_inertia_triangle_inequality(tmp_path: Path) -> None:
    data = _case(R)
    del data["object"]["izz"]
    data["object"]["inertia"] = BOX_INERTIA
    error = _assert_config_error(_write(tmp_path, data), "object.inertia", config.read_spec)
    assert "triangle" in str(error)


def test_inertia_not_symmetric(tmp_path: Path) -> None:
    data = _case(R)
    del data["object"]["izz"]
    data["object"]["inertia"] = [[1.0, 0.1, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    _assert_config_error(_write(tmp_path, data), "object.inertia", config.read_spec)


def test_missing_mesh_names_resolved_path(tmp_path: Path) -> None:
    data = _case(F)
    del data["object"]["section"]
    data["object"]["mesh"] = "beam.stl"
    error = _assert_config_error(_write(tmp_path, data), "object.mesh", config.read_spec)
    assert str(tmp_path / "beam.stl") in str(error)


def test_missing_urdf_names_resolved_path(tmp_path: Path) -> None:
    data = _case(R)
    data["arms"][1]["urdf"] = "../robots/arm.urdf"
    error = _assert_config_error(_write(tmp_path, data), "arms[1].urdf", config.read_spec)
    assert str((tmp_path / "../robots/arm.urdf").resolve()) in str(error)


@needs_models
def test_invalid_urdf_file(tmp_path: Path) -> None:
    (tmp_path / "broken.urdf").write_text("<robot name='x'><link name='a'></robot>")
    data = _case(R)
    data["arms"][0]["urdf"] = "broken.urdf"
    _assert_config_error(_write(tmp_path, data), "arms[0].urdf", config.load)


def test_syntax_error_has_line_and_column(tmp_path: Path) -> None:
    text = (CASES_DIR / "rigid.toml").read_text().replace("mass = 2.0", "mass = ", 1)
    path = tmp_path / "syntax.toml"
    path.write_text(text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if t.startswith("mass = "))
    with pytest.raises(ConfigError) as info:
        config.read_spec(path)
    message = str(info.value)
    assert message.startswith(f"{path}:{line}:") and f"line {line}" in message and "\n" not in message


def test_duplicate_key_is_a_syntax_error(tmp_path: Path) -> None:
    path = tmp_path / "dup.toml"
    path.write_text('motion = "planar"\nmotion = "spatial"\n')
    with pytest.raises(ConfigError, match=r"dup\.toml:2:.*invalid TOML"):
        config.read_spec(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"nothing_here\.toml.*not found"):
        config.read_spec(tmp_path / "nothing_here.toml")


def test_not_utf8(tmp_path: Path) -> None:
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'name = "\xe9"\n')
    with pytest.raises(ConfigError, match=r"latin1\.toml"):
        config.read_spec(path)


def test_izz_shorthand_is_a_lamina(tmp_path: Path) -> None:
    spec = config.read_spec(CASES_DIR / "rigid.toml")
    np.testing.assert_array_equal(spec.object.inertia, np.diag([0.025, 0.025, 0.05]))


def test_size_alone_gives_box_inertia(tmp_path: Path) -> None:
    data = _case(R)
    del data["object"]["izz"]
    spec = config.read_spec(_write(tmp_path, data))
    np.testing.assert_allclose(spec.object.inertia, config.box_inertia(2.0, np.array([0.6, 0.05, 0.02])))


def test_full_matrix_stiffness_and_defaults(tmp_path: Path) -> None:
    data = _case(A)
    data["object"]["stiffness"] = np.diag([2e4, 2e4, 50.0]).tolist()
    for arm in data["arms"]:
        del arm["name"], arm["constraint"], arm["passive"]
    del data["gravity"], data["initial"]["twist"]
    spec = config.read_spec(_write(tmp_path, data))
    np.testing.assert_array_equal(spec.object.stiffness, np.diag([2e4, 2e4, 50.0]))
    assert [a.name for a in spec.arms] == ["arm1", "arm2"]
    assert all(a.constraint == "planar" and a.passive == () for a in spec.arms)
    np.testing.assert_array_equal(spec.gravity, [0.0, -9.81, 0.0])


def test_rpy_convention() -> None:
    """URDF convention R = Rz(yaw) Ry(pitch) Rx(roll), checked against Pinocchio's own."""
    pin = pytest.importorskip("pinocchio")
    rpy = np.array([0.3, -0.7, 2.1])
    np.testing.assert_allclose(config.rpy_matrix(rpy), pin.rpy.rpyToMatrix(rpy), atol=1e-15)


# ------------------------------------------------------------------------------------------------ fuzzing

BAD_VALUES = st.sampled_from(
    [
        math.nan,
        math.inf,
        -math.inf,
        -1.0,
        0.0,
        1e300,
        -1e300,
        10**30,
        -(10**30),
        "text",
        "",
        True,
        [],
        {},
        [1, 2],
        [[1.0]],
        {"xyz": [0, 0]},
        0.5,
        7,
    ]
)


def _leaves(node: Any, path: tuple = ()) -> list[tuple]:
    """Paths of every value (tables, arrays and scalars) inside ``node``."""
    out = [path] if path else []
    if isinstance(node, dict):
        for k, v in node.items():
            out += _leaves(v, (*path, k))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            out += _leaves(v, (*path, k))
    return out


@st.composite
def _mutated(draw: st.DrawFn) -> dict[str, Any]:
    data = copy.deepcopy(_BASES[draw(st.sampled_from(CASES))])
    for _ in range(draw(st.integers(1, 3))):
        paths = _leaves(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = data
        for part in path[:-1]:
            parent = parent[part]
        if isinstance(parent, dict) and draw(st.booleans()):
            del parent[path[-1]]
        else:
            parent[path[-1]] = copy.deepcopy(draw(BAD_VALUES))  # values are shared objects
    return data


_BASES = {name: _case(name) for name in CASES}


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=_mutated())
def test_random_mutations_give_coopdyn_errors_only(data: dict[str, Any], tmp_path: Path) -> None:
    path = _write(tmp_path, data, "fuzz.toml")
    try:
        _loader()(path)
    except ConfigError as error:
        assert "\n" not in str(error) and str(error).startswith(f"{path}: "), str(error)
    except CoopdynError:
        pass


# ------------------------------------------------------------------------------------------------ meshes


def _box_stl(tmp_path: Path, extents: tuple[float, float, float]) -> str:
    trimesh = pytest.importorskip("trimesh")
    trimesh.creation.box(extents=extents).export(tmp_path / "box.stl")
    return "box.stl"


@needs_models
def test_rigid_object_from_mesh(tmp_path: Path) -> None:
    data = _case(R)
    for k in ("mass", "izz", "com", "size"):
        del data["object"][k]
    data["object"].update(mesh=_box_stl(tmp_path, (0.6, 0.05, 0.02)), density=2700.0)
    system = config.load(_write(tmp_path, data))
    assert system.object.mass == pytest.approx(2700.0 * 0.6 * 0.05 * 0.02, rel=1e-6)  # STL stores float32


@needs_models
def test_beam_from_mesh(tmp_path: Path) -> None:
    data = _case(F)
    del data["object"]["section"], data["object"]["length"]
    data["object"]["mesh"] = _box_stl(tmp_path, (0.6, 0.005, 0.02))
    system = config.load(_write(tmp_path, data))
    assert system.object.length == pytest.approx(0.6, rel=1e-6)  # STL stores float32
    assert system.n_modes == 22


@needs_models
def test_beam_mesh_length_mismatch(tmp_path: Path) -> None:
    data = _case(F)
    del data["object"]["section"]
    data["object"].update(mesh=_box_stl(tmp_path, (0.6, 0.005, 0.02)), length=0.7)
    _assert_config_error(_write(tmp_path, data), "object.mesh", config.load)


# ------------------------------------------------------------------------------------------------ the schema docs


def _doc_examples() -> list[str]:
    text = (CASES_DIR.parents[1] / "docs" / "schema.md").read_text()
    blocks = text.split("```toml\n")[1:]
    return [b.split("```")[0] for b in blocks if "motion =" in b]


@needs_models
@pytest.mark.parametrize("index", range(4))
def test_schema_doc_examples_load(index: int, tmp_path: Path) -> None:
    """Every complete example of docs/schema.md loads (run from a copy of models/cases' neighbourhood)."""
    examples = _doc_examples()
    assert len(examples) == 4
    (tmp_path / "planar_3r").symlink_to(CASES_DIR.parent / "planar_3r")
    (tmp_path / "cases").mkdir()
    path = tmp_path / "cases" / "example.toml"
    path.write_text(examples[index])
    system = config.load(path)
    assert system.closure_residual(system.initial_state()) < 1e-9
