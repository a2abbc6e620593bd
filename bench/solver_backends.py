"""Per-solve time of the CasADi backends on the paper scenario, against a tight-tolerance IPOPT.

Records every local problem of a 150-tick run of config/paper.yaml (IPOPT, tol 1e-10,
the reference), then solves each recorded problem again, from the same warm start, with
each backend. Prints median / p95 / max solve time, the ratio to IPOPT's median, failures,
and the largest predicted-position difference from the reference.

    python bench/solver_backends.py [--config config/paper.yaml] [--ticks 150] [--every 2]
"""
import argparse
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from uav_dmpc.core.config import SolverOptions, load_config  # noqa: E402
from uav_dmpc.core.controller import LocalMPC  # noqa: E402
from uav_dmpc.core.model import rollout  # noqa: E402
from uav_dmpc.core.simulator import Simulator  # noqa: E402

BACKENDS = [
    ('ipopt (tol 1e-8)', SolverOptions('ipopt', tolerance=1e-8)),
    ('sqp + qpoases', SolverOptions('sqp', qpsol='qpoases', tolerance=1e-8)),
    ('sqp + daqp', SolverOptions('sqp', qpsol='daqp', tolerance=1e-8)),
    ('sqp + qrqp', SolverOptions('sqp', qpsol='qrqp', tolerance=1e-8)),
    ('sqp + osqp', SolverOptions('sqp', qpsol='osqp', tolerance=1e-8)),
    ('sqp + qpoases, rescue ipopt (default)', SolverOptions('sqp', qpsol='qpoases', tolerance=1e-8, rescue='ipopt')),
]


def record_problems(cfg, ticks):
    sim = Simulator(cfg)
    problems = sim.record_solves()
    sim.run(ticks)
    return sim, problems


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('--config', default=str(Path(__file__).resolve().parent.parent / 'config' / 'paper.yaml'))
    ap.add_argument('--ticks', type=int, default=150)
    ap.add_argument('--every', type=int, default=2, help='re-solve every n-th recorded problem')
    ns = ap.parse_args()
    cfg = load_config(ns.config)
    ref_cfg = replace(cfg, solver=SolverOptions('ipopt', tolerance=1e-10))
    sim, problems = record_problems(ref_cfg, ns.ticks)
    sample = problems[::ns.every]
    print(f'{len(problems)} local problems recorded ({ns.ticks} ticks, {len(cfg.uavs)} UAVs); re-solving {len(sample)}')
    print(f'{"backend":40s} {"median ms":>10s} {"p95 ms":>8s} {"max ms":>8s} {"vs ipopt":>9s} {"fails":>6s} '
          f'{"max |dp| m":>11s}')
    base = None
    for name, options in BACKENDS:
        solvers, times, errs, fails = {}, [], [], 0
        for i, args, ref in sample:
            if i not in solvers:
                solvers[i] = LocalMPC(replace(sim.agents[i].problem, solver=options))
            sol = solvers[i].solve(*args)
            if not sol.ok:
                fails += 1
                continue
            times.append(sol.solve_time)
            x0 = args[0]
            errs.append(np.abs(rollout(x0, sol.inputs, cfg.dt)[:, :3] - rollout(x0, ref.inputs, cfg.dt)[:, :3]).max())
        if not times:
            print(f'{name:40s} {"every solve failed":>40s} {fails:6d}')
            continue
        med = float(np.median(times))
        base = base or med
        print(f'{name:40s} {med * 1e3:10.3f} {np.percentile(times, 95) * 1e3:8.3f} {max(times) * 1e3:8.3f} '
              f'{base / med:8.2f}x {fails:6d} {max(errs):11.2e}')


if __name__ == '__main__':
    main()
