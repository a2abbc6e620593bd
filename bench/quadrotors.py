"""What crazyflow's quadrotors (plant.model crazyflow, core/quadrotor.py) cost a run.

For the ten tracking UAVs of scenario 1 (config/scenarios/crazyflie.yaml and x500.yaml):
- start-up: building the fleet (scene, JIT, the spin-up) in a fresh process, with JAX's
  compilation cache empty and then filled (core.quadrotor.CACHE_DIR; here a temporary one);
- one tick: stepping the whole fleet 0.2 s (100 physics steps at 500 Hz, 20 controller steps),
  against core.plant's ideal vehicles and against the median local solve of the same run.

    python bench/quadrotors.py [--ticks 50]
"""
import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

START = '''
import time
t = time.perf_counter()
from uav_dmpc.core.config import load_config
from uav_dmpc.core.fleet import fleet
cfg = load_config({config!r})
fleet(cfg.plant, {{u.id: u.initial_state for u in cfg.uavs}}, cfg.dt)
print(time.perf_counter() - t)
'''


def start_up(config: Path, cache: str) -> float:
    """Seconds from a fresh interpreter to a built fleet, JAX's cache in ``cache``."""
    env = {**os.environ, 'UAV_DMPC_JAX_CACHE': cache}
    out = subprocess.run([sys.executable, '-c', START.format(config=str(config))], env=env, check=True,
                         capture_output=True, text=True, timeout=600)
    return float(out.stdout.split()[-1])


def tick_cost(config: Path, ticks: int) -> tuple[float, float, float]:
    """Median s of one fleet step: crazyflow's, core.plant's ideal vehicles', and the run's median solve."""
    import numpy as np

    from uav_dmpc.core.config import PlantModel, load_config
    from uav_dmpc.core.fleet import fleet
    from uav_dmpc.core.simulator import Simulator
    cfg = load_config(config).with_overrides(ticks=ticks)
    result = Simulator(cfg).run()
    solves = np.median([p.solve_time for k in result.plans for i, p in result.plans[k].items() if i])
    times = {}
    for name, plant in (('crazyflow', cfg.plant), ('ideal', PlantModel())):
        vehicles = fleet(plant, {u.id: u.initial_state for u in cfg.uavs}, cfg.dt)
        steps = []
        for k in range(ticks):
            commands = {i: result.plans[k][i].applied_input for i in cfg.ids}
            starts = {i: result.plans[k][i].state for i in cfg.ids}
            t = time.perf_counter()
            vehicles.step(commands, starts)
            steps.append(time.perf_counter() - t)
        times[name] = float(np.median(steps))
    return times['crazyflow'], times['ideal'], float(solves)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--ticks', type=int, default=50)
    ns = parser.parse_args()
    for scenario in ('crazyflie', 'x500'):
        config = REPO / 'config' / 'scenarios' / f'{scenario}.yaml'
        with tempfile.TemporaryDirectory() as cache:
            cold = start_up(config, cache)
            warm = start_up(config, cache)
        quad, ideal, solve = tick_cost(config, ns.ticks)
        print(f'{scenario}: start-up {cold:.2f} s with an empty JAX cache, {warm:.2f} s with it filled '
              f'({cold / warm:.1f}x)')
        print(f'  one tick of 10 quadrotors {quad * 1e3:.2f} ms = {quad / ideal:.0f}x core.plant\'s ideal vehicles '
              f'({ideal * 1e6:.0f} us) = {quad / solve:.1f}x the run\'s median local solve ({solve * 1e3:.2f} ms); '
              f'per UAV {quad / 10 / solve:.2f}x a solve')


if __name__ == '__main__':
    main()
