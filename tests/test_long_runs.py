"""Long runs stay right: 10 s of each paper case, a beam 100 times stiffer, and a run that meets a singularity.

Each case runs ``coopdyn reproduce``'s scenario (static equilibrium, a 10 cm lift in 1 s, then holding) for 10 s:
the loops stay closed below 1e-8 m and the energy balance E(t) − E(0) = ∫ τ·q̇_a dt − ∫ q̇_eᵀ D q̇_e dt holds to 1e-6
of the work done.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import coopdyn
from coopdyn import reproduce

CASES = Path(__file__).resolve().parent.parent / "models" / "cases"


def energy_balance_error(trajectory) -> float:
    change = trajectory.energy - trajectory.energy[0]
    return float(np.max(np.abs(change - (trajectory.work - trajectory.dissipated))))


@pytest.mark.parametrize("case", ["rigid", "articulated", "flexible"])
def test_ten_second_run(case):
    system = coopdyn.load(CASES / f"{case}.toml")
    state, tau_fn = reproduce.case_scenario(case, system)
    trajectory = coopdyn.simulate(system, state, tau_fn, 10.0, 0.01, rtol=1e-8, atol=1e-10)
    assert trajectory.t[-1] == pytest.approx(10.0)
    assert trajectory.closure.max() < 1e-8
    work = np.max(np.abs(trajectory.work))
    assert work > 1.0  # the lift does real work
    assert energy_balance_error(trajectory) < 1e-6 * work
    # The lift is tracked and held: the object ends 10 cm up.
    assert trajectory.pose[-1][1, 3] == pytest.approx(state.pose[1, 3] + 0.1, abs=2e-3)


def test_stiff_beam_is_integrated_implicitly(case_variant):
    """E × 100: modes up to ~130 kHz. "auto" picks Radau and the run completes with the energy balance intact."""
    system = case_variant("flexible", {"E = 70e9": "E = 70e11"})
    assert system.object.frequencies_hz.max() > 1e5
    state, tau_fn = reproduce.case_scenario("flexible", system)
    trajectory = coopdyn.simulate(system, state, tau_fn, 0.2, 0.01, rtol=1e-8, atol=1e-10)
    assert trajectory.method == "Radau"
    assert trajectory.closure.max() < 1e-8
    assert energy_balance_error(trajectory) < 1e-6 * np.max(np.abs(trajectory.work))


def test_a_run_into_a_singularity_stops_with_a_clear_error():
    """With no torque the rigid case falls until arm 1 stretches out (about 1.8 s): a clear error, quickly."""
    system = coopdyn.load(CASES / "rigid.toml")
    with pytest.raises(coopdyn.SimulationError, match=r"t = 1\.\d+ s: arm 'arm1' approaches a singular"):
        coopdyn.simulate(system, system.initial_state(), lambda t, s: np.zeros(6), 5.0, 0.01)
