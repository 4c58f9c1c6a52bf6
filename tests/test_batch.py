"""The batched models (one call over T samples) against per-sample calls."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import coopdyn
from coopdyn.config import load

CASES = Path(__file__).resolve().parent.parent / "models" / "cases"
T = 5


@pytest.fixture(scope="module", params=["rigid", "flexible", "articulated"])
def system_and_states(request):
    system = load(CASES / f"{request.param}.toml")
    rng = np.random.default_rng(11)
    initial = system.initial_state()
    states = []
    for _ in range(T):
        pose = initial.pose.copy()
        pose[:2, 3] += 0.02 * rng.standard_normal(2)
        twist = 0.3 * rng.standard_normal(system.dim)
        qe = 1e-6 * rng.standard_normal(system.n_modes)
        dqe = 1e-3 * rng.standard_normal(system.n_modes)
        states.append(system.state_from_object(pose, twist, qe, dqe, q_guess=initial.q))
    return system, states, rng


def test_direct_batch_equals_per_sample(system_and_states):
    system, states, rng = system_and_states
    taus = 5.0 * rng.standard_normal((T, system.n_actuated))
    dtwists, ddqes = system.direct_dynamics_batch(states, taus)
    assert dtwists.shape == (T, system.dim) and ddqes.shape == (T, system.n_modes)
    for k, state in enumerate(states):
        dtwist, ddqe = system.direct_dynamics(state, taus[k])
        np.testing.assert_allclose(dtwists[k], dtwist, rtol=1e-12, atol=1e-12 * np.abs(dtwist).max())
        np.testing.assert_allclose(ddqes[k], ddqe, rtol=1e-12, atol=1e-12 * np.abs(ddqe).max(initial=0.0))


def test_inverse_batch_equals_per_sample(system_and_states):
    system, states, rng = system_and_states
    dtwists = rng.standard_normal((T, system.dim))
    taus = system.inverse_dynamics_batch(states, dtwists)
    assert taus.shape == (T, system.n_actuated)
    for k, state in enumerate(states):
        tau = system.inverse_dynamics(state, dtwists[k])
        np.testing.assert_allclose(taus[k], tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
    # and the batch inverse is the batch direct's inverse (random elastic states of the stiff beam make eq. (24)
    # ill-conditioned: ~1e-7 here, as per sample)
    back, _ = system.direct_dynamics_batch(states, taus)
    np.testing.assert_allclose(back, dtwists, rtol=0, atol=1e-6 * np.abs(dtwists).max())


def test_inverse_batch_with_elastic_and_internal_terms():
    system = load(CASES / "articulated.toml")
    initial = system.initial_state()
    rng = np.random.default_rng(5)
    states = [initial] * 3
    dtwists = rng.standard_normal((3, system.dim))
    ddqe = rng.standard_normal((3, system.n_modes))
    r = system.internal_wrench_basis(initial).shape[1]
    internal = rng.standard_normal((3, r))
    taus = system.inverse_dynamics_batch(states, dtwists, ddqe, internal)
    for k in range(3):
        np.testing.assert_allclose(
            taus[k], system.inverse_dynamics(initial, dtwists[k], ddqe[k], internal[k]), rtol=1e-12, atol=1e-12
        )


def test_batch_over_a_trajectory():
    system = load(CASES / "rigid.toml")
    state = system.initial_state()
    tau = system.inverse_dynamics(state, np.zeros(system.dim))
    trajectory = coopdyn.simulate(system, state, lambda t, s: tau + np.sin(5 * t), 0.05, 0.01, progress=False)
    dtwists, ddqes = system.direct_dynamics_batch(trajectory, trajectory.tau)
    assert dtwists.shape == (trajectory.t.size, 3) and ddqes.shape == (trajectory.t.size, 0)
    np.testing.assert_allclose(dtwists, trajectory.dtwist, rtol=1e-12, atol=1e-12 * np.abs(trajectory.dtwist).max())
    taus = system.inverse_dynamics_batch(trajectory, dtwists)
    np.testing.assert_allclose(system.direct_dynamics_batch(trajectory, taus)[0], dtwists, atol=1e-9)


def test_batch_shape_errors(system_and_states):
    system, states, _ = system_and_states
    with pytest.raises(coopdyn.StateError, match="one row per state"):
        system.direct_dynamics_batch(states, np.zeros((T + 1, system.n_actuated)))
    with pytest.raises(coopdyn.StateError, match="dtwists"):
        system.inverse_dynamics_batch(states, np.zeros((T, system.dim + 1)))
    with pytest.raises(coopdyn.StateError, match="expected a coopdyn State"):
        system.direct_dynamics_batch([states[0], "not a state"], np.zeros((2, system.n_actuated)))
