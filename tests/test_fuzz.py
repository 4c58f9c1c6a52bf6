"""Poisoned runtime inputs: only coopdyn errors come out, and never a non-finite number.

Hypothesis draws arrays of random shapes and values (NaN, ±inf, huge, tiny, wrong lengths, wrong dtypes) for every
argument of the public model API, and mutates closed states.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import coopdyn

CASES = Path(__file__).resolve().parent.parent / "models" / "cases"

SYSTEMS = {name: coopdyn.load(CASES / f"{name}.toml") for name in ("rigid", "flexible", "articulated")}
STATES = {name: system.initial_state() for name, system in SYSTEMS.items()}

special = st.sampled_from([np.nan, np.inf, -np.inf, 1e300, -1e300, 1e-300, 0.0])
reals = st.one_of(st.floats(-1e3, 1e3), special)


def vectors(size: int):
    """Right-sized vectors with arbitrary values, wrong sizes, and non-numeric junk."""
    return st.one_of(
        st.lists(reals, min_size=size, max_size=size).map(np.array),
        st.lists(reals, min_size=0, max_size=size + 3).map(np.array),
        st.just("not a vector"),
        st.just(None),
        st.just([[1.0, 2.0]]),
    )


def check_finite(result):
    for value in result if isinstance(result, tuple) else (result,):
        assert np.all(np.isfinite(value))


SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@pytest.mark.parametrize("case", sorted(SYSTEMS))
@SETTINGS
@given(data=st.data())
def test_model_calls_with_poisoned_arguments(case, data):
    system, state = SYSTEMS[case], STATES[case]
    call = data.draw(st.sampled_from(["direct", "inverse", "from_object", "grasp_wrenches"]))
    try:
        if call == "direct":
            check_finite(system.direct_dynamics(state, data.draw(vectors(system.n_actuated))))
        elif call == "inverse":
            check_finite(system.inverse_dynamics(state, data.draw(vectors(system.dim))))
        elif call == "grasp_wrenches":
            tau = data.draw(vectors(system.n_actuated))
            for wrench in system.grasp_wrenches(state, tau, data.draw(vectors(system.dim))):
                check_finite(wrench)
        else:
            pose = state.pose.copy()
            index = data.draw(st.tuples(st.integers(0, 2), st.integers(0, 3)))
            pose[index] = data.draw(reals)
            result = system.state_from_object(pose, data.draw(vectors(system.dim)))
            assert system.closure_residual(result) < 1e-9
    except coopdyn.CoopdynError:
        pass


@pytest.mark.parametrize("case", sorted(SYSTEMS))
@SETTINGS
@given(data=st.data())
def test_mutated_states_are_refused_or_consistent(case, data):
    system, state = SYSTEMS[case], STATES[case]
    field = data.draw(st.sampled_from(["q", "dq", "twist", "qe", "dqe"]))
    value = np.array(getattr(state, field), dtype=float)
    if value.size:
        value[data.draw(st.integers(0, value.size - 1))] = data.draw(reals)
    mutated = coopdyn.State(**{**state.__dict__, field: value})
    try:
        check_finite(system.direct_dynamics(mutated, np.zeros(system.n_actuated)))
    except coopdyn.CoopdynError:
        pass


def test_non_state_is_refused():
    with pytest.raises(coopdyn.StateError, match="State"):
        SYSTEMS["rigid"].direct_dynamics("state", np.zeros(6))
