"""The documentation's tutorials run and say what their pages say; the pages' figures and commands exist."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
TUTORIALS = ROOT / "docs" / "tutorials"
FIGURES = TUTORIALS / "figures"


def _run(name: str, out: Path) -> dict:
    spec = importlib.util.spec_from_file_location(f"tutorial_{name}", TUTORIALS / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    result = module.main(out)
    for figure in result["figures"]:
        path = out / figure
        assert path.is_file() and path.stat().st_size > 1000, path
    return result


def test_rigid_tutorial(tmp_path):
    r = _run("rigid", tmp_path)
    assert r["Ws_shape"] == (3, 6) and r["rank"] == 3 and r["kind"] == "rigid" and r["redundancy"] == 3
    assert r["basis_shape"] == (6, 3)
    assert r["Ws_basis_max"] < 1e-10  # Λ really spans the null space of W_s
    # F_int = [0, 100, 0] is arm 1's internal grasp wrench: its wrench changes by exactly that...
    np.testing.assert_allclose(r["delta_arm1"], [0.0, 100.0, 0.0], atol=1e-9)
    # ...and arm 2 balances it: -100 N, plus 60 N·m for the couple of the two forces 0.6 m apart.
    np.testing.assert_allclose(r["delta_arm2"], [0.0, -100.0, 60.0], atol=1e-9)
    np.testing.assert_allclose(r["direct_back"], [0.0, 1.0, 0.0], atol=1e-10)
    assert not np.allclose(r["tau_plain"], r["tau_loaded"])
    assert r["tracking_error"] < 1e-8  # the model is exact: computed torque tracks to integration accuracy
    np.testing.assert_allclose(r["final_position"], [0.6, 0.8, 0.0], atol=1e-8)
    assert r["closure_max"] < 1e-9
    np.testing.assert_allclose(r["internal_fy"], 100.0, atol=1e-6)  # F_int held along the whole lift


def test_flexible_tutorial(tmp_path):
    r = _run("flexible", tmp_path)
    assert r["Ws_shape"] == (25, 3) and r["kind"] == "flexible"
    np.testing.assert_allclose(r["frequencies_hz"][0], 72.68, atol=0.01)
    # Rayleigh beam vs Euler–Bernoulli: slightly lower (rotary inertia), by less than 0.1 %.
    ratio = r["bending_hz"] / r["bending_analytic_hz"]
    assert np.all(ratio < 1.0) and np.all(ratio > 0.999)
    assert np.all(np.diff(ratio) < 0)  # the rotary-inertia effect grows with the mode number
    # Axial modes: linear elements, consistent mass -> too stiff by about (k h)^2 / 24.
    h = 0.6 / 20
    k = np.arange(1, 4) * np.pi / 0.6
    np.testing.assert_allclose(r["axial_hz"] / r["axial_analytic_hz"] - 1, (k * h) ** 2 / 24, rtol=0.02)
    # Static equilibrium: nothing accelerates, the beam sags below its ends.
    assert np.abs(r["rest_dtwist"]).max() < 1e-8 and np.abs(r["rest_ddqe"]).max() < 1e-8
    assert -1e-3 < r["sag"] < -5e-4
    # ...by as much as beam theory says: 5 w L^4 / 384 EI (pinned) + M L^2 / 8 EI (the grasps' end moments).
    np.testing.assert_allclose(-r["sag"], r["beam_theory_sag"], rtol=0.01)
    assert np.abs(r["step_dtwist"]).max() > 1e-3
    assert r["reduced_shapes"] == ((3, 3), (3, 3), (3,))
    # The step makes the held beam ring at its first in-system frequency (eq. (24) linearised).
    first_elastic = r["held_hz"][r["held_hz"] > 10][0]
    assert 70 < first_elastic < 90
    assert abs(r["vibration_hz"] / first_elastic - 1) < 0.03
    assert 1e-7 < r["ringing_amplitude"] < 1e-5
    assert r["closure_max"] < 1e-9 and r["method"] == "Radau"


def test_articulated_tutorial(tmp_path):
    r = _run("articulated", tmp_path)
    assert r["Ws_shape"] == (6, 6) and r["rank"] == 6 and r["kind"] == "articulated"
    assert r["Ws_condition"] < 1e3
    np.testing.assert_allclose(r["frequencies_hz"], [18.13, 31.83, 63.01], atol=0.01)
    assert r["pd_max_qe"][2] > 5e-3  # the joint PD lets the elastic joint flex by several mrad
    assert r["ct_max_qe"].max() < 1e-9  # the inverse model keeps it undeformed
    assert r["suppression_factor"] > 1e6
    assert r["ct_tracking_error"] < 1e-8 < r["pd_tracking_error"]
    # After a knock, dθ follows the commanded q̈ = -400 q - 40 q̇ exactly: v0 t exp(-20 t).
    assert r["knock_error"] < 1e-7
    np.testing.assert_allclose(r["knock_max"], 0.5 / (20 * np.e), rtol=1e-3)
    assert r["knock_other_max"] < 1e-9 and r["knock_final"] < 1e-5


def test_spatial_tutorial(tmp_path):
    r = _run("spatial", tmp_path)
    assert (r["dim"], r["n_modes"], r["n_actuated"]) == (6, 20, 12)
    assert r["Ws_shape"] == (26, 12) and r["rank"] == 12 and r["kind"] == "flexible"
    assert r["closure"] < 1e-9
    np.testing.assert_allclose(r["direct_back"], [0, 0, 1, 0, 0, 0], atol=1e-8)
    # Mean axes: the elastic accelerations exert no resultant on the floating frame, so the grasp wrenches
    # add up to m (a - g) and to no moment about p.
    np.testing.assert_allclose(r["resultant_force"], r["expected_force"], atol=1e-9)
    np.testing.assert_allclose(r["expected_force"], [0.0, 0.0, 0.486 * 10.81], rtol=1e-9)
    assert np.abs(r["resultant_moment"]).max() < 1e-9
    # The symmetric scene: both arms need the same joint torques.
    np.testing.assert_allclose(r["tau_lift"][:6], r["tau_lift"][6:], atol=1e-8)
    assert np.abs(r["ddqe"]).max() > 1.0  # the undeformed beam starts to sag
    assert np.abs(r["rest_accelerations"]).max() < 1e-7
    assert r["refused_ddqe"]
    assert r["reduced_shapes"] == ((6, 6), (6, 12))


PAGES = sorted((ROOT / "docs").rglob("*.md"))


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT / "docs")))
def test_page_figures_exist(page):
    text = page.read_text()
    for target in re.findall(r"!\[[^\]]*\]\(([^)\s]+)\)", text):
        assert (page.parent / target).resolve().is_file(), f"{page.name}: missing figure {target}"
    for snippet in re.findall(r'--8<-- "([^"]+)"', text):
        assert (ROOT / snippet).is_file(), f"{page.name}: missing snippet {snippet}"


def test_tutorial_pages_show_their_figures():
    for name in ("rigid", "flexible", "articulated", "spatial"):
        text = (TUTORIALS / f"{name}.md").read_text()
        assert f'--8<-- "docs/tutorials/{name}.py"' in text
        shown = re.findall(r"!\[[^\]]*\]\(figures/([^)\s]+)\)", text)
        assert shown, name
        script = (TUTORIALS / f"{name}.py").read_text()
        for figure in shown:
            assert figure in script, f"{name}.md shows {figure}, which {name}.py does not write"


def test_figures_fit_the_size_budget():
    sizes = {path.name: path.stat().st_size for path in FIGURES.glob("*.png")}
    assert sizes, "no figures committed"
    assert max(sizes.values()) < 150_000, sizes
    assert sum(sizes.values()) < 1_500_000, sizes


def test_readme_test_command_is_ci():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", readme, re.S).group(1).strip().splitlines()
    ci = [line for line in (ROOT / ".ci" / "run").read_text().splitlines() if line.strip()]
    assert len(block) == 2
    assert block[1].strip() == ci[-1].strip()
