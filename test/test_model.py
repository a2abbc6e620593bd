"""Eqs. (1), (6), (8): the double integrator and the assumed trajectory."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from uav_dmpc.core.model import assumed_trajectory, rollout, step, system_matrices, zero_input_prediction

finite = st.floats(-50, 50, allow_nan=False)
vec6 = arrays(np.float64, 6, elements=finite)
vec3 = arrays(np.float64, 3, elements=st.floats(-2, 2))


def test_system_matrices_match_eq_6():
    a, b = system_matrices(0.2)
    assert a.shape == (6, 6) and b.shape == (6, 3)
    np.testing.assert_allclose(a[:3, 3:], 0.2 * np.eye(3))
    np.testing.assert_allclose(b[:3], 0.02 * np.eye(3))
    np.testing.assert_allclose(b[3:], 0.2 * np.eye(3))


@given(vec6, vec3)
def test_step_equals_matrix_form(x, u):
    a, b = system_matrices(0.2)
    np.testing.assert_allclose(step(x, u, 0.2), a @ x + b @ u, atol=1e-12)


def test_constant_acceleration_by_hand():
    x = step([0, 0, 0, 1, 0, 0], [1, 0, 0], 0.2)
    np.testing.assert_allclose(x, [0.2 + 0.02, 0, 0, 1.2, 0, 0])


@settings(max_examples=30)
@given(vec6, arrays(np.float64, (5, 3), elements=st.floats(-1.5, 1.5)))
def test_assumed_trajectory_is_eq_8(x0, inputs):
    states = rollout(x0, inputs, 0.2)
    hat = assumed_trajectory(states, 0.2)
    a, _ = system_matrices(0.2)
    np.testing.assert_array_equal(hat[:-1], states[1:])
    np.testing.assert_allclose(hat[-1], a @ states[-1])
    twice = assumed_trajectory(states, 0.2, shifts=2)
    np.testing.assert_allclose(twice, assumed_trajectory(hat, 0.2))


def test_zero_input_prediction_flies_straight():
    z = zero_input_prediction([0, 0, 2, 3, 0, 0], 5, 0.2)
    np.testing.assert_allclose(z[:, 0], [0, 0.6, 1.2, 1.8, 2.4, 3.0], atol=1e-12)
    np.testing.assert_allclose(z[:, 3], 3.0)


@pytest.mark.parametrize('age', [1, 7, 64, 500])
def test_a_state_flown_on_from_an_old_tick_is_the_rollouts_rows_bit_for_bit(age):
    """A relay's estimate of a UAV hundreds of hops away (core.scheme) is the rollout's rows, to the last bit.

    zero_input_prediction(start=age) builds none of that rollout's (age + Np)-step matrices.
    """
    rng = np.random.default_rng(age)
    for dt in (0.2, 0.05):
        for scale in (1e-3, 1.0, 1e4):
            x0 = rng.normal(size=6) * scale
            full = rollout(x0, np.zeros((age + 5, 3)), dt)[age:]
            part = zero_input_prediction(x0, 5, dt, start=age)
            assert np.array_equal(full, part) and np.array_equal(np.signbit(full), np.signbit(part))
