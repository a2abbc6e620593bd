"""Planning with the vehicle (issue 17): the prediction model, the disturbance estimate and the state filter.

Scenario 1 (config/paper.yaml, 200 ticks = 40 s, mpc.constraints soft) flown in-process by the
simulator on imperfect plants, each with the paper's agents (eq. (1) from the raw odometry) and
with the option meant for it: a 0.3 s actuator lag with mpc.model lag; gusts of 0.3 and 0.5
m/s^2 (correlation 2 s) and a steady 0.3 m/s^2 cross wind with estimation.disturbance; odometry
noise of 0.05 and 0.1 m (the same in m/s) with estimation.filter kalman; crazyflow's Crazyflie 2.1
and Holybro X500 quadrotors (plant.model crazyflow) with the options their shipped scenarios
(config/scenarios/crazyflie.yaml, x500.yaml) recommend. The ideal plant and the
no-wind run are flown in the same bench run as the baselines. Stochastic plants are flown with
every seed; each row prints the worst over its seeds (true states).

Columns: min obstacle and inter-UAV distances, min E3, E1,2 at 40 s and its ratio to the ideal
plant, the formation error at 40 s (mean over the UAVs of |p_i - p_0 - p_ir|, m) and its
difference to the ideal plant's, fallbacks, how far the speed (m/s) and height (m) bands were
left, the largest slack used, the largest disturbance estimate |d^| (m/s^2), and the solve
p99 / max (ms) with the same-run baseline's median below.

    python bench/vehicle_models.py [--seeds 0 1 2] [--ticks 200] [--jobs 2]
"""
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
from robustness import fly_all, solve_figures, sweep_args  # noqa: E402  (bench/, the script's own folder)

from uav_dmpc.core.checks import check_rows  # noqa: E402
from uav_dmpc.core.config import Estimation, PlantModel, PredictionModel, load_config  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402

LAG = {'model': 'lag', 'actuator_lag': 0.3}
# (setting, plant, [(options, mpc.model, estimation)]); the first option of each is the paper's agent
PAPER = ('paper agent', PredictionModel(), Estimation())


def crazyflow_setting(name, drone, scenario):
    """The ``drone`` of crazyflow with the paper's agent and with the options config/scenarios/SCENARIO.yaml ships."""
    shipped = load_config(REPO / 'config' / 'scenarios' / f'{scenario}.yaml')
    return (f'crazyflow {name}', {'model': 'crazyflow', 'drone': drone},
            [PAPER, (f'{scenario}.yaml', shipped.model, shipped.estimation)])


SETTINGS = (
    ('ideal (baseline)', {}, [PAPER]),
    ('lag 0.3 s', LAG, [PAPER, ('mpc.model lag', PredictionModel('lag', 0.3), Estimation())]),
    ('gusts 0.3 m/s^2', {'disturbance_std': 0.3}, [PAPER, ('disturbance', PredictionModel(),
                                                           Estimation(disturbance=True))]),
    ('gusts 0.5 m/s^2', {'disturbance_std': 0.5}, [PAPER, ('disturbance', PredictionModel(),
                                                           Estimation(disturbance=True))]),
    ('wind 0.3 m/s^2 (y)', {'disturbance_mean': (0.0, 0.3, 0.0)},
     [PAPER, ('disturbance', PredictionModel(), Estimation(disturbance=True))]),
    ('noise 0.05 m', {'position_std': 0.05, 'velocity_std': 0.05},
     [PAPER, ('kalman', PredictionModel(), Estimation(filter='kalman', position_std=0.05, velocity_std=0.05))]),
    ('noise 0.1 m', {'position_std': 0.1, 'velocity_std': 0.1},
     [PAPER, ('kalman', PredictionModel(), Estimation(filter='kalman', position_std=0.1, velocity_std=0.1))]),
    *(crazyflow_setting(name, drone, scenario) for name, drone, scenario in
      (('Crazyflie', 'cf2x_L250', 'crazyflie'), ('X500', 'hb_x500', 'x500'))),
)

STOCHASTIC = ('disturbance_std', 'position_std', 'velocity_std')


def formation_error(cfg, rows, tick):
    """Mean over the tracking UAVs of |p_i - p_0 - p_ir| at ``tick`` (m): how far off its slot a UAV flies."""
    at = {r.uav: np.array([r.px, r.py, r.pz]) for r in rows if r.tick == tick}
    return float(np.mean([np.linalg.norm(at[u.id] - at[0] - u.offset) for u in cfg.uavs]))


def fly(job):
    """One run: (setting, plant changes, option name, mpc.model, estimation, seed, ticks) -> its figures."""
    name, changes, option, model, estimation, seed, ticks = job
    cfg = load_config(REPO / 'config' / 'paper.yaml').with_overrides(ticks=ticks)
    cfg = dataclasses.replace(cfg, plant=PlantModel(**changes, seed=seed), model=model, estimation=estimation)
    start = time.perf_counter()
    result = Simulator(cfg).run()
    rows = result.record.sorted_trajectories()
    report = check_rows(cfg, rows)
    metrics = [result.metrics[k] for k in sorted(result.metrics)]
    plans = [p for k in result.plans for i, p in result.plans[k].items() if i]
    solves = np.array([p.solve_time for p in plans])
    return {'name': name, 'option': option, 'seed': seed, 'min_obstacle': report.min_obstacle,
            'min_inter': report.min_inter_uav, 'min_e3': min(m.safety for m in metrics),
            'e12': metrics[-1].position_matching, 'formation': formation_error(cfg, rows, ticks),
            'fallbacks': report.fallbacks, 'speed': report.worst['speed (14c)'], 'height': report.worst['height (14d)'],
            'slack': max(max(p.slack) for p in plans),
            'd_hat': max(float(np.linalg.norm(p.disturbance)) for p in plans),
            **solve_figures(solves), 'wall': time.perf_counter() - start}


def main():
    ns = sweep_args()
    jobs = [(name, changes, option, model, estimation, seed, ns.ticks) for name, changes, options in SETTINGS
            for option, model, estimation in options
            for seed in (ns.seeds if changes.keys() & set(STOCHASTIC) else ns.seeds[:1])]
    start = time.perf_counter()
    runs = fly_all(fly, jobs, ns.jobs, lambda r: f'{r["name"]}, {r["option"]}')
    base = next(r for r in runs if r['name'] == SETTINGS[0][0])
    print(f'scenario 1, {ns.ticks} ticks, mpc.constraints soft, seeds {ns.seeds} (worst over them); true states')
    print(f'{"setting":19} {"agent":15} {"runs":>4} {"obst":>6} {"inter":>6} {"E3":>5} {"E1,2":>6} {"/ideal":>6} '
          f'{"form m":>6} {"-ideal":>6} {"fallb":>5} {"speed+":>6} {"height+":>7} {"slack":>6} {"|d^|":>5} '
          f'{"p99":>6} {"max":>6}')
    for name, _, options in SETTINGS:
        for option, _, _ in options:
            mine = [r for r in runs if r['name'] == name and r['option'] == option]
            e12, form = min(r['e12'] for r in mine), max(r['formation'] for r in mine)
            print(f'{name:19} {option:15} {len(mine):>4} {min(r["min_obstacle"] for r in mine):>6.3f} '
                  f'{min(r["min_inter"] for r in mine):>6.3f} {min(r["min_e3"] for r in mine):>5.3f} {e12:>6.3f} '
                  f'{e12 / base["e12"]:>6.3f} {form:>6.3f} {form - base["formation"]:>+6.3f} '
                  f'{max(r["fallbacks"] for r in mine):>5d} {max(r["speed"] for r in mine):>6.3f} '
                  f'{max(r["height"] for r in mine):>7.3f} {max(r["slack"] for r in mine):>6.2g} '
                  f'{max(r["d_hat"] for r in mine):>5.2f} {max(r["p99"] for r in mine) * 1e3:>6.2f} '
                  f'{max(r["max"] for r in mine) * 1e3:>6.1f}')
    print(f'baseline (ideal plant, paper agent, same run): E1,2 {base["e12"]:.4f}, formation error '
          f'{base["formation"]:.3f} m, solve median {base["median"] * 1e3:.3f} ms')
    print(f'{len(runs)} runs in {time.perf_counter() - start:.1f} s over {ns.jobs} processes '
          f'({sum(r["wall"] for r in runs) / len(runs):.2f} s a run)')


if __name__ == '__main__':
    main()
