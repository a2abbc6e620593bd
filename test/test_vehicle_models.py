"""Issue 17: plan with the vehicle you fly (mpc.model lag, estimation.disturbance, estimation.filter)."""
from dataclasses import replace

import numpy as np
import pytest

from uav_dmpc.core.config import Estimation, PlantModel, PredictionModel, load_config
from uav_dmpc.core.errors import ConfigError
from uav_dmpc.core.estimation import StateEstimator
from uav_dmpc.core.model import Dynamics
from uav_dmpc.core.plant import Vehicle
from uav_dmpc.core.simulator import Simulator


@pytest.fixture(scope='module')
def cfg(repo):
    return load_config(repo / 'config' / 'paper.yaml')


def test_the_lag_model_predicts_the_exact_solution_of_the_lagged_ode(cfg):
    # core.model.Dynamics (which the lagged plant flies too) against an independent RK4 integration
    # of da/dt = (u - a) / tau, dv/dt = a + d, command by command, the acceleration carried over
    from test_plant import fine_integration
    rng = np.random.default_rng(3)
    commands = rng.uniform(-1.5, 1.5, (4, 3))
    x, a, d = np.array([0.0, 0.0, 2.0, 2.0, 0.0, 0.0]), np.array([0.4, -0.2, 0.1]), np.array([0.0, 0.3, -0.1])
    predicted = Dynamics(cfg.dt, 0.3).rollout(x, commands, a, d)
    flown = [x]
    for u in commands:
        x, a = fine_integration(x, a, u, d, 0.3, cfg.dt, n=2000)
        flown.append(x)
    assert np.abs(predicted - np.array(flown)).max() < 1e-9
    # without a lag or a disturbance it is eq. (1) itself, bit for bit
    from uav_dmpc.core.model import rollout
    assert np.array_equal(Dynamics(cfg.dt).rollout(flown[0], commands), rollout(flown[0], commands, cfg.dt))


def test_with_mpc_model_lag_each_plan_predicts_the_lagged_vehicles_next_state(cfg):
    run = replace(cfg.with_overrides(ticks=30), plant=PlantModel(model='lag', actuator_lag=0.3),
                  model=PredictionModel('lag', 0.3))
    sim = Simulator(run)
    result = sim.run()
    rows = {(r.tick, r.uav): r for r in result.record.trajectories}
    worst = max(np.abs(result.plans[k][i].states[1] - np.r_[rows[k + 1, i].position, rows[k + 1, i].velocity]).max()
                for k in range(30) for i in run.ids)
    assert worst < 1e-9                                  # x*(1|k) is where the vehicle is at k+1
    assert {p.status for k in result.plans for i, p in result.plans[k].items() if i} == {'ok'}


def test_the_disturbance_estimate_finds_a_steady_wind_through_noisy_odometry(cfg):
    wind = np.array([0.0, 0.3, -0.1])
    plant = PlantModel(disturbance_mean=tuple(wind), position_std=0.05, velocity_std=0.05, seed=4)
    vehicle = Vehicle(plant, 2, [0, 0, 2, 2, 0, 0], cfg.dt)
    # a steady wind: a slow random walk averages the noise out (the default follows gusts faster)
    est = StateEstimator(Estimation(filter='kalman', disturbance=True, position_std=0.05, velocity_std=0.05,
                                    disturbance_walk=0.02), Dynamics(cfg.dt))
    errors = []
    for k in range(150):
        est.update(vehicle.odometry())
        errors.append(np.abs(est.state - vehicle.state))
        u = np.array([np.sin(0.1 * k), 0.5, 0.0])
        vehicle.step(u)
        est.predict(u, u)
    assert np.abs(est.disturbance - wind).max() < 0.05
    # and the filtered state is nearer the truth than the odometry's 5 cm / 5 cm/s
    assert np.sqrt(np.mean(np.square(errors[50:]), axis=0)).max() < 0.035


def test_a_steady_cross_wind_leaves_no_formation_offset_with_the_disturbance_estimate(cfg):
    def offset(plant, estimation):
        run = replace(cfg.with_overrides(ticks=200), plant=plant, estimation=estimation)
        rows = [r for r in Simulator(run).run().record.trajectories if r.tick == 200]   # 40 s
        at = {r.uav: r.position for r in rows}
        return np.mean([np.linalg.norm(at[u.id] - at[0] - u.offset) for u in run.uavs])
    calm = offset(PlantModel(), Estimation())
    windy = PlantModel(disturbance_mean=(0.0, 0.3, 0.0))
    assert offset(windy, Estimation()) - calm > 0.1                    # the paper's agents drift off their slots
    assert abs(offset(windy, Estimation(disturbance=True)) - calm) < 0.1   # offset-free


@pytest.mark.parametrize('changes, message', [
    ({'mpc': {'model': 'quadrotor'}}, 'mpc.model: must be one of double_integrator, lag'),
    ({'mpc': {'model': 'lag'}}, 'mpc.actuator_lag: must be > 0 s with mpc.model lag'),
    ({'estimation': {'filter': 'ukf'}}, 'estimation.filter: must be one of none, kalman'),
    ({'estimation': {'disturbance': 'yes'}}, 'estimation.disturbance: must be true or false'),
    ({'estimation': {'position_std': -1}}, 'estimation.position_std'),
    ({'plant': {'model': 'crazyflow', 'drone': 'tello'}}, 'plant.drone: must be one of cf2x_L250'),
    ({'plant': {'model': 'crazyflow'}, 'dynamics': {'dt': 0.125}}, 'dynamics.dt: must be a multiple of 1/100 s'),
])
def test_bad_vehicle_model_options_are_one_clear_error(repo, tmp_path, changes, message):
    import yaml
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump({'include': str(repo / 'config' / 'paper.yaml'), **changes}))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert message in str(err.value) and '\n' not in str(err.value)


def test_the_options_travel_as_ros_parameters(repo):
    from uav_dmpc.core.parameters import from_parameters, to_parameters
    run = load_config(repo / 'config' / 'scenarios' / 'windy.yaml')
    assert run.model.kind == 'lag' and run.estimation.disturbance and run.estimation.filter == 'kalman'
    back = from_parameters(to_parameters(run), 'params')
    assert back.model == run.model and back.estimation == run.estimation and back.plant == run.plant
    x500 = load_config(repo / 'config' / 'scenarios' / 'x500.yaml')
    assert from_parameters(to_parameters(x500), 'params').plant == x500.plant


def test_odometry_between_ticks_is_flown_to_the_tick_behind_the_lag(cfg):
    # an external vehicle's report 70 ms before the tick (core.odometry) is moved to the tick with
    # the agent's own model: behind the actuators' lag, from the acceleration they deliver now
    run = replace(cfg.with_overrides(ticks=3), plant=PlantModel(model='lag', actuator_lag=0.3),
                  model=PredictionModel('lag', 0.3))
    sim = Simulator(run)
    sim.run()
    agent = sim.agents[4]
    assert np.abs(agent.acceleration).max() > 0.1            # the actuators are busy
    vehicle = Vehicle(run.plant, 4, agent.state, 0.07)
    vehicle.acceleration = agent.acceleration.copy()
    vehicle.step(agent.previous.applied_input)
    assert np.abs(agent.fly(agent.state, 0.07) - vehicle.state).max() < 1e-12
    from uav_dmpc.core.odometry import OdometryBuffer
    buffer = OdometryBuffer(max_age=0.3)
    buffer.add(10 ** 9, agent.state)
    x, age = buffer.estimate(10 ** 9 + 70_000_000, agent.previous.applied_input, agent.fly)
    assert age == pytest.approx(0.07) and np.array_equal(x, agent.fly(agent.state, 0.07))


def test_the_disturbance_estimate_is_in_the_record_the_summary_and_the_report(repo, tmp_path):
    import subprocess
    import sys

    from uav_dmpc.analysis.report import disturbance_figure
    from uav_dmpc.storage.runs import load_folder
    runs = {}
    for name in ('windy', 'gusty'):
        out = tmp_path / name
        config = repo / 'config' / 'scenarios' / f'{name}.yaml'
        proc = subprocess.run([sys.executable, '-m', 'uav_dmpc.sim', str(config), '--ticks', '20', '--out', str(out)],
                              capture_output=True, text=True, timeout=300)
        assert proc.returncode == 0, proc.stderr
        assert ('disturbance estimate: largest |d^|' in proc.stdout) == (name == 'windy')
        runs[name] = load_folder(out)
    rows = [r for r in runs['windy'].trajectories() if r.uav == 3]
    assert max(abs(r.d_hat_y) for r in rows) > 0.02 and not any(r.d_hat_y for r in runs['gusty'].trajectories())
    assert disturbance_figure([runs['gusty']]) is None
    fig = disturbance_figure([runs['windy'], runs['gusty']])
    trace = next(t for t in fig.data if t.name == 'windy UAV 3' and t.xaxis == 'x2')   # the y axis panel
    assert list(trace.y) == [r.d_hat_y for r in sorted(rows, key=lambda r: r.t)]


def test_crazyflow_quadrotors_fly_the_same_numbers_every_time_and_track_their_plan(repo):
    # the fleet is seeded and deterministic (a numpy buffer reused under JAX's asynchronous transfer
    # once made two runs differ from the first tick), and the vehicle follows its setpoint closely
    cfg = load_config(repo / 'config' / 'scenarios' / 'crazyflie.yaml').with_overrides(ticks=10)
    runs = [Simulator(cfg).run() for _ in range(2)]
    a, b = ([(r.tick, r.uav, r.px, r.py, r.pz, r.vx, r.vy, r.vz) for r in run.record.sorted_trajectories()]
            for run in runs)
    assert a == b
    plans, rows = runs[0].plans, {(r.tick, r.uav): r for r in runs[0].record.sorted_trajectories()}
    for k in range(cfg.ticks):
        for i in cfg.ids:
            x1 = plans[k][i].states[1]
            row = rows[(k + 1, i)]
            assert np.linalg.norm(np.array([row.px, row.py, row.pz]) - x1[:3]) < 0.05   # m, in one 0.2 s tick
