"""The vehicles' true motion (core.plant) and what an agent makes of their odometry (core.odometry)."""

import random

import numpy as np
import pytest

from uav_dmpc.core.config import PlantModel, load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.model import rollout, step
from uav_dmpc.core.odometry import OdometryBuffer
from uav_dmpc.core.parameters import from_parameters, to_parameters
from uav_dmpc.core.plant import Vehicle

X0 = np.array([2.0, 10.0, 1.8, 2.5, 0.0, 0.0])
DT = 0.2


def test_the_ideal_vehicle_flies_the_agents_own_prediction_bit_for_bit():
    rng = np.random.default_rng(0)
    vehicle = Vehicle(PlantModel(), 3, X0, DT)
    x = X0.copy()
    for _ in range(50):
        inputs = rng.uniform(-1.5, 1.5, (5, 3))
        vehicle.step(inputs[0])
        x = rollout(x, inputs, DT)[1]          # what TrackingAgent.advance() takes as x(k+1)
        assert np.array_equal(vehicle.state, x)
        assert np.array_equal(vehicle.odometry(), x)


def fine_integration(x, a, u, d, tau, dt, n=20000):
    """The lag model integrated with RK4 in n steps: the reference for the exact discretisation."""
    def f(s):
        v, acc = s[3:6], s[6:9]
        return np.concatenate([v, acc + d, (u - acc) / tau])
    s = np.concatenate([x, a])
    h = dt / n
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + h / 2 * k1)
        k3 = f(s + h / 2 * k2)
        k4 = f(s + h * k3)
        s = s + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s[:6], s[6:]


def test_the_lagged_vehicle_is_the_exact_solution_of_its_ode():
    plant = PlantModel(model='lag', actuator_lag=0.1, disturbance_mean=(0.0, 0.3, -0.1))
    vehicle = Vehicle(plant, 1, X0, DT)
    for u in ([1.5, -1.0, 0.2], [-1.5, 1.5, 0.0], [0.0, 0.0, 0.0]):
        want_x, want_a = fine_integration(vehicle.state, vehicle.acceleration, np.array(u),
                                          np.array(plant.disturbance_mean), 0.1, DT)
        vehicle.step(u)
        assert np.allclose(vehicle.state, want_x, atol=1e-9)
        assert np.allclose(vehicle.acceleration, want_a, atol=1e-9)


def test_a_lag_makes_the_vehicle_slower_than_the_model():
    ideal, lagged = Vehicle(PlantModel(), 1, X0, DT), Vehicle(PlantModel(model='lag', actuator_lag=0.3), 1, X0, DT)
    for _ in range(3):
        ideal.step([1.5, 0, 0])
        lagged.step([1.5, 0, 0])
    assert X0[3] < lagged.state[3] < ideal.state[3]


def test_gusts_have_the_configured_std_and_correlation():
    plant = PlantModel(disturbance_std=0.3, correlation_time=2.0, seed=11)
    vehicle = Vehicle(plant, 1, X0, DT)
    gusts = []
    for _ in range(20000):
        gusts.append(vehicle.gust.copy())
        vehicle.step([0, 0, 0])
    g = np.array(gusts)
    assert np.allclose(g.std(axis=0), 0.3, rtol=0.1)
    lag1 = np.mean([np.corrcoef(g[:-1, a], g[1:, a])[0, 1] for a in range(3)])
    assert lag1 == pytest.approx(np.exp(-DT / 2.0), abs=0.01)


def test_seeded_vehicles_repeat_and_differ_by_uav():
    plant = PlantModel(disturbance_std=0.2, position_std=0.05, velocity_std=0.05, seed=3)

    def flight(uav):
        v = Vehicle(plant, uav, X0, DT)
        out = []
        for _ in range(20):
            out.append(v.odometry())
            v.step([0.5, 0, 0])
        return np.array(out)
    assert np.array_equal(flight(1), flight(1))
    assert not np.allclose(flight(1), flight(2))


def test_odometry_noise_has_the_configured_std():
    vehicle = Vehicle(PlantModel(position_std=0.05, velocity_std=0.02, seed=1), 1, X0, DT)
    errors = np.array([vehicle.odometry() - vehicle.state for _ in range(20000)])
    assert np.allclose(errors.std(axis=0), [0.05] * 3 + [0.02] * 3, rtol=0.05)


def test_odometry_of_the_tick_is_taken_as_is_and_other_reports_are_flown_to_the_tick():
    buf = OdometryBuffer(max_age=0.3)
    t = 5_000_000_000
    buf.add(t - 20_000_000, X0)
    assert buf.exact(t) is None
    x, age = buf.estimate(t, [1.0, 0.0, 0.0])
    assert age == pytest.approx(0.02) and np.allclose(x, step(X0, [1.0, 0, 0], 0.02))
    buf.add(t, X0 + 1)
    assert np.array_equal(buf.exact(t), X0 + 1) and buf.estimate(t, [0, 0, 0])[1] == 0.0
    assert buf.estimate(t + 400_000_000, [0, 0, 0]) is None          # newest is 0.4 s old: stale


def test_the_worlds_newest_tick_counts_only_reports_on_this_runs_tick_grid():
    # two runs side by side on one domain: the other run's world publishes on the same /uav{i}/odom from
    # its own epoch. Its newer stamps once made an agent believe its world was ticks ahead, and coast.
    buf = OdometryBuffer(max_age=0.3)
    epoch, step_ns = 5_000_000_000, 200_000_000
    for k in range(3):
        buf.add(epoch + k * step_ns, X0)
    for k in range(10):
        buf.add(epoch + 37_123_456 + k * step_ns, X0)         # the other run's world, 10 ticks ahead
    assert buf.newest_tick(epoch, step_ns) == 2 and buf.newest_tick(epoch + 5_000, step_ns) == -1


def test_the_newest_tick_asked_at_every_report_is_the_newest_of_the_reports_kept():
    # newest_tick looks only at the reports since it last answered: against a scan of every report kept,
    # with reports off the grid, out of order, before tick 0, two grids asked in turn, and few kept
    rng = random.Random(1)
    for _ in range(2000):
        buf = OdometryBuffer(max_age=0.3, keep=rng.choice([1, 2, 3, 64]))
        grids = [(rng.randint(-5, 5) * 10 ** 8, 10 ** 8), (0, 2 * 10 ** 8)]
        for _ in range(rng.randint(1, 80)):
            epoch, step_ns = rng.choice(grids)
            buf.add(epoch + rng.randint(-4, 30) * step_ns + rng.choice([0, 0, 500, -3000, 37 * 10 ** 6]), np.zeros(6))
            epoch, step_ns = rng.choice(grids)
            kept = [s for s, _ in buf._reports]
            on_grid = [round((s - epoch) / step_ns) for s in kept
                       if abs(s - (epoch + round((s - epoch) / step_ns) * step_ns)) <= 1_000]
            assert buf.newest_tick(epoch, step_ns) == max(on_grid, default=-1)


def test_the_plant_section_is_validated_and_travels_as_parameters(tmp_path, repo):
    cfg = load_config(repo / 'config' / 'scenarios' / 'gusty.yaml')
    assert cfg.plant.model == 'lag' and cfg.plant.seed == 7 and not cfg.plant.exact
    back = from_parameters(to_parameters(cfg), 'test')
    assert back.plant == cfg.plant and back.odometry_max_age == cfg.odometry_max_age
    assert load_config(repo / 'config' / 'paper.yaml').plant.exact
    for text, key, words in (('plant: {model: wind}', 'plant.model', 'must be one of ideal, lag'),
                             ('plant: {model: lag}', 'plant.actuator_lag', 'must be > 0 s'),
                             ('plant: {noise: {position_sd: 1}}', 'plant.noise.position_sd', 'position_std'),
                             ('plant: {disturbance: {std: -1}}', 'plant.disturbance.std', '>= 0')):
        path = tmp_path / 'c.yaml'
        path.write_text(f'include: {repo / "config" / "paper.yaml"}\n{text}\n')
        with pytest.raises(ConfigError) as err:
            load_config(path)
        assert key in str(err.value) and words in str(err.value), str(err.value)
